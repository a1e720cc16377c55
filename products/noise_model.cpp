#include "products/noise_model.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>

#include "detect/detector.h"
#include "sim/core/check.h"
#include "sim/core/config.h"
#include "sim/core/error.h"
#include "sim/core/rng.h"
#include "sim/core/units.h"

namespace photongate::products {
namespace {

constexpr double kNegInf = -std::numeric_limits<double>::infinity();

// Packs a cell index (±2^20 cells per axis) into one key.
uint64_t pack(int64_t i, int64_t j, int64_t k) {
    constexpr int64_t kOff = int64_t(1) << 20, kMask = (int64_t(1) << 21) - 1;
    return uint64_t((i + kOff) & kMask) | (uint64_t((j + kOff) & kMask) << 21) |
           (uint64_t((k + kOff) & kMask) << 42);
}

}  // namespace

GeigerNoiseParams geiger_noise_params(const std::string& detector_json, const std::string& file) {
    // The detector's own reader (detect/detector.h), so each key is read, checked and defaulted
    // in one place; its errors name the file's @detector_json and the key.
    const std::string where = file + " @detector_json";
    detect::DetectorConfig config;
    try {
        ConfigDocument doc = ConfigDocument::from_text(detector_json, where, ".");
        config = detect::read_detector(doc.root());
    } catch (const Error& e) {
        throw InputError(file, std::string("@detector_json: ") + e.what());
    }
    const auto* g = std::get_if<detect::GeigerConfig>(&config);
    if (!g)
        throw InputError(
            file,
            "the noise model needs Geiger-mode detections (@detector_json mode is not \"geiger\")");
    if (g->expected_value)
        throw InputError(file, "expected-value (noiseless) detections carry no noise to model");
    GeigerNoiseParams p;
    p.dark_count_rate_hz = g->dark_count_rate_hz;
    p.pde = g->pde;
    p.fill_factor = g->fill_factor;
    p.dead_time_s = g->dead_time_s;
    p.arming_delay_s = g->arming_delay_s;
    p.jitter_s = g->jitter_s;
    p.crosstalk_probability = g->crosstalk_probability;
    p.afterpulse_probability = g->afterpulse_probability;
    p.afterpulse_delay_s = g->afterpulse_delay_s;
    return p;
}

GeigerNoiseModel::GeigerNoiseModel(const NoiseModelInputs& in)
    : rows_(in.header.rows),
      cols_(in.header.cols),
      los_rx_(in.los_rx.begin(), in.los_rx.end()),
      params_(in.params),
      eta_(in.params.pde * in.params.fill_factor),
      max_radius_m_(in.max_radius_m) {
    const size_t pixels = size_t(rows_) * cols_;
    PG_CHECK_OP(los_rx_.size(), ==, pixels);
    PG_CHECK_OP(in.max_radius_m, >, 0.0);
    if (!in.background_rate_hz.empty()) {
        PG_CHECK_OP(in.background_rate_hz.size(), ==, in.pulses.size() * pixels);
        if (std::any_of(in.background_rate_hz.begin(), in.background_rate_hz.end(),
                        [](float b) { return b != 0.0f; }))
            background_hz_.assign(in.background_rate_hz.begin(), in.background_rate_hz.end());
    }
    const double gate_s = in.header.n_bins * in.header.gate_delta_s;

    // Detections grouped by pulse, sorted by pixel then time within each pulse.
    std::vector<uint64_t> count(in.pulses.size() + 1, 0);
    for (const auto& d : in.detections) {
        PG_CHECK_OP(size_t(d.pulse), <, in.pulses.size());
        ++count[d.pulse + 1];
    }
    std::partial_sum(count.begin(), count.end(), count.begin());
    det_pixel_.resize(in.detections.size());
    det_time_.resize(in.detections.size());
    {
        std::vector<uint64_t> next(count.begin(), count.end() - 1);
        std::vector<std::pair<uint32_t, double>> tmp(in.detections.size());
        for (const auto& d : in.detections)
            tmp[next[d.pulse]++] = {d.row * cols_ + d.col, d.time_s};
        for (size_t p = 0; p < in.pulses.size(); ++p)
            std::sort(tmp.begin() + count[p], tmp.begin() + count[p + 1]);
        for (size_t i = 0; i < tmp.size(); ++i)
            det_pixel_[i] = tmp[i].first, det_time_[i] = tmp[i].second;
    }

    pulses_.resize(in.pulses.size());
    for (size_t p = 0; p < in.pulses.size(); ++p) {
        Pulse& P = pulses_[p];
        P.g = pulse_geometry(in.header, in.pulses[p], in.pose);
        P.q_rx_from_enu = glm::conjugate(P.g.q_enu_from_rx);
        P.t_arm_s = in.pulses[p].gate_start_s + params_.arming_delay_s;
        P.t_end_s = in.pulses[p].gate_start_s + gate_s;
        P.det_begin = count[p], P.det_end = count[p + 1];
        for (uint32_t j = 0; j < pixels; ++j) {
            const double nu = rate_hz(uint32_t(p), j);
            if (nu <= 0) continue;
            double armed = 0;
            for_armed(P, j, kNegInf, [&](double t0, double t1) { armed += t1 - t0; });
            P.noise_total += nu * armed;
        }
        total_ += P.noise_total;
    }

    // Tangent-plane bins of the lines of sight.
    double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
    glm::dvec3 axis(0.0);
    for (const auto& u : los_rx_) {
        if (!(u.z > 0))
            throw InputError("detections",
                             "a pixel line of sight points backwards (los_rx z <= 0)");
        amin = std::min(amin, u.x / u.z), amax = std::max(amax, u.x / u.z);
        bmin = std::min(bmin, u.y / u.z), bmax = std::max(bmax, u.y / u.z);
        axis += u;
    }
    axis = glm::normalize(axis);
    double ifov = std::min(in.header.ifov_x_rad, in.header.ifov_y_rad);
    if (!(ifov > 0)) ifov = std::max({(amax - amin) / rows_, (bmax - bmin) / cols_, 1e-6});
    tan_bin_ = ifov;
    tan_a0_ = amin - 0.5 * ifov, tan_b0_ = bmin - 0.5 * ifov;
    tan_na_ = int((amax - tan_a0_) / ifov) + 1, tan_nb_ = int((bmax - tan_b0_) / ifov) + 1;
    std::vector<uint32_t> bin_of(pixels);
    bin_start_.assign(size_t(tan_na_) * tan_nb_ + 1, 0);
    for (uint32_t j = 0; j < pixels; ++j) {
        const auto& u = los_rx_[j];
        const int ia = std::clamp(int((u.x / u.z - tan_a0_) / ifov), 0, tan_na_ - 1);
        const int ib = std::clamp(int((u.y / u.z - tan_b0_) / ifov), 0, tan_nb_ - 1);
        bin_of[j] = uint32_t(ia * tan_nb_ + ib);
        ++bin_start_[bin_of[j] + 1];
    }
    std::partial_sum(bin_start_.begin(), bin_start_.end(), bin_start_.begin());
    bin_pixels_.resize(pixels);
    {
        std::vector<uint32_t> next(bin_start_.begin(), bin_start_.end() - 1);
        for (uint32_t j = 0; j < pixels; ++j) bin_pixels_[next[bin_of[j]]++] = j;
    }

    // Spatial hash of pulse bundles: each pulse goes into every cell within max_radius of its
    // rays, so a query looks at its own cell only.
    double cos_beta = 1.0;
    for (const auto& u : los_rx_) cos_beta = std::min(cos_beta, glm::dot(axis, u));
    const double tan_beta =
        std::sqrt(std::max(0.0, 1 - cos_beta * cos_beta)) / std::max(cos_beta, 1e-6);
    // Cells as wide as the widest bundle (plus the radius) keep the entries per pulse near the
    // number of cells along its rays.
    double widest = 0.0;
    for (const Pulse& P : pulses_) {
        const double base = glm::length(P.g.receiver_enu - P.g.source_enu);
        widest = std::max(widest, 2.0 * (kSpeedOfLight_mps * P.t_end_s / 2 + base) * tan_beta);
    }
    cell_m_ = std::max(2.0 * max_radius_m_, widest);
    const double step = 0.5 * cell_m_;
    std::vector<std::pair<uint64_t, uint32_t>> entries;
    std::vector<uint64_t> keys;
    for (size_t p = 0; p < pulses_.size(); ++p) {
        const Pulse& P = pulses_[p];
        if (P.noise_total <= 0) continue;
        const glm::dvec3 a = P.g.q_enu_from_rx * axis;
        const double base = glm::length(P.g.receiver_enu - P.g.source_enu);
        const double r_lo =
            std::max(0.0, range_from_time(P.t_arm_s, P.g.receiver_enu, P.g.source_enu, a) - base);
        const double r_hi = range_from_time(P.t_end_s, P.g.receiver_enu, P.g.source_enu, a) + base;
        if (!(r_hi > r_lo)) continue;
        keys.clear();
        const int n_steps = int(std::ceil((r_hi - r_lo) / step)) + 1;
        for (int s = 0; s < n_steps; ++s) {
            const double R = std::min(r_hi, r_lo + s * step);
            const glm::dvec3 c = P.g.receiver_enu + R * a;
            const double hs =
                R * tan_beta + max_radius_m_ + 0.5 * step + base * tan_beta + 1e-6 * R;
            const glm::dvec3 lo = glm::floor((c - hs) / cell_m_),
                             hi = glm::floor((c + hs) / cell_m_);
            for (int64_t i = int64_t(lo.x); i <= int64_t(hi.x); ++i)
                for (int64_t j = int64_t(lo.y); j <= int64_t(hi.y); ++j)
                    for (int64_t k = int64_t(lo.z); k <= int64_t(hi.z); ++k)
                        keys.push_back(pack(i, j, k));
        }
        std::sort(keys.begin(), keys.end());
        keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
        for (uint64_t k : keys) entries.push_back({k, uint32_t(p)});
    }
    std::sort(entries.begin(), entries.end());
    cell_pulses_.resize(entries.size());
    for (size_t i = 0; i < entries.size();) {
        size_t e = i;
        while (e < entries.size() && entries[e].first == entries[i].first)
            cell_pulses_[e] = entries[e].second, ++e;
        cells_[entries[i].first] = {uint32_t(i), uint32_t(e)};
        i = e;
    }
}

double GeigerNoiseModel::rate_hz(uint32_t pulse, uint32_t pixel) const {
    const double b = background_hz_.empty()
                         ? 0.0
                         : double(background_hz_[size_t(pulse) * rows_ * cols_ + pixel]);
    return params_.dark_count_rate_hz + eta_ * b;
}

uint64_t GeigerNoiseModel::cell_key(const glm::dvec3& p) const {
    const glm::dvec3 c = glm::floor(p / cell_m_);
    return pack(int64_t(c.x), int64_t(c.y), int64_t(c.z));
}

template <class F>
void GeigerNoiseModel::for_armed(const Pulse& P, uint32_t pixel, double t_from, F&& f) const {
    const auto b = det_pixel_.begin() + int64_t(P.det_begin),
               e = det_pixel_.begin() + int64_t(P.det_end);
    const auto [lo, hi] = std::equal_range(b, e, pixel);
    double start = P.t_arm_s;
    auto emit = [&](double t0, double t1) {
        t0 = std::max(t0, t_from), t1 = std::min(t1, P.t_end_s);
        if (t1 > t0) f(t0, t1);
    };
    for (auto it = lo; it != hi; ++it) {
        const double t = det_time_[size_t(it - det_pixel_.begin())];
        if (t > start) emit(start, t);
        start = std::max(start, t + params_.dead_time_s);
    }
    emit(start, P.t_end_s);
}

bool GeigerNoiseModel::armed_at(const Pulse& P, uint32_t pixel, double t) const {
    if (t < P.t_arm_s || t >= P.t_end_s) return false;
    // A detection within a few jitter σ of t is taken to be the crosstalk this fire induced.
    const double guard = 6.0 * params_.jitter_s + 1e-12;
    const auto b = det_pixel_.begin() + int64_t(P.det_begin),
               e = det_pixel_.begin() + int64_t(P.det_end);
    const auto [lo, hi] = std::equal_range(b, e, pixel);
    for (auto it = lo; it != hi; ++it) {
        const double td = det_time_[size_t(it - det_pixel_.begin())];
        if (td < t - guard && t < td + params_.dead_time_s) return false;
    }
    return true;
}

double GeigerNoiseModel::time_at_range(const Pulse& P, const glm::dvec3& u_enu, double R) const {
    return (R + glm::length(P.g.receiver_enu + R * u_enu - P.g.source_enu)) / kSpeedOfLight_mps;
}

template <class F>
void GeigerNoiseModel::for_candidate_pixels(const glm::dvec3& x, double r, F&& f) const {
    const double dist = glm::length(x);
    const uint32_t pixels = rows_ * cols_;
    if (dist <= r || x.z < 0.5 * dist || r / dist > 0.1) {
        for (uint32_t j = 0; j < pixels; ++j) f(j);
        return;
    }
    const double a0 = x.x / x.z, b0 = x.y / x.z;
    const double w = 3.0 * std::asin(r / dist) * (1.0 + a0 * a0 + b0 * b0);
    const int ia0 = std::max(0, int(std::floor((a0 - w - tan_a0_) / tan_bin_)));
    const int ia1 = std::min(tan_na_ - 1, int(std::floor((a0 + w - tan_a0_) / tan_bin_)));
    const int ib0 = std::max(0, int(std::floor((b0 - w - tan_b0_) / tan_bin_)));
    const int ib1 = std::min(tan_nb_ - 1, int(std::floor((b0 + w - tan_b0_) / tan_bin_)));
    for (int ia = ia0; ia <= ia1; ++ia)
        for (int ib = ib0; ib <= ib1; ++ib) {
            const size_t bin = size_t(ia) * tan_nb_ + ib;
            for (uint32_t k = bin_start_[bin]; k < bin_start_[bin + 1]; ++k) f(bin_pixels_[k]);
        }
}

double GeigerNoiseModel::expected_in_sphere(const glm::dvec3& p_enu, double r,
                                            const NoiseOrigin* own) const {
    PG_CHECK_OP(r, <=, max_radius_m_ * (1 + 1e-9));
    const auto it = cells_.find(cell_key(p_enu));
    if (it == cells_.end()) return 0.0;
    const double r2 = r * r;
    double sum = 0.0;
    for (uint32_t c = it->second.first; c < it->second.second; ++c) {
        const uint32_t p = cell_pulses_[c];
        const Pulse& P = pulses_[p];
        const glm::dvec3 x = P.q_rx_from_enu * (p_enu - P.g.receiver_enu);
        for_candidate_pixels(x, r, [&](uint32_t j) {
            const glm::dvec3& u = los_rx_[j];
            // |x − s0·u|², not |x|² − s0² (which cancels at long range).
            const double s0 = glm::dot(x, u), d2 = glm::dot(x - s0 * u, x - s0 * u);
            if (d2 >= r2) return;
            const double h = std::sqrt(r2 - d2), lo_s = s0 - h, hi_s = s0 + h;
            if (hi_s <= 0) return;
            const double nu = rate_hz(p, j);
            if (nu <= 0) return;
            const glm::dvec3 u_enu = P.g.q_enu_from_rx * u;
            const bool is_own = own && own->pulse == p && own->row * cols_ + own->col == j;
            const double t_from = is_own ? own->t_s + params_.dead_time_s : kNegInf;
            for_armed(P, j, t_from, [&](double t0, double t1) {
                const double R0 = range_from_time(t0, P.g.receiver_enu, P.g.source_enu, u_enu);
                const double R1 = range_from_time(t1, P.g.receiver_enu, P.g.source_enu, u_enu);
                const double lo = std::max(R0, lo_s), hi = std::min(R1, hi_s);
                if (hi > lo)
                    sum += nu * (time_at_range(P, u_enu, hi) - time_at_range(P, u_enu, lo));
            });
        });
    }
    return sum;
}

Partners single_partner(double q) {
    Partners p;
    p.own.fill(0.0);
    p.own[0] = 1 - q, p.own[1] = q;
    p.neighbour = p.own;
    return p;
}

namespace {

using Poly = PartnerDistribution;  // coefficients of a probability generating function, truncated

Poly multiply(const Poly& a, const Poly& b) {
    Poly c{};
    for (int i = 0; i < kPartnerBins; ++i)
        for (int j = 0; i + j < kPartnerBins; ++j) c[i + j] += a[i] * b[j];
    return c;
}

// g(t(s)) for g = (1 − p + p·s)^n.
Poly compose_binomial(int n, double p, const Poly& t) {
    Poly base{};
    for (int i = 0; i < kPartnerBins; ++i) base[i] = p * t[i];
    base[0] += 1 - p;
    Poly out{};
    out[0] = 1;
    for (int i = 0; i < n; ++i) out = multiply(out, base);
    return out;
}

}  // namespace

Partners GeigerNoiseModel::partners(const NoiseOrigin& o, const glm::dvec3& p_enu, double r) const {
    const Pulse& P = pulses_[o.pulse];
    const glm::dvec3 x = P.q_rx_from_enu * (p_enu - P.g.receiver_enu);
    int n0 = 0;
    double d_max = 0.0;
    const double px = params_.crosstalk_probability;
    if (px > 0) {
        const int64_t nb[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
        for (const auto& d : nb) {
            const int64_t rr = int64_t(o.row) + d[0], cc = int64_t(o.col) + d[1];
            if (rr < 0 || cc < 0 || rr >= rows_ || cc >= cols_) continue;
            const uint32_t j = uint32_t(rr * cols_ + cc);
            if (!armed_at(P, j, o.t_s)) continue;
            const glm::dvec3 perp = x - glm::dot(x, los_rx_[j]) * los_rx_[j];
            const double dist = glm::length(perp);
            if (dist < r) ++n0, d_max = std::max(d_max, dist);
        }
    }
    Poly s{};
    s[1] = 1;  // the identity s
    Poly progeny = s;
    if (n0 > 0 && 2 * d_max < r)
        for (int it = 0; it < kPartnerBins; ++it)
            progeny = multiply(s, compose_binomial(3, px, progeny));
    Poly c = compose_binomial(n0, px, progeny);
    if (params_.afterpulse_probability > 0) {
        const glm::dvec3 u_enu = P.g.q_enu_from_rx * los_rx_[o.row * cols_ + o.col];
        const double R = range_from_time(o.t_s, P.g.receiver_enu, P.g.source_enu, u_enu);
        const double t_lim = std::min(P.t_end_s, time_at_range(P, u_enu, R + r));
        const double window = t_lim - (o.t_s + params_.dead_time_s);
        if (window > 0)
            c = multiply(c, single_partner(params_.afterpulse_probability *
                                           (1.0 - std::exp(-window / params_.afterpulse_delay_s)))
                                .own);
    }
    double below = 0;
    for (int i = 0; i + 1 < kPartnerBins; ++i) below += c[i];
    c[kPartnerBins - 1] = std::max(0.0, 1.0 - below);
    Partners out;
    out.own = c;
    // A neighbour's partners, thinned: each inside with the two-sphere overlap fraction f.
    const double a = std::min(2.0, d_max / r);
    const double f = n0 > 0 ? 1.0 - 0.75 * a + a * a * a / 16.0 : 1.0;
    out.neighbour.fill(0.0);
    for (int m = 0; m < kPartnerBins; ++m) {
        double choose = 1.0;  // C(m, k)
        for (int k = 0; k <= m; ++k) {
            out.neighbour[k] += c[m] * choose * std::pow(f, k) * std::pow(1 - f, m - k);
            choose = choose * double(m - k) / double(k + 1);
        }
    }
    return out;
}

std::vector<GeigerNoiseModel::Sample> GeigerNoiseModel::sample(size_t n, uint64_t seed) const {
    std::vector<Sample> out;
    if (!(total_ > 0)) return out;
    std::vector<double> cdf(pulses_.size());
    double acc = 0;
    for (size_t p = 0; p < pulses_.size(); ++p) cdf[p] = acc += pulses_[p].noise_total;
    Rng rng(seed, 0, RngStream::kDetector, 0x4e4f495345ull);
    const uint32_t pixels = rows_ * cols_;
    out.reserve(n);
    for (size_t i = 0; i < n; ++i) {
        const size_t p = std::min(
            pulses_.size() - 1,
            size_t(std::upper_bound(cdf.begin(), cdf.end(), rng.uniform() * acc) - cdf.begin()));
        const Pulse& P = pulses_[p];
        double left = rng.uniform() * P.noise_total;
        bool placed = false;
        for (uint32_t j = 0; j < pixels && !placed; ++j) {
            const double nu = rate_hz(uint32_t(p), j);
            if (nu <= 0) continue;
            for_armed(P, j, kNegInf, [&](double t0, double t1) {
                if (placed) return;
                const double w = nu * (t1 - t0);
                if (left < w) {
                    const double t = t0 + left / nu;
                    out.push_back(
                        {{uint32_t(p), j / cols_, j % cols_, t}, georeference(P.g, los_rx_[j], t)});
                    placed = true;
                }
                left -= w;
            });
        }
    }
    return out;
}

}  // namespace photongate::products
