#include "apps/error_budget.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "detect/apd_linear.h"
#include "products/georef.h"
#include "sim/core/units.h"
#include "sim/sim_records.h"

namespace photongate::app {
namespace {

constexpr double kHalfC = 0.5 * kSpeedOfLight_mps;

// Mean and variance of τ ∈ [0, Δ] with density ∝ exp(−μ τ/Δ) (a constant rate inside a bin,
// conditional on the fire falling in it), in units of Δ.
void in_bin_moments(double mu, double& mean, double& var) {
    if (mu < 1e-4) {
        mean = 0.5 - mu / 12.0;
        var = 1.0 / 12.0;
        return;
    }
    const double em1 = std::expm1(mu);
    mean = 1.0 / mu - 1.0 / em1;
    var = 1.0 / (mu * mu) - (em1 + 1.0) / (em1 * em1);
    var = std::max(var, 0.0);
}

struct Accum {
    double w = 0;  // Σ weights (expected detections)
    double bias = 0, var_range = 0, var_nav = 0, nav_bias = 0, nav_bias2 = 0;
    double cos_theta = 0, theta = 0, range = 0;
    double var_spread = 0, var_detector = 0;  // s² (return spread) and the detector's timing part
    void add(double wt, double b, double vr, double vn, double nb, double ct, double th, double r, double vs, double vd) {
        w += wt, bias += wt * b, var_range += wt * vr, var_nav += wt * vn, nav_bias += wt * nb, nav_bias2 += wt * nb * nb;
        cos_theta += wt * ct, theta += wt * th, range += wt * r, var_spread += wt * vs, var_detector += wt * vd;
    }
};

double total_sigma(const sim::SpectralNoise& n, double white) { return std::sqrt(white * white + n.sigma() * n.sigma()); }

}  // namespace

ErrorBudget compute_error_budget(const std::filesystem::path& cube_path, const sim::SimConfig& simcfg,
                                 const detect::DetectorConfig& detector, const products::DemOptions& dem,
                                 double density_pts_m2) {
    const sim::CubeReader cube(cube_path);
    const sim::CubeHeader& h = cube.header();
    const double delta = h.gate_delta_s;
    const auto& nav = simcfg.platform.navigation;
    const glm::dvec3 att_sigma{total_sigma(nav.drift.attitude[0], nav.attitude_sigma_rad.x),
                               total_sigma(nav.drift.attitude[1], nav.attitude_sigma_rad.y),
                               total_sigma(nav.drift.attitude[2], nav.attitude_sigma_rad.z)};
    const double pos_up_sigma = total_sigma(nav.drift.position[2], nav.position_sigma_m.z);
    const auto* geiger = std::get_if<detect::GeigerConfig>(&detector);
    const auto* linear = std::get_if<detect::LinearConfig>(&detector);
    // The linear detector's own discriminator on the noiseless waveform: its systematic timing
    // offset (constant-fraction walk on the sampled return, which is wider than the impulse
    // response the CFD delay is calibrated with).
    std::optional<detect::LinearApd> noiseless;
    if (linear) {
        detect::LinearConfig c = *linear;
        c.expected_value = true;
        noiseless.emplace(c);
    }
    std::vector<float> wave_in;
    std::vector<detect::Detection> found;
    detect::LinearStats lstats;

    ErrorBudget b;
    const uint64_t n_pulses = h.n_pulses;
    const uint64_t stride = std::max<uint64_t>(1, n_pulses / 2000);
    const uint32_t n_px = h.rows * h.cols;
    std::vector<std::vector<double>> m(n_px);  // per pixel, per bin (photons at the detector)
    sim::PulseSpans spans;
    Accum acc;
    struct Where {
        double x, y, w, bias;
    };
    std::vector<Where> where;  // ground position, weight and ranging bias of each pixel-pulse
    for (uint64_t p = 0; p < n_pulses; p += stride) {
        ++b.pulses_used;
        cube.read_pulse(p, spans);
        for (auto& v : m) v.clear();
        for (size_t s = 0; s < spans.row.size(); ++s) {
            auto& px = m[spans.row[s] * h.cols + spans.col[s]];
            const uint32_t end = spans.first_bin[s] + spans.length[s];
            if (px.size() < end) px.resize(end, 0.0);
            for (uint32_t k = 0; k < spans.length[s]; ++k) px[spans.first_bin[s] + k] += spans.values[spans.offset[s] + k];
        }
        const sim::PulseRecord& rec = cube.pulses()[p];
        const products::PulseGeometry g = products::pulse_geometry(h, rec, products::PoseSource::kReported);
        const glm::dvec3 roll_axis = rec.reported_q_enu_from_body * glm::dvec3(1, 0, 0);
        glm::dvec3 pitch_axis = glm::cross(glm::dvec3(0, 0, 1), roll_axis);
        pitch_axis = glm::length(pitch_axis) > 1e-9 ? glm::normalize(pitch_axis) : glm::dvec3(0, 1, 0);
        const glm::dvec3 axes[3] = {roll_axis, pitch_axis, glm::dvec3(0, 0, -1)};
        for (uint32_t i = 0; i < n_px; ++i) {
            const auto& px = m[i];
            double sum = 0, st = 0, st2 = 0;
            for (size_t k = 0; k < px.size(); ++k) {
                const double t = (double(k) + 0.5) * delta;
                sum += px[k], st += px[k] * t, st2 += px[k] * t * t;
            }
            if (sum < 1e-9) continue;
            const double tbar = st / sum;
            // Spread of the return inside the bins: bin-centre variance + Δ²/12 for the
            // position inside each bin.
            const double s2 = std::max(0.0, st2 / sum - tbar * tbar) + delta * delta / 12.0;
            double weight = 0, t_bias = 0, t_var = 0, det_var = 0;
            if (geiger) {
                const double eff = geiger->pde * geiger->fill_factor;
                double survive = 1.0, pf = 0, e1 = 0, e2 = 0;
                for (size_t k = 0; k < px.size(); ++k) {
                    const double mu = eff * px[k];
                    if (mu <= 0) continue;
                    const double q = survive * -std::expm1(-mu);
                    double mean, var;
                    in_bin_moments(mu, mean, var);
                    const double tk = (double(k) + mean) * delta;
                    pf += q, e1 += q * tk, e2 += q * (tk * tk + var * delta * delta);
                    survive *= std::exp(-mu);
                }
                if (pf < 1e-12) continue;
                weight = pf;
                const double mean_t = e1 / pf;
                t_bias = mean_t - tbar;
                const double fire_var = std::max(0.0, e2 / pf - mean_t * mean_t);
                t_var = fire_var + geiger->jitter_s * geiger->jitter_s;
                det_var = fire_var - s2;  // what the first-photon statistics change (can be < 0)
            } else {
                const double n_pe = linear->quantum_efficiency * sum;
                const double sir = linear->impulse_response_fwhm_s / 2.354820045;
                const double sw2 = s2 + sir * sir;
                const double sw = std::sqrt(sw2);
                const double G = linear->gain, F = linear->excess_noise_factor();
                // Peak height per sample over the thermal noise: the threshold decides detection.
                const double peak = n_pe * G * linear->sample_period_s / (std::sqrt(2 * kPi) * sw);
                if (peak < linear->threshold_sigma * linear->thermal_noise_electrons) continue;
                weight = 1.0;
                wave_in.assign(px.begin(), px.end());
                detect::PixelInput pin;
                pin.gate_start_s = 0.0;
                pin.bin_s = delta;
                pin.n_bins = h.n_bins;
                pin.signal_photons = wave_in;
                found.clear();
                noiseless->detect(pin, found, lstats, nullptr);
                double best = std::numeric_limits<double>::infinity();
                for (const auto& d : found)
                    if (std::abs(d.time_s - tbar) < std::abs(best)) best = d.time_s - tbar;
                if (std::isfinite(best)) t_bias = best;
                const double nw = 4.0 * sw / linear->sample_period_s;
                t_var = sw2 * F / n_pe + linear->thermal_noise_electrons * linear->thermal_noise_electrons * nw * sw2 /
                                             ((n_pe * G) * (n_pe * G));
                det_var = t_var;
            }
            const glm::dvec3 u = g.q_enu_from_rx * cube.los_rx()[i];
            const double cos_t = std::max(1e-6, -u.z);
            const double R = kHalfC * (rec.gate_start_s + tbar);
            double vn = pos_up_sigma * pos_up_sigma, nb = nav.position_bias_m.z;
            const double bias_att[3] = {nav.attitude_bias_rad.x, nav.attitude_bias_rad.y, nav.attitude_bias_rad.z};
            for (int k = 0; k < 3; ++k) {
                const double dz = R * glm::cross(axes[k], u).z;  // per radian
                vn += dz * dz * att_sigma[k] * att_sigma[k];
                nb += dz * bias_att[k];
            }
            const double zc = kHalfC * cos_t;
            acc.add(weight, -zc * t_bias, zc * zc * t_var, vn, nb, cos_t, std::acos(std::min(1.0, cos_t)), R,
                    zc * zc * s2, zc * zc * det_var);
            const glm::dvec3 at = g.receiver_enu + R * u;
            where.push_back({at.x, at.y, weight, -zc * t_bias});
            ++b.pixel_pulses;
        }
    }
    if (acc.w <= 0) return b;
    const double W = acc.w;
    const double ct = acc.cos_theta / W;
    b.mean_look_angle_deg = acc.theta / W * 180 / kPi;
    b.mean_range_m = acc.range / W;
    const double nav_bias_mean = acc.nav_bias / W;
    const double nav_bias_var = std::max(0.0, acc.nav_bias2 / W - nav_bias_mean * nav_bias_mean);
    b.point_bias_m = acc.bias / W + nav_bias_mean;
    // Per-point ranging biases differ (the first-photon bias and the CFD walk depend on the
    // pixel's signal): their spread is part of the point-to-point error, and gridding weights
    // them by area, not by count. TIN weights a point by about its Voronoi area: approximate it
    // by giving each occupied cell of half the DEM resolution equal weight (its points' mean).
    double bias_spread2 = 0;
    for (const auto& w : where) bias_spread2 += w.w * (w.bias - acc.bias / W) * (w.bias - acc.bias / W);
    bias_spread2 /= W;
    // The biases gridded as the DEM grids points (exact TIN weights; the expected ground
    // positions of the pixel-pulses in ENU); a pixel-pulse enters with its fire probability
    // rounded to whole points by keeping those with P ≥ 0.5 (Geiger: almost all or none).
    double area_bias = acc.bias / W;
    if (stride == 1) {
        std::vector<double> xs, ys, vs;
        for (const auto& w : where)
            if (w.w >= 0.5) xs.push_back(w.x), ys.push_back(w.y), vs.push_back(w.bias);
        const double gm = products::gridded_mean(xs, ys, vs, dem.resolution, dem.method);
        if (std::isfinite(gm)) area_bias = gm;
    }
    b.area_weighted_bias_m = area_bias + nav_bias_mean;
    b.ranging_sigma_m = std::sqrt(acc.var_range / W);  // the spread of biases is added below
    b.navigation_sigma_m = std::sqrt(acc.var_nav / W + nav_bias_var);
    b.point_sigma_m = std::sqrt(b.ranging_sigma_m * b.ranging_sigma_m + bias_spread2 + b.navigation_sigma_m * b.navigation_sigma_m);

    // The terms, each as a height σ at the mean look angle.
    const double zc = kHalfC * ct;
    const double sp = h.pulse_sigma_s;
    const double spread = std::sqrt(acc.var_spread / W) / zc;  // s, in seconds
    const double geo = std::sqrt(std::max(0.0, spread * spread - sp * sp - delta * delta / 12.0));
    b.terms.push_back({"bin width (delta/sqrt 12)", zc * delta / std::sqrt(12.0)});
    b.terms.push_back({"pulse width", zc * sp});
    b.terms.push_back({"scan geometry (range spread over the pixel footprint)", zc * geo});
    if (geiger) {
        b.terms.push_back({"timing jitter", zc * geiger->jitter_s});
        const double dv = acc.var_detector / W;
        b.terms.push_back({dv >= 0 ? "first-photon statistics (adds)" : "first-photon statistics (narrows, -)",
                           std::sqrt(std::abs(dv))});
    } else {
        b.terms.push_back({"waveform timing noise (shot, excess, thermal)", std::sqrt(acc.var_detector / W)});
    }
    b.terms.push_back({"navigation: up position", pos_up_sigma});
    b.terms.push_back({"navigation: attitude at the scan angles", std::sqrt(std::max(0.0, acc.var_nav / W - pos_up_sigma * pos_up_sigma))});
    b.terms.push_back({"fixed errors spread (attitude biases)", std::sqrt(nav_bias_var)});
    b.terms.push_back({"spread of per-pixel ranging biases", std::sqrt(bias_spread2)});

    // Gridding.
    const double per_cell = density_pts_m2 * dem.resolution * dem.resolution;
    b.dem_factor = dem.method == products::DemMethod::kMean ? (per_cell > 1 ? 1.0 / per_cell : 1.0)
                 : dem.method == products::DemMethod::kIdw   ? (per_cell > 1 ? std::max(1.0 / 12.0, 1.0 / per_cell) : 0.5)
                                                             : 0.5;
    const double r2 = b.ranging_sigma_m * b.ranging_sigma_m + bias_spread2, n2 = b.navigation_sigma_m * b.navigation_sigma_m;
    const double bias_lo = std::min(std::abs(b.point_bias_m), std::abs(b.area_weighted_bias_m));
    const double bias_hi = std::max(std::abs(b.point_bias_m), std::abs(b.area_weighted_bias_m));
    b.band_low_m = std::sqrt(bias_lo * bias_lo + b.dem_factor * (r2 + n2));
    b.band_high_m = std::sqrt(bias_hi * bias_hi + b.dem_factor * r2 + n2);
    b.predicted_rmse_m = 0.5 * (b.band_low_m + b.band_high_m);
    return b;
}

std::string ErrorBudget::to_json() const {
    nlohmann::ordered_json j;
    nlohmann::ordered_json t = nlohmann::ordered_json::array();
    for (const auto& x : terms) t.push_back({{"name", x.name}, {"sigma_z_m", x.sigma_z_m}});
    j["terms"] = t;
    j["point_bias_m"] = point_bias_m;
    j["area_weighted_bias_m"] = area_weighted_bias_m;
    j["point_sigma_m"] = point_sigma_m;
    j["ranging_sigma_m"] = ranging_sigma_m;
    j["navigation_sigma_m"] = navigation_sigma_m;
    j["dem_variance_factor"] = dem_factor;
    j["predicted_rmse_m"] = predicted_rmse_m;
    j["band_m"] = {band_low_m, band_high_m};
    j["mean_look_angle_deg"] = mean_look_angle_deg;
    j["mean_range_m"] = mean_range_m;
    j["pixel_pulses"] = pixel_pulses;
    j["pulses_used"] = pulses_used;
    j["assumes"] = "flat terrain; no slope, interpolation, noise-point or classification error";
    return j.dump();
}

std::string ErrorBudget::to_text() const {
    std::string s = fmt::format("error budget (flat terrain; range {:.0f} m, mean look angle {:.1f} deg):\n",
                                mean_range_m, mean_look_angle_deg);
    for (const auto& t : terms) s += fmt::format("  {:<58} {:8.4f} m\n", t.name, t.sigma_z_m);
    s += fmt::format("  point: bias {:+.4f} m (area-weighted {:+.4f} m), sigma {:.4f} m (ranging {:.4f}, navigation {:.4f})\n",
                     point_bias_m, area_weighted_bias_m, point_sigma_m, ranging_sigma_m, navigation_sigma_m);
    s += fmt::format("  DEM RMSEz predicted {:.4f} m, band [{:.4f}, {:.4f}] m (gridding variance factor {:.3g})\n",
                     predicted_rmse_m, band_low_m, band_high_m, dem_factor);
    return s;
}

}  // namespace photongate::app
