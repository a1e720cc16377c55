#include "detect/range_calibration.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <nlohmann/json.hpp>

#include "sim/core/error.h"

namespace photongate::detect {

EmittedPulse::EmittedPulse(const sim::CubeHeader& h) : t_(h.pulse_cdf_t_s), f_(h.pulse_cdf) {
    if (t_.size() >= 2) {
        lo_ = t_.front(), hi_ = t_.back();
        // Centroid of the piecewise-constant density between the table's samples.
        for (size_t i = 0; i + 1 < t_.size(); ++i)
            mean_ += (f_[i + 1] - f_[i]) * 0.5 * (t_[i] + t_[i + 1]);
        return;
    }
    // A cube written before the table existed: only a Gaussian can be rebuilt from its σ.
    if (h.pulse_shape != "gaussian")
        throw InputError("cube", "@pulse_shape = \"" + h.pulse_shape +
                                     "\" and no @pulse_cdf table (a cube from before the table "
                                     "existed): simulate it again");
    sigma_ = h.pulse_sigma_s;
    if (!(sigma_ > 0))
        throw InputError("cube",
                         "the pulse has no width and no @pulse_cdf table: it cannot be calibrated");
    lo_ = -7.5 * sigma_, hi_ = 7.5 * sigma_;
}

double EmittedPulse::cdf(double dt_s) const {
    if (t_.empty()) return 0.5 * std::erfc(-dt_s / (sigma_ * std::sqrt(2.0)));
    if (dt_s <= t_.front()) return 0.0;
    if (dt_s >= t_.back()) return 1.0;
    const size_t i = size_t(std::upper_bound(t_.begin(), t_.end(), dt_s) - t_.begin()) - 1;
    const double a = (dt_s - t_[i]) / (t_[i + 1] - t_[i]);
    return f_[i] + a * (f_[i + 1] - f_[i]);
}

double EmittedPulse::cdf(double dt_s, size_t& hint) const {
    if (t_.empty()) return cdf(dt_s);
    if (dt_s <= t_.front()) return 0.0;
    if (dt_s >= t_.back()) return 1.0;
    // The largest i with t_[i] ≤ dt_s, as upper_bound − 1 finds it.
    size_t i = hint < t_.size() - 1 && t_[hint] <= dt_s ? hint : 0;
    while (t_[i + 1] <= dt_s) ++i;
    hint = i;
    const double a = (dt_s - t_[i]) / (t_[i + 1] - t_[i]);
    return f_[i] + a * (f_[i + 1] - f_[i]);
}

namespace {

// Where `at` falls on an increasing x, in log x: entry i and the fraction a towards i + 1,
// clamped at the ends (a = 0 at the first entry, i = last with a = 0 past the last).
struct LogPosition {
    size_t i = 0;
    double a = 0.0;
    double of(const std::vector<double>& y) const {
        return a == 0.0 ? y[i] : y[i] + a * (y[i + 1] - y[i]);
    }
};
LogPosition log_position(const std::vector<double>& x, double at) {
    if (x.size() == 1 || !(at > x.front())) return {0, 0.0};
    if (at >= x.back()) return {x.size() - 1, 0.0};
    const size_t i = size_t(std::upper_bound(x.begin(), x.end(), at) - x.begin()) - 1;
    return {i, std::log(at / x[i]) / std::log(x[i + 1] / x[i])};
}

}  // namespace

double log_interp(const std::vector<double>& x, const std::vector<double>& y, double at,
                  double fallback) {
    return x.empty() ? fallback : log_position(x, at).of(y);
}

namespace {

// t0 + walk(A) + b(A)·clamp(w − reference(A), ±3σ_w(A)); the width term only with a finite w
// and a reference column.
double corrected(const RangeCalibration& c, double amplitude, double width_s,
                 const std::vector<double>& reference_width_s) {
    if (c.method == CalibrationMethod::kNone) return 0.0;
    if (c.method == CalibrationMethod::kT0 || c.walk_amplitude.empty()) return c.t0_s;
    const LogPosition at = log_position(c.walk_amplitude, amplitude);
    double t = c.t0_s + at.of(c.walk_s);
    if (std::isfinite(width_s) && !c.walk_width_slope.empty() && !reference_width_s.empty()) {
        const double slope = at.of(c.walk_width_slope);
        if (slope != 0.0) {
            const double sigma = at.of(c.walk_width_sigma_s);
            t += slope * std::clamp(width_s - at.of(reference_width_s), -3 * sigma, 3 * sigma);
        }
    }
    return t;
}

}  // namespace

double RangeCalibration::correction_s(double amplitude, double width_s) const {
    return corrected(*this, amplitude, width_s, walk_width_s);
}

double RangeCalibration::noiseless_correction_s(double amplitude, double width_s) const {
    return corrected(*this, amplitude, width_s, walk_width_noiseless_s);
}

double RangeCalibration::detection_probability(double a) const {
    return log_interp(true_amplitude, detected_fraction, a, 1.0);
}

double RangeCalibration::residual_after_correction_s(double a) const {
    return log_interp(true_amplitude, residual_by_true_s, a, 0.0);
}

double RangeCalibration::timing_sigma_s(double a) const {
    return log_interp(true_amplitude, sigma_by_true_s, a, 0.0);
}

std::string RangeCalibration::to_json() const {
    nlohmann::json j;
    j["method"] = calibration_method_name(method);
    j["t0_s"] = t0_s;
    j["t0_phase_sigma_s"] = t0_phase_sigma_s;
    nlohmann::json walk = nlohmann::json::array();
    for (size_t i = 0; i < walk_amplitude.size(); ++i) {
        nlohmann::json e = {{"amplitude", walk_amplitude[i]},
                            {"walk_s", walk_s[i]},
                            {"sigma_s", walk_sigma_s[i]},
                            {"shots", walk_shots[i]}};
        if (!walk_width_slope.empty())
            e["width_s"] = walk_width_s[i], e["width_sigma_s"] = walk_width_sigma_s[i],
            e["width_slope"] = walk_width_slope[i];
        walk.push_back(e);
    }
    j["walk_table"] = walk;
    nlohmann::json by_true = nlohmann::json::array();
    for (size_t i = 0; i < true_amplitude.size(); ++i)
        by_true.push_back({{"true_amplitude", true_amplitude[i]},
                           {"detected_fraction", detected_fraction[i]},
                           {"residual_s", residual_by_true_s[i]},
                           {"sigma_s", sigma_by_true_s[i]}});
    j["by_true_amplitude"] = by_true;
    j["shots"] = shots;
    j["shots_detected"] = shots_detected;
    j["residual_mean_s"] = residual_mean_s;
    j["residual_rms_s"] = residual_rms_s;
    j["basis"] = basis;
    return j.dump();
}

void write_calibration(h5::Location& file, const RangeCalibration& c) {
    h5::Location g = file.create_group("calibration");
    g.write_attr("method", std::string(calibration_method_name(c.method)));
    g.write_attr("t0_s", c.t0_s);
    g.write_attr("t0_phase_sigma_s", c.t0_phase_sigma_s);
    g.write_attr("shots", int64_t(c.shots));
    g.write_attr("shots_detected", int64_t(c.shots_detected));
    g.write_attr("residual_mean_s", c.residual_mean_s);
    g.write_attr("residual_rms_s", c.residual_rms_s);
    g.write_attr("basis", c.basis);
    const uint64_t n = c.walk_amplitude.size();
    if (n == 0) return;
    g.write<double>("walk_amplitude", c.walk_amplitude, {n}, false);
    g.write<double>("walk_s", c.walk_s, {n}, false);
    g.write<double>("walk_sigma_s", c.walk_sigma_s, {n}, false);
    g.write<uint32_t>("walk_shots", c.walk_shots, {n}, false);
    if (!c.walk_width_slope.empty()) {
        g.write<double>("walk_width_s", c.walk_width_s, {n}, false);
        g.write<double>("walk_width_sigma_s", c.walk_width_sigma_s, {n}, false);
        g.write<double>("walk_width_slope", c.walk_width_slope, {n}, false);
        if (!c.walk_width_noiseless_s.empty())
            g.write<double>("walk_width_noiseless_s", c.walk_width_noiseless_s, {n}, false);
    }
    const uint64_t m = c.true_amplitude.size();
    if (m == 0) return;
    g.write<double>("true_amplitude", c.true_amplitude, {m}, false);
    g.write<double>("detected_fraction", c.detected_fraction, {m}, false);
    g.write<double>("residual_by_true_s", c.residual_by_true_s, {m}, false);
    g.write<double>("sigma_by_true_s", c.sigma_by_true_s, {m}, false);
}

RangeCalibration read_calibration(const h5::Location& file) {
    RangeCalibration c;
    if (!file.exists("calibration")) return c;
    const h5::Location g = file.open_group("calibration");
    const std::string method = g.attr_string("method");
    const std::optional<CalibrationMethod> m = kCalibrationMethodNames.parse(method);
    if (!m)
        throw InputError(file.file_name(), fmt::format("/calibration @method = \"{}\": must be {}",
                                                       method, kCalibrationMethodNames.listed()));
    c.method = *m;
    c.t0_s = g.attr_double("t0_s");
    c.t0_phase_sigma_s = g.attr_double("t0_phase_sigma_s");
    c.shots = uint64_t(g.attr_int("shots"));
    c.shots_detected = uint64_t(g.attr_int("shots_detected"));
    c.residual_mean_s = g.attr_double("residual_mean_s");
    c.residual_rms_s = g.attr_double("residual_rms_s");
    c.basis = g.attr_string("basis");
    const bool table = g.exists("walk_amplitude");
    if (table != (c.method == CalibrationMethod::kT0Walk))
        throw InputError(file.file_name(), fmt::format("/calibration: @method {} {} a walk table",
                                                       method, table ? "must not have" : "needs"));
    if (table) {
        for (const char* name : {"walk_s", "walk_sigma_s", "walk_shots"})
            if (!g.exists(name))
                throw InputError(file.file_name(), fmt::format("/calibration/{} is missing", name));
        c.walk_amplitude = g.read<double>("walk_amplitude");
        c.walk_s = g.read<double>("walk_s");
        c.walk_sigma_s = g.read<double>("walk_sigma_s");
        c.walk_shots = g.read<uint32_t>("walk_shots");
        // The width term (absent in files written before it: amplitude only), whole or not at
        // all.
        constexpr const char* kWidthColumns[] = {"walk_width_s", "walk_width_sigma_s",
                                                 "walk_width_slope"};
        if (std::any_of(std::begin(kWidthColumns), std::end(kWidthColumns),
                        [&](const char* name) { return g.exists(name); })) {
            for (const char* name : kWidthColumns)
                if (!g.exists(name))
                    throw InputError(file.file_name(),
                                     fmt::format("/calibration/{} is missing", name));
            c.walk_width_s = g.read<double>("walk_width_s");
            c.walk_width_sigma_s = g.read<double>("walk_width_sigma_s");
            c.walk_width_slope = g.read<double>("walk_width_slope");
            if (g.exists("walk_width_noiseless_s"))
                c.walk_width_noiseless_s = g.read<double>("walk_width_noiseless_s");
        }
    }
    if (g.exists("true_amplitude")) {
        for (const char* name : {"detected_fraction", "residual_by_true_s", "sigma_by_true_s"})
            if (!g.exists(name))
                throw InputError(file.file_name(), fmt::format("/calibration/{} is missing", name));
        c.true_amplitude = g.read<double>("true_amplitude");
        c.detected_fraction = g.read<double>("detected_fraction");
        c.residual_by_true_s = g.read<double>("residual_by_true_s");
        c.sigma_by_true_s = g.read<double>("sigma_by_true_s");
        bool good = c.detected_fraction.size() == c.true_amplitude.size() &&
                    c.residual_by_true_s.size() == c.true_amplitude.size() &&
                    c.sigma_by_true_s.size() == c.true_amplitude.size();
        for (size_t i = 0; good && i < c.true_amplitude.size(); ++i)
            good = c.true_amplitude[i] > 0 &&
                   (i == 0 || c.true_amplitude[i] > c.true_amplitude[i - 1]) &&
                   c.detected_fraction[i] >= 0 && c.detected_fraction[i] <= 1 &&
                   std::isfinite(c.residual_by_true_s[i]) && std::isfinite(c.sigma_by_true_s[i]) &&
                   c.sigma_by_true_s[i] >= 0;
        if (!good)
            throw InputError(
                file.file_name(),
                "/calibration: the by-true-amplitude table's datasets differ in length, or "
                "hold amplitudes that do not increase, fractions outside [0, 1] or a non-finite "
                "residual");
    }
    const size_t n = c.walk_amplitude.size();
    const bool width = !c.walk_width_slope.empty();
    bool ok = c.walk_s.size() == n && c.walk_sigma_s.size() == n && c.walk_shots.size() == n &&
              std::isfinite(c.t0_s) &&
              (!width || (c.walk_width_s.size() == n && c.walk_width_sigma_s.size() == n &&
                          c.walk_width_slope.size() == n)) &&
              (c.walk_width_noiseless_s.empty() || c.walk_width_noiseless_s.size() == n);
    for (size_t i = 0; ok && width && i < n; ++i)
        ok = std::isfinite(c.walk_width_s[i]) && c.walk_width_s[i] >= 0 &&
             std::isfinite(c.walk_width_slope[i]) && std::isfinite(c.walk_width_sigma_s[i]) &&
             c.walk_width_sigma_s[i] >= 0 &&
             (c.walk_width_noiseless_s.empty() ||
              (std::isfinite(c.walk_width_noiseless_s[i]) && c.walk_width_noiseless_s[i] >= 0));
    for (size_t i = 0; ok && i < n; ++i)
        ok = std::isfinite(c.walk_s[i]) && std::isfinite(c.walk_sigma_s[i]) &&
             c.walk_sigma_s[i] >= 0 && c.walk_shots[i] > 0 && c.walk_amplitude[i] > 0 &&
             (i == 0 || c.walk_amplitude[i] > c.walk_amplitude[i - 1]);
    if (!ok)
        throw InputError(
            file.file_name(),
            "/calibration: the walk table's datasets differ in length, hold a non-finite "
            "or negative value or an empty entry, or its amplitudes do not increase");
    return c;
}

}  // namespace photongate::detect
