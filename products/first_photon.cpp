#include "products/first_photon.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "detect/first_fire.h"
#include "sim/core/check.h"

namespace photongate::products {
namespace {

constexpr int kMuGrid = 281;  // log-spaced μ from 1e-3 to 1e4
constexpr double kLogMuLo = -3.0, kLogMuHi = 4.0;
constexpr int kPhases = 16;                   // arrival phases within a bin
constexpr double kOutlierSigmas = 5.0;        // spread estimate: robust clip
constexpr uint64_t kMaxSpreadSamples = 4096;  // pulses sampled for each pixel's spread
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
            for (int k = 0; k < n; ++k)
                m[size_t(k)] =
                    mu * (pulse.cdf(k * bin_s + bin_s - tau) - pulse.cdf(k * bin_s - tau));
            const detect::FirstFireMoments ff = detect::first_fire_moments(m, bin_s);
            const double e = ff.mean_s - tau;
            s1 += e, s2 += e * e, var += ff.var_s2;
        }
        const double mean_e = s1 / kPhases;
        log_mu_.push_back(log_mu);
        bias_.push_back(mean_e - pulse.mean_s());
        sigma_.push_back(std::sqrt(var / kPhases + std::max(0.0, s2 / kPhases - mean_e * mean_e) +
                                   jitter_s * jitter_s));
    }
}

double FirstFireModel::interpolate(const std::vector<double>& v, double mu) const {
    const double x = std::clamp(
        (std::log10(std::max(mu, 1e-300)) - kLogMuLo) / (kLogMuHi - kLogMuLo) * (kMuGrid - 1), 0.0,
        double(kMuGrid - 1));
    const int k = std::min(int(x), kMuGrid - 2);
    return v[size_t(k)] + (x - k) * (v[size_t(k) + 1] - v[size_t(k)]);
}

double FirstFireModel::bias_s(double mu) const {
    return mu < 1e-3 ? bias_.front() * mu / 1e-3 : interpolate(bias_, mu);
}
double FirstFireModel::sigma_s(double mu) const {
    return interpolate(sigma_, mu);
}

double FirstFireModel::mu_from_sigma(double s) const {
    // s(μ) is flat at low μ and decreases above μ ≈ 1: search the decreasing part.
    const int first = int((0.0 - kLogMuLo) / (kLogMuHi - kLogMuLo) * (kMuGrid - 1));  // μ = 1
    if (s >= sigma_[size_t(first)]) return 1.0;
    for (int k = first; k + 1 < kMuGrid; ++k)
        if (sigma_[size_t(k + 1)] <= s) {
            const double a = (sigma_[size_t(k)] - s) / (sigma_[size_t(k)] - sigma_[size_t(k + 1)]);
            return std::pow(10.0,
                            log_mu_[size_t(k)] + a * (log_mu_[size_t(k + 1)] - log_mu_[size_t(k)]));
        }
    return std::pow(10.0, kLogMuHi);
}

namespace {

// Each pixel's spread stencil: its fire time less a slope-cancelling combination Σ w_j t_j of
// neighbours, fixed by its place in the array: the mean of its four neighbours inside, the mean
// of the two along the edge on an edge, the mean of its two neighbours at a corner.
// var(d) = s_p² + Σ w_j² s_j².
struct Stencil {
    std::vector<std::pair<uint32_t, double>> terms;  // (pixel, weight)
};

std::vector<Stencil> spread_stencils(uint32_t rows, uint32_t cols) {
    std::vector<Stencil> st(size_t(rows) * cols);
    auto idx = [&](uint32_t r, uint32_t c) { return r * cols + c; };
    for (uint32_t r = 0; r < rows; ++r)
        for (uint32_t c = 0; c < cols; ++c) {
            auto& t = st[idx(r, c)].terms;
            const bool inner_r = r > 0 && r + 1 < rows, inner_c = c > 0 && c + 1 < cols;
            if (inner_r && inner_c) {
                t = {{idx(r - 1, c), 0.25},
                     {idx(r + 1, c), 0.25},
                     {idx(r, c - 1), 0.25},
                     {idx(r, c + 1), 0.25}};
            } else if (inner_c) {
                t = {{idx(r, c - 1), 0.5}, {idx(r, c + 1), 0.5}};
            } else if (inner_r) {
                t = {{idx(r - 1, c), 0.5}, {idx(r + 1, c), 0.5}};
            } else if (rows >= 2 && cols >= 2) {
                // A corner: the mean of its two neighbours. It leaves half of the terrain's slope
                // along the diagonal in d (a second difference would cancel it but weights the
                // neighbours' own spread by 4 + 1); over a pixel's spacing that is small against
                // the first-fire spread (docs/calibration.md).
                t = {{idx(r == 0 ? 1 : r - 1, c), 0.5}, {idx(r, c == 0 ? 1 : c - 1), 0.5}};
            }
        }
    return st;
}

// The pixel's first fire of each pulse (NaN where it did not fire), from the pulse's detections.
void first_fires(const detect::DetectionsReader& det, uint64_t pulse, std::vector<double>& t) {
    const sim::CubeHeader& h = det.cube_header();
    const auto& all = det.detections();
    const sim::PulseRecord& r = det.pulses()[pulse];
    std::fill(t.begin(), t.end(), std::nan(""));
    for (uint64_t j = r.span_start; j < r.span_start + r.span_count && j < all.size(); ++j)
        if (all[j].return_number == 1 && all[j].pulse == pulse)
            t[size_t(all[j].row) * h.cols + all[j].col] = all[j].time_s;
}

}  // namespace

FirstPhotonResult first_photon_correction(const detect::DetectionsReader& det,
                                          const GeigerNoiseParams& rates,
                                          const std::vector<float>& background,
                                          uint32_t window_pulses) {
    PG_CHECK_OP(window_pulses, >, 0u);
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
    std::vector<double> t(n_px);

    // Pass 1: each pixel's fire-time spread, from up to kMaxSpreadSamples pulses spread over the
    // file; then s_p² = var(d_p) − Σ w_j² s_j², solved by fixed-point iteration (neighbours of
    // different strength, e.g. towards the beam's centre, have different s).
    const std::vector<Stencil> stencils = spread_stencils(h.rows, h.cols);
    const uint64_t stride = std::max<uint64_t>(1, n_pulses / kMaxSpreadSamples);
    std::vector<std::vector<float>> spread(n_px);
    for (uint64_t p = 0; p < n_pulses; p += stride) {
        first_fires(det, p, t);
        for (uint32_t i = 0; i < n_px; ++i) {
            if (std::isnan(t[i]) || stencils[i].terms.empty()) continue;
            double d = t[i];
            for (const auto& [j, w] : stencils[i].terms) d -= w * t[j];
            if (!std::isnan(d)) spread[i].push_back(float(d));
        }
    }
    std::vector<double> var_d(n_px, -1.0), tmp;
    for (uint32_t i = 0; i < n_px; ++i) {
        const std::vector<float>& d = spread[i];
        if (d.size() < kMinSpreadSamples) continue;
        tmp.assign(d.begin(), d.end());
        const double med = median(tmp);
        for (double& x : tmp) x = std::abs(x - med);
        const double robust = 1.4826 * median(tmp);
        double s1 = 0, s2 = 0;
        size_t n = 0;
        for (float x : d)
            if (std::abs(x - med) <= kOutlierSigmas * robust) s1 += x, s2 += double(x) * x, ++n;
        if (n >= kMinSpreadSamples) var_d[i] = std::max(0.0, s2 / n - (s1 / n) * (s1 / n));
    }
    spread.clear();
    std::vector<double> s2(n_px, 0.0);
    for (uint32_t i = 0; i < n_px; ++i) {
        double w2 = 1;
        for (const auto& [j, w] : stencils[i].terms) w2 += w * w;
        s2[i] = var_d[i] > 0 ? var_d[i] / w2 : 0.0;
    }
    for (int iter = 0; iter < 20; ++iter) {
        std::vector<double> next = s2;
        for (uint32_t i = 0; i < n_px; ++i) {
            if (!(var_d[i] > 0)) continue;
            double others = 0;
            for (const auto& [j, w] : stencils[i].terms) others += w * w * s2[j];
            next[i] = std::max(0.05 * var_d[i], var_d[i] - others);
        }
        s2.swap(next);
    }
    std::vector<double> mu_spread(n_px, 0.0);
    for (uint32_t i = 0; i < n_px; ++i)
        if (var_d[i] > 0) mu_spread[i] = model.mu_from_sigma(std::sqrt(s2[i]));

    // Pass 2, window by window: μ per pixel from its fire fraction (or its spread where every
    // pulse fired), applied to the window's first fires.
    std::vector<uint32_t> fired(n_px);
    std::vector<double> noise_mu(n_px), mu(n_px), sigma(n_px);
    std::vector<uint8_t> saturated(n_px);
    double sum_mu = 0, sum_c = 0, sum_u = 0;
    uint64_t n_u = 0;
    for (uint64_t first = 0; first < n_pulses; first += window_pulses) {
        const uint64_t last = std::min<uint64_t>(n_pulses, first + window_pulses);
        const double N = double(last - first);
        std::fill(fired.begin(), fired.end(), 0u);
        std::fill(noise_mu.begin(), noise_mu.end(), 0.0);
        for (uint64_t p = first; p < last; ++p) {
            const sim::PulseRecord& r = det.pulses()[p];
            for (uint64_t j = r.span_start; j < r.span_start + r.span_count && j < all.size(); ++j)
                if (all[j].return_number == 1) ++fired[size_t(all[j].row) * h.cols + all[j].col];
            for (uint32_t i = 0; i < n_px; ++i) {
                const double b = background.empty() ? 0.0 : background[size_t(p) * n_px + i];
                noise_mu[i] += (eff * b + rates.dark_count_rate_hz) * armed_s;
            }
        }
        for (uint32_t i = 0; i < n_px; ++i) {
            mu[i] = 0, sigma[i] = 0, saturated[i] = 0;
            if (fired[i] == 0) continue;
            ++res.windows;
            const double mu_noise = noise_mu[i] / N;
            if (fired[i] >= N) {
                saturated[i] = 1, ++res.saturated_windows;
                const double floor_mu = std::log(2 * N) - mu_noise;
                if (mu_spread[i] > floor_mu) ++res.saturated_from_spread;
                mu[i] = std::max(floor_mu, mu_spread[i]);
                continue;
            }
            const double P = fired[i] / N;
            mu[i] = std::max(0.0, -std::log1p(-P) - mu_noise);
            const double sigma_mu = std::sqrt(P / (N * (1 - P)));
            sigma[i] = std::abs(model.bias_s(mu[i] + sigma_mu) -
                                model.bias_s(std::max(0.0, mu[i] - sigma_mu))) /
                       2;
        }
        for (uint64_t p = first; p < last; ++p) {
            const sim::PulseRecord& r = det.pulses()[p];
            for (uint64_t j = r.span_start; j < r.span_start + r.span_count && j < all.size();
                 ++j) {
                if (all[j].return_number != 1) continue;
                const size_t i = size_t(all[j].row) * h.cols + all[j].col;
                if (!(mu[i] > 0)) continue;
                res.correction_s[j] = model.bias_s(mu[i]);
                ++res.corrected, sum_mu += mu[i], sum_c += res.correction_s[j];
                if (!saturated[i]) sum_u += sigma[i], ++n_u;
            }
        }
    }
    if (res.corrected)
        res.mean_mu = sum_mu / res.corrected, res.mean_correction_s = sum_c / res.corrected;
    if (n_u) res.mean_uncertainty_s = sum_u / n_u;
    return res;
}

}  // namespace photongate::products
