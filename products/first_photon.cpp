#include "products/first_photon.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "detect/first_fire.h"

namespace photongate::products {
namespace {

constexpr int kMuGrid = 281;            // log-spaced μ from 1e-3 to 1e4
constexpr double kLogMuLo = -3.0, kLogMuHi = 4.0;
constexpr int kPhases = 16;             // arrival phases within a bin
constexpr double kOutlierSigmas = 5.0;  // spread estimate: robust clip
constexpr size_t kMaxSpreadSamples = 50000;  // per pixel
constexpr double kMinSpreadSamples = 30;

double median(std::vector<double>& v) {
    const size_t m = v.size() / 2;
    std::nth_element(v.begin(), v.begin() + long(m), v.end());
    return v[m];
}

}  // namespace

FirstFireModel::FirstFireModel(const detect::EmittedPulse& pulse, double bin_s, double jitter_s) {
    std::vector<double> m;
    for (int g = 0; g < kMuGrid; ++g) {
        const double log_mu = kLogMuLo + (kLogMuHi - kLogMuLo) * g / (kMuGrid - 1);
        const double mu = std::pow(10.0, log_mu);
        double s1 = 0, s2 = 0, var = 0;
        for (int j = 0; j < kPhases; ++j) {
            // The return arrives tau after the start of bin 0 (the pulse's peak at tau).
            const double tau = -pulse.lo_s() + bin_s * (j + 0.5) / kPhases;
            const int n = int(std::ceil((tau + pulse.hi_s()) / bin_s)) + 1;
            m.assign(size_t(n), 0.0);
            for (int k = 0; k < n; ++k) m[size_t(k)] = mu * (pulse.cdf(k * bin_s + bin_s - tau) - pulse.cdf(k * bin_s - tau));
            const detect::FirstFireMoments ff = detect::first_fire_moments(m, bin_s);
            const double e = ff.mean_s - tau;
            s1 += e, s2 += e * e, var += ff.var_s2;
        }
        const double mean_e = s1 / kPhases;
        log_mu_.push_back(log_mu);
        bias_.push_back(mean_e - pulse.mean_s());
        sigma_.push_back(std::sqrt(var / kPhases + std::max(0.0, s2 / kPhases - mean_e * mean_e) + jitter_s * jitter_s));
    }
}

double FirstFireModel::interpolate(const std::vector<double>& v, double mu) const {
    const double x = std::clamp((std::log10(std::max(mu, 1e-300)) - kLogMuLo) / (kLogMuHi - kLogMuLo) * (kMuGrid - 1), 0.0,
                                double(kMuGrid - 1));
    const int k = std::min(int(x), kMuGrid - 2);
    return v[size_t(k)] + (x - k) * (v[size_t(k) + 1] - v[size_t(k)]);
}

double FirstFireModel::bias_s(double mu) const { return mu < 1e-3 ? bias_.front() * mu / 1e-3 : interpolate(bias_, mu); }
double FirstFireModel::sigma_s(double mu) const { return interpolate(sigma_, mu); }

double FirstFireModel::mu_from_sigma(double s) const {
    // s(μ) is flat at low μ and decreases above μ ≈ 1: search the decreasing part.
    const int first = int((0.0 - kLogMuLo) / (kLogMuHi - kLogMuLo) * (kMuGrid - 1));  // μ = 1
    if (s >= sigma_[size_t(first)]) return 1.0;
    for (int k = first; k + 1 < kMuGrid; ++k)
        if (sigma_[size_t(k + 1)] <= s) {
            const double a = (sigma_[size_t(k)] - s) / (sigma_[size_t(k)] - sigma_[size_t(k + 1)]);
            return std::pow(10.0, log_mu_[size_t(k)] + a * (log_mu_[size_t(k + 1)] - log_mu_[size_t(k)]));
        }
    return std::pow(10.0, kLogMuHi);
}

FirstPhotonResult first_photon_correction(const detect::DetectionsReader& det, const GeigerNoiseParams& rates,
                                          const std::vector<float>& background, uint32_t window_pulses) {
    const sim::CubeHeader& h = det.cube_header();
    const FirstFireModel model(detect::EmittedPulse(h), h.gate_delta_s, rates.jitter_s);
    const uint32_t n_px = h.rows * h.cols;
    const uint64_t n_pulses = det.pulses().size();
    const double armed_s = std::max(0.0, h.n_bins * h.gate_delta_s - rates.arming_delay_s);
    const double eff = rates.pde * rates.fill_factor;
    const auto& all = det.detections();
    FirstPhotonResult res;
    res.window_pulses = window_pulses;
    res.correction_s.assign(all.size(), 0.0);

    // Fires per (window, pixel) and the expected noise events there.
    const uint64_t n_windows = (n_pulses + window_pulses - 1) / window_pulses;
    std::vector<uint32_t> fired(n_windows * n_px, 0);
    std::vector<double> noise_mu(n_windows * n_px, 0.0);
    for (const auto& d : all)
        if (d.return_number == 1) ++fired[(d.pulse / window_pulses) * n_px + d.row * h.cols + d.col];
    for (uint64_t p = 0; p < n_pulses; ++p)
        for (uint32_t i = 0; i < n_px; ++i) {
            const double b = background.empty() ? 0.0 : background[p * n_px + i];
            noise_mu[(p / window_pulses) * n_px + i] += (eff * b + rates.dark_count_rate_hz) * armed_s;
        }

    // The fire-time spread per pixel: its time less the mean of its fired 4-neighbours.
    std::vector<std::vector<double>> spread(n_px);
    std::vector<std::vector<double>> inv_k(n_px);
    std::vector<double> t_first(n_px);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (uint64_t p = 0; p < n_pulses; ++p) {
        std::fill(t_first.begin(), t_first.end(), nan);
        const sim::PulseRecord& r = det.pulses()[p];
        for (uint64_t j = r.span_start; j < r.span_start + r.span_count && j < all.size(); ++j)
            if (all[j].return_number == 1) t_first[all[j].row * h.cols + all[j].col] = all[j].time_s;
        for (uint32_t row = 0; row < h.rows; ++row)
            for (uint32_t col = 0; col < h.cols; ++col) {
                const uint32_t i = row * h.cols + col;
                if (std::isnan(t_first[i]) || spread[i].size() >= kMaxSpreadSamples) continue;
                double sum = 0;
                int k = 0;
                auto add = [&](uint32_t rr, uint32_t cc) {
                    const double t = t_first[rr * h.cols + cc];
                    if (!std::isnan(t)) sum += t, ++k;
                };
                if (row > 0) add(row - 1, col);
                if (row + 1 < h.rows) add(row + 1, col);
                if (col > 0) add(row, col - 1);
                if (col + 1 < h.cols) add(row, col + 1);
                if (k < 2) continue;
                spread[i].push_back(t_first[i] - sum / k);
                inv_k[i].push_back(1.0 / k);
            }
    }
    std::vector<double> mu_spread(n_px, 0.0);
    for (uint32_t i = 0; i < n_px; ++i) {
        std::vector<double>& d = spread[i];
        if (d.size() < kMinSpreadSamples) continue;
        std::vector<double> tmp = d;
        const double med = median(tmp);
        for (double& x : tmp) x = std::abs(x - med);
        const double robust = 1.4826 * median(tmp);
        double s1 = 0, s2 = 0, f = 0;
        size_t n = 0;
        for (size_t j = 0; j < d.size(); ++j)
            if (std::abs(d[j] - med) <= kOutlierSigmas * robust) s1 += d[j], s2 += d[j] * d[j], f += 1 + inv_k[i][j], ++n;
        if (n < kMinSpreadSamples) continue;
        const double var = std::max(0.0, s2 / n - (s1 / n) * (s1 / n));
        mu_spread[i] = model.mu_from_sigma(std::sqrt(var / (f / n)));
    }

    // μ per (window, pixel).
    std::vector<double> mu_of(n_windows * n_px, 0.0), sigma_of(n_windows * n_px, 0.0);
    std::vector<uint8_t> saturated(n_windows * n_px, 0);
    for (uint64_t w = 0; w < n_windows; ++w) {
        const double N = double(std::min<uint64_t>(window_pulses, n_pulses - w * window_pulses));
        for (uint32_t i = 0; i < n_px; ++i) {
            const size_t k = w * n_px + i;
            if (fired[k] == 0) continue;
            ++res.windows;
            const double mu_noise = noise_mu[k] / N;
            if (fired[k] >= N) {
                saturated[k] = 1, ++res.saturated_windows;
                const double bound = std::log(2 * N) - mu_noise;
                if (mu_spread[i] > bound) ++res.saturated_from_spread;
                mu_of[k] = std::max(bound, mu_spread[i]);
                continue;
            }
            const double P = fired[k] / N;
            const double mu = std::max(0.0, -std::log1p(-P) - mu_noise);
            const double sigma_mu = std::sqrt(P / (N * (1 - P)));
            sigma_of[k] = std::abs(model.bias_s(mu + sigma_mu) - model.bias_s(std::max(0.0, mu - sigma_mu))) / 2;
            mu_of[k] = mu;
        }
    }
    double sum_mu = 0, sum_c = 0, sum_u = 0;
    uint64_t n_u = 0;
    for (size_t j = 0; j < all.size(); ++j) {
        const auto& d = all[j];
        if (d.return_number != 1) continue;
        const size_t k = (d.pulse / window_pulses) * n_px + d.row * h.cols + d.col;
        if (!(mu_of[k] > 0)) continue;
        res.correction_s[j] = model.bias_s(mu_of[k]);
        ++res.corrected, sum_mu += mu_of[k], sum_c += res.correction_s[j];
        if (!saturated[k]) sum_u += sigma_of[k], ++n_u;
    }
    if (res.corrected) res.mean_mu = sum_mu / res.corrected, res.mean_correction_s = sum_c / res.corrected;
    if (n_u) res.mean_uncertainty_s = sum_u / n_u;
    return res;
}

}  // namespace photongate::products
