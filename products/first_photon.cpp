#include "products/first_photon.h"

#include <algorithm>
#include <cmath>

namespace photongate::products {
namespace {

constexpr int kPulseSegments = 1024;

}  // namespace

double first_photon_bias_s(const detect::EmittedPulse& pulse, double mu) {
    if (!(mu > 1e-9)) return 0.0;
    // Segments of constant density: each contributes e^{−μF(a)} − e^{−μF(b)} of the fire
    // probability at its centre (first order in the segment width, 1/1024 of the support).
    const double lo = pulse.lo_s(), hi = pulse.hi_s(), h = (hi - lo) / kPulseSegments;
    double fa = pulse.cdf(lo), num = 0, den = 0;
    for (int i = 0; i < kPulseSegments; ++i) {
        const double a = lo + i * h, fb = pulse.cdf(a + h);
        const double w = std::exp(-mu * fa) - std::exp(-mu * fb);
        num += w * (a + 0.5 * h), den += w;
        fa = fb;
    }
    return den > 0 ? num / den - pulse.mean_s() : 0.0;
}

FirstPhotonResult first_photon_correction(const detect::DetectionsReader& det, const GeigerNoiseParams& rates,
                                          const std::vector<float>& background, uint32_t window_pulses) {
    const sim::CubeHeader& h = det.cube_header();
    const detect::EmittedPulse pulse(h);
    const uint32_t n_px = h.rows * h.cols;
    const uint64_t n_pulses = det.pulses().size();
    const double armed_s = std::max(0.0, h.n_bins * h.gate_delta_s - rates.arming_delay_s);
    const double eff = rates.pde * rates.fill_factor;
    FirstPhotonResult res;
    res.window_pulses = window_pulses;
    res.correction_s.assign(det.detections().size(), 0.0);
    // First fires per (window, pixel), and the detections that are first fires.
    const uint64_t n_windows = (n_pulses + window_pulses - 1) / window_pulses;
    std::vector<uint32_t> fired(n_windows * n_px, 0);
    std::vector<double> noise_mu(n_windows * n_px, 0.0);
    for (const auto& d : det.detections())
        if (d.return_number == 1) ++fired[(d.pulse / window_pulses) * n_px + d.row * h.cols + d.col];
    for (uint64_t p = 0; p < n_pulses; ++p)
        for (uint32_t i = 0; i < n_px; ++i) {
            const double b = background.empty() ? 0.0 : background[p * n_px + i];
            noise_mu[(p / window_pulses) * n_px + i] += (eff * b + rates.dark_count_rate_hz) * armed_s;
        }
    // b(μ) on a log grid, interpolated: μ from 1e-3 to 1e4.
    constexpr int kGrid = 241;
    std::vector<double> grid_b(kGrid);
    auto mu_at = [](int k) { return std::pow(10.0, -3.0 + 7.0 * k / (kGrid - 1)); };
    for (int k = 0; k < kGrid; ++k) grid_b[size_t(k)] = first_photon_bias_s(pulse, mu_at(k));
    auto bias = [&](double mu) {
        if (mu <= mu_at(0)) return first_photon_bias_s(pulse, mu);
        const double x = std::min(double(kGrid - 1) - 1e-9, (std::log10(mu) + 3.0) / 7.0 * (kGrid - 1));
        const int k = int(x);
        return grid_b[size_t(k)] + (x - k) * (grid_b[size_t(k) + 1] - grid_b[size_t(k)]);
    };
    std::vector<double> mu_of(n_windows * n_px, 0.0), sigma_of(n_windows * n_px, 0.0);
    std::vector<uint8_t> saturated(n_windows * n_px, 0);
    for (uint64_t w = 0; w < n_windows; ++w) {
        const double N = double(std::min<uint64_t>(window_pulses, n_pulses - w * window_pulses));
        for (uint32_t i = 0; i < n_px; ++i) {
            const size_t k = w * n_px + i;
            if (fired[k] == 0) continue;
            ++res.windows;
            const double P = fired[k] / N;
            const double mu_noise = noise_mu[k] / N;
            double mu_total;
            if (fired[k] >= N) {
                mu_total = std::log(2 * N);  // every pulse fired: a lower bound
                saturated[k] = 1, ++res.saturated_windows;
            } else {
                mu_total = -std::log1p(-P);
                const double sigma_mu = std::sqrt(P / (N * (1 - P)));
                const double m = std::max(1e-6, mu_total - mu_noise);
                sigma_of[k] = std::abs(bias(m + sigma_mu) - bias(std::max(1e-6, m - sigma_mu))) / 2;
            }
            mu_of[k] = std::max(0.0, mu_total - mu_noise);
        }
    }
    double sum_mu = 0, sum_c = 0, sum_u = 0;
    uint64_t n_u = 0;
    const auto& all = det.detections();
    for (size_t j = 0; j < all.size(); ++j) {
        const auto& d = all[j];
        if (d.return_number != 1) continue;
        const size_t k = (d.pulse / window_pulses) * n_px + d.row * h.cols + d.col;
        const double mu = mu_of[k];
        if (!(mu > 0)) continue;
        res.correction_s[j] = bias(mu);
        ++res.corrected, sum_mu += mu, sum_c += res.correction_s[j];
        if (!saturated[k]) sum_u += sigma_of[k], ++n_u;
    }
    if (res.corrected) res.mean_mu = sum_mu / res.corrected, res.mean_correction_s = sum_c / res.corrected;
    if (n_u) res.mean_uncertainty_s = sum_u / n_u;
    return res;
}

}  // namespace photongate::products
