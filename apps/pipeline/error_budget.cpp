#include "apps/pipeline/error_budget.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <glm/geometric.hpp>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>

#include "detect/return_timing.h"
#include "products/first_photon.h"
#include "products/georef.h"
#include "products/raster_io.h"
#include "products/raster_io_raster.h"
#include "products/raster_io_transform.h"
#include "sim/core/geodesy.h"
#include "sim/core/units.h"
#include "sim/sim_records.h"

namespace photongate::app {
namespace {

constexpr double kHalfC = 0.5 * kSpeedOfLight_mps;

struct Accum {
    double w = 0;  // Σ weights (expected detections)
    double bias = 0, var_range = 0, var_nav = 0, nav_bias = 0;
    double cos_theta = 0, theta = 0, range = 0;
    double var_spread = 0, var_detector = 0;  // s² (return spread) and the detector's timing part
    void add(double wt, double b, double vr, double vn, double nb, double ct, double th, double r,
             double vs, double vd) {
        w += wt, bias += wt * b, var_range += wt * vr, var_nav += wt * vn, nav_bias += wt * nb;
        cos_theta += wt * ct, theta += wt * th, range += wt * r, var_spread += wt * vs,
            var_detector += wt * vd;
    }
};

double total_sigma(const sim::SpectralNoise& n, double white) {
    return std::sqrt(white * white + n.sigma() * n.sigma());
}

// The error fields on the truth grid (or on the DEM's own grid without a truth).
struct DemErrorFields {
    double fixed_mean = 0, fixed_ms = 0;  // mean and mean square of the gridded fixed errors
    double fixed_lo_ms = 0;               // the same with the ranging bias × 0.75
    double range_ms = 0, white_ms = 0;    // mean squares of the gridded random fields
    uint64_t cells = 0;
};

struct ErrorPoint {
    glm::dvec3 enu;
    double bias_range, bias_nav, sigma_range;
    std::array<double, 3> att_coef;  // dz per radian of roll, pitch, heading error
    uint64_t pulse;
};

// Mean squares of the fixed and random error fields after gridding (DEM method and layout, in
// the DEM's CRS) and the compare stage's warp onto the truth grid. The white navigation error is
// drawn once per pulse as (δup, δroll, δpitch, δheading) and projected on each pixel, so pixels
// either side of nadir move in opposite directions under a roll error, as they do in a run.
std::optional<DemErrorFields> grid_error_fields(
    const sim::CubeHeader& h, const std::vector<ErrorPoint>& pts, const products::DemOptions& dem,
    const std::filesystem::path& dem_tif, const std::optional<std::filesystem::path>& truth_path,
    double sigma_up, const glm::dvec3& sigma_att) {
    if (pts.size() < 3) return std::nullopt;
    const products::Raster dem_raster = products::read_raster(dem_tif.string());
    std::optional<products::Raster> truth;
    if (truth_path) truth = products::read_raster(truth_path->string());
    const products::CrsInfo& crs = dem_raster.crs;
    if (crs.empty()) return std::nullopt;
    const LocalFrame frame(
        {h.origin_lat_deg * kDegToRad, h.origin_lon_deg * kDegToRad, h.origin_h_m});
    const products::GeodeticToCrs to_crs(crs, "error budget");
    std::vector<double> x, y, fixed_r, fixed_n, range, white;
    std::mt19937_64 rng(0x5eed);
    std::normal_distribution<double> normal;
    std::map<uint64_t, std::array<double, 4>> pulse_draw;
    for (const auto& p : pts) {
        const glm::dvec3 q = to_crs(frame.geodetic_from_enu(p.enu));
        x.push_back(q.x), y.push_back(q.y);
        fixed_r.push_back(p.bias_range);
        fixed_n.push_back(p.bias_nav);
        range.push_back(p.sigma_range * normal(rng));
        auto [it, fresh] = pulse_draw.try_emplace(p.pulse);
        if (fresh)
            it->second = {sigma_up * normal(rng), sigma_att.x * normal(rng),
                          sigma_att.y * normal(rng), sigma_att.z * normal(rng)};
        const auto& d = it->second;
        white.push_back(d[0] + p.att_coef[0] * d[1] + p.att_coef[1] * d[2] + p.att_coef[2] * d[3]);
    }
    std::vector<products::Raster> g;
    for (const auto* field : {&fixed_r, &fixed_n, &range, &white}) {
        products::Raster r = products::grid_values(x, y, *field, dem.resolution, dem.method, crs);
        if (truth) r = products::warp_to_grid(r, *truth);
        g.push_back(std::move(r));
    }
    DemErrorFields f;
    double s1 = 0;
    for (size_t i = 0; i < g[0].values.size(); ++i) {
        const double a = g[0].values[i], b = g[1].values[i], c = g[2].values[i], w = g[3].values[i];
        if (!std::isfinite(a) || !std::isfinite(b) || !std::isfinite(c) || !std::isfinite(w))
            continue;
        if (truth && !std::isfinite(truth->values[i])) continue;
        s1 += a + b;
        f.fixed_ms += (a + b) * (a + b);
        f.fixed_lo_ms += (0.75 * a + b) * (0.75 * a + b);
        f.range_ms += c * c, f.white_ms += w * w;
        ++f.cells;
    }
    if (f.cells == 0) return std::nullopt;
    const double n = double(f.cells);
    f.fixed_mean = s1 / n, f.fixed_ms /= n, f.fixed_lo_ms /= n, f.range_ms /= n, f.white_ms /= n;
    return f;
}

// A point as this run would place it: the true surface point, the point with the realised
// navigation errors, the reported line of sight and the ranging error along it.
struct RealisedPoint {
    glm::dvec3 at_true, at_placed, u;
    double range_bias_m, range_sigma_m;
};

struct RealisedDemError {
    double rmse = 0, bias = 0;
    uint64_t cells = 0, ground_points = 0, non_ground_points = 0;
};

constexpr double kNonGroundAboveTruthM =
    0.5;  // a return this far above the truth DEM is not ground

// The DEM this run's points would give, without noise points and with a perfect ground filter:
// the true surface heights under each point moved by its navigation and ranging errors (the
// ranging bias × bias_scale, the random part drawn once), gridded with the DEM's method and
// layout, warped onto the truth grid as compare does, minus the truth. Returns that error's
// RMSE, mean and cells. Points more than kNonGroundAboveTruthM above the truth (roofs, walls,
// canopy) are left out, as a perfect ground filter would.
// `crs` is the DEM's (the gridding's), `truth` the grid compare warps onto.
std::optional<RealisedDemError> realised_dem_error(const sim::CubeHeader& h,
                                                   const std::vector<RealisedPoint>& pts,
                                                   const products::DemOptions& dem,
                                                   const products::CrsInfo& crs,
                                                   const products::Raster& truth,
                                                   double bias_scale) {
    if (pts.size() < 3 || crs.empty() || truth.crs.empty()) return std::nullopt;
    const auto& gt = truth.geotransform;
    if (gt[2] != 0 || gt[4] != 0) return std::nullopt;  // rotated truth grid: not sampled here
    const LocalFrame frame(
        {h.origin_lat_deg * kDegToRad, h.origin_lon_deg * kDegToRad, h.origin_h_m});
    const products::GeodeticToCrs to_crs(crs, "error budget");
    const products::GeodeticToCrs to_truth(truth.crs, "error budget truth");
    const double truth_m = products::vertical_scale_to_m(truth);
    auto truth_at = [&](double x, double y) {  // bilinear between cell centres, NaN outside
        const double c = (x - gt[0]) / gt[1] - 0.5, r = (y - gt[3]) / gt[5] - 0.5;
        const int c0 = int(std::floor(c)), r0 = int(std::floor(r));
        if (c0 < 0 || r0 < 0 || c0 + 1 >= truth.width || r0 + 1 >= truth.height)
            return std::nan("");
        const double a = c - c0, b = r - r0;
        auto v = [&](int cc, int rr) {
            return truth.values[size_t(rr) * size_t(truth.width) + size_t(cc)];
        };
        return (1 - b) * ((1 - a) * v(c0, r0) + a * v(c0 + 1, r0)) +
               b * ((1 - a) * v(c0, r0 + 1) + a * v(c0 + 1, r0 + 1));
    };
    std::mt19937_64 rng(0x5eed5);
    std::normal_distribution<double> normal;
    std::vector<double> x, y, z;
    RealisedDemError res;
    for (const auto& p : pts) {
        const glm::dvec3 t = to_truth(frame.geodetic_from_enu(p.at_true));
        const double ground = truth_at(t.x, t.y);
        if (std::isfinite(ground) && (t.z - ground) * truth_m > kNonGroundAboveTruthM) {
            ++res.non_ground_points;
            continue;
        }
        ++res.ground_points;
        const glm::dvec3 placed =
            p.at_placed + (bias_scale * p.range_bias_m + p.range_sigma_m * normal(rng)) * p.u;
        const glm::dvec3 q = to_crs(frame.geodetic_from_enu(placed));
        x.push_back(q.x), y.push_back(q.y), z.push_back(q.z);
    }
    if (x.size() < 3) return std::nullopt;
    const products::Raster g = products::warp_to_grid(
        products::grid_values(x, y, z, dem.resolution, dem.method, crs), truth);
    const double dem_m = products::vertical_scale_to_m(g);
    double s1 = 0, s2 = 0;
    for (size_t i = 0; i < g.values.size(); ++i) {
        if (!std::isfinite(g.values[i]) || !std::isfinite(truth.values[i])) continue;
        const double e = g.values[i] * dem_m - truth.values[i] * truth_m;
        s1 += e, s2 += e * e, ++res.cells;
    }
    if (res.cells == 0) return std::nullopt;
    res.bias = s1 / double(res.cells);
    res.rmse = std::sqrt(s2 / double(res.cells));
    return res;
}

}  // namespace

ErrorBudget compute_error_budget(const std::filesystem::path& cube_path,
                                 const std::filesystem::path& dem_tif, const sim::SimConfig& simcfg,
                                 const detect::DetectorConfig& detector,
                                 const products::DemOptions& dem,
                                 const std::optional<std::filesystem::path>& truth,
                                 const detect::RangeCalibration& calibration,
                                 bool first_photon_corrected) {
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
    // Each expected return's weight, timing bias and variance as the detector reports it.
    detect::ReturnTimingModel timing(detector, h, calibration);
    const double pulse_centroid_s = detect::EmittedPulse(h).mean_s();
    std::optional<products::FirstFireModel> first_photon_model;
    if (geiger && first_photon_corrected)
        first_photon_model.emplace(detect::EmittedPulse(h), h.gate_delta_s, geiger->jitter_s);

    ErrorBudget b;
    const double gate_s = double(h.n_bins) * delta;
    if (geiger && geiger->accumulate_pulses > 0) {
        b.model = "not modelled: Geiger accumulation histograms (accumulate_pulses > 0)";
        return b;
    }
    if (geiger && geiger->dead_time_s < gate_s) {
        b.model =
            "not modelled: a Geiger dead time shorter than the gate (several fires per pulse)";
        return b;
    }
    const uint64_t n_pulses = h.n_pulses;
    const uint64_t stride = std::max<uint64_t>(1, n_pulses / 20000);  // every pulse up to 20 000
    const uint32_t n_px = h.rows * h.cols;
    std::vector<std::vector<double>> m(n_px);  // per pixel, per bin (photons at the detector)
    sim::PulseSpans spans;
    Accum acc;
    struct Where {
        glm::dvec3 at;  // expected ground position, ENU
        double w;
        double bias_range;   // fixed height error from ranging (first photon, CFD offset)
        double bias_nav;     // fixed height error from the navigation biases
        double sigma_range;  // random ranging error, independent point to point
        double sigma_drift;  // navigation drift, shared by the whole run (to first order)
        std::array<double, 3> att_coef;  // dz per radian of roll, pitch, heading error
        uint64_t pulse;
        glm::dvec3 at_true;  // where the return comes from (true pose), ENU
        glm::dvec3
            at_placed;  // where points puts it with this run's navigation errors (no ranging error)
        glm::dvec3 u_placed;                 // the reported line of sight, ENU
        double range_bias_m, range_sigma_m;  // ranging error along it: fixed and random (1σ)
    };
    std::vector<Where> where;  // one per pixel-pulse with an expected detection
    for (uint64_t p = 0; p < n_pulses; p += stride) {
        ++b.pulses_used;
        cube.read_pulse(p, spans);
        for (auto& v : m) v.clear();
        for (size_t s = 0; s < spans.row.size(); ++s) {
            auto& px = m[spans.row[s] * h.cols + spans.col[s]];
            const uint32_t end = spans.first_bin[s] + spans.length[s];
            if (px.size() < end) px.resize(end, 0.0);
            for (uint32_t k = 0; k < spans.length[s]; ++k)
                px[spans.first_bin[s] + k] += spans.values[spans.offset[s] + k];
        }
        const sim::PulseRecord& rec = cube.pulses()[p];
        const products::PulseGeometry g =
            products::pulse_geometry(h, rec, products::PoseSource::kReported);
        const products::PulseGeometry g_true =
            products::pulse_geometry(h, rec, products::PoseSource::kTrue);
        const glm::dvec3 roll_axis = rec.reported_q_enu_from_body * glm::dvec3(1, 0, 0);
        glm::dvec3 pitch_axis = glm::cross(glm::dvec3(0, 0, 1), roll_axis);
        pitch_axis =
            glm::length(pitch_axis) > 1e-9 ? glm::normalize(pitch_axis) : glm::dvec3(0, 1, 0);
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
            // The surface's round-trip time: the cube's times are after the pulse's peak, so a
            // return's centroid lies the emitted pulse's own centroid later (0 for symmetric
            // pulses); T0 removes that in the points stage.
            const double t_surface = tbar - pulse_centroid_s;
            // Spread of the return inside the bins: bin-centre variance + Δ²/12 for the
            // position inside each bin.
            const double s2 = std::max(0.0, st2 / sum - tbar * tbar) + delta * delta / 12.0;
            const std::optional<detect::ReturnTiming> rt = timing.timing(px, t_surface, s2);
            if (!rt) continue;
            const double weight = rt->weight, t_var = rt->var_s2, det_var = rt->detector_var_s2;
            double t_bias = rt->bias_s;
            if (first_photon_model) t_bias -= first_photon_model->bias_s(rt->mean_events);
            const glm::dvec3 u = g.q_enu_from_rx * cube.los_rx()[i];
            const double cos_t = std::max(1e-6, -u.z);
            const double R = kHalfC * (rec.gate_start_s + t_surface);
            double vn = pos_up_sigma * pos_up_sigma, nb = nav.position_bias_m.z;
            double vn_white = nav.position_sigma_m.z * nav.position_sigma_m.z;
            const double bias_att[3] = {nav.attitude_bias_rad.x, nav.attitude_bias_rad.y,
                                        nav.attitude_bias_rad.z};
            std::array<double, 3> coef{};
            for (int k = 0; k < 3; ++k) {
                const double dz = R * glm::cross(axes[k], u).z;  // per radian
                coef[size_t(k)] = dz;
                vn += dz * dz * att_sigma[k] * att_sigma[k];
                vn_white += dz * dz * nav.attitude_sigma_rad[k] * nav.attitude_sigma_rad[k];
                nb += dz * bias_att[k];
            }
            const double zc = kHalfC * cos_t;
            acc.add(weight, -zc * t_bias, zc * zc * t_var, vn, nb, cos_t,
                    std::acos(std::min(1.0, cos_t)), R, zc * zc * s2, zc * zc * det_var);
            const glm::dvec3 at = g.receiver_enu + R * u;
            const glm::dvec3 u_true = g_true.q_enu_from_rx * cube.los_rx()[i];
            where.push_back({at, weight, -zc * t_bias, nb, zc * std::sqrt(t_var),
                             std::sqrt(std::max(0.0, vn - vn_white)), coef, p,
                             g_true.receiver_enu + R * u_true, at, u, kHalfC * t_bias,
                             kHalfC * std::sqrt(t_var)});
            ++b.pixel_pulses;
        }
    }
    if (acc.w <= 0) {
        b.model = "not modelled: no pixel-pulse is expected to give a detection";
        return b;
    }
    const double W = acc.w;
    const double ct = acc.cos_theta / W;
    b.mean_look_angle_deg = acc.theta / W * 180 / kPi;
    b.mean_range_m = acc.range / W;
    const double nav_bias_mean = acc.nav_bias / W;
    b.point_bias_m = acc.bias / W + nav_bias_mean;
    // Per-point fixed errors differ (the first-photon bias and the CFD walk depend on the
    // pixel's signal, attitude biases on the look angle): their spread is part of the
    // point-to-point error.
    double bias_spread2 = 0;
    for (const auto& w : where) {
        const double d = w.bias_range + w.bias_nav - b.point_bias_m;
        bias_spread2 += w.w * d * d;
    }
    bias_spread2 /= W;
    b.ranging_sigma_m = std::sqrt(acc.var_range / W);  // the spread of biases is added below
    b.navigation_sigma_m =
        std::sqrt(acc.var_nav / W);  // the spread of the fixed errors is in bias_spread2
    b.point_sigma_m = std::sqrt(b.ranging_sigma_m * b.ranging_sigma_m + bias_spread2 +
                                b.navigation_sigma_m * b.navigation_sigma_m);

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
        b.terms.push_back(
            {dv >= 0 ? "first-photon statistics (adds)" : "first-photon statistics (narrows, -)",
             std::sqrt(std::abs(dv))});
    } else {
        b.terms.push_back(
            {"waveform timing noise (shot, excess, thermal)", std::sqrt(acc.var_detector / W)});
    }
    b.terms.push_back({"navigation: up position", pos_up_sigma});
    b.terms.push_back({"navigation: attitude at the scan angles",
                       std::sqrt(std::max(0.0, acc.var_nav / W - pos_up_sigma * pos_up_sigma))});
    b.terms.push_back({"spread of per-pixel fixed errors", std::sqrt(bias_spread2)});

    // The DEM: the error fields gridded exactly as the DEM and compare stages grid and resample
    // points (DEM method and cell alignment, then GDAL's bilinear warp onto the truth grid),
    // evaluated by Monte Carlo on the expected point positions: the fixed errors as they are,
    // the independent ranging errors and the per-pulse navigation errors as N(0, σ²) fields.
    // The drift is one offset over the run: its variance adds in full.
    double drift2 = 0;
    for (const auto& w : where) drift2 += w.w * w.sigma_drift * w.sigma_drift;
    drift2 /= W;
    std::optional<DemErrorFields> f;
    const bool additive = dem.method != products::DemMethod::kMin;  // min(a + b) ≠ min a + min b
    if (stride == 1 && additive) {
        // Which pixel-pulses give a point: drawn with their detection probability (Geiger: the
        // fire probability), as one realisation of the survey would.
        std::vector<ErrorPoint> pts;
        std::mt19937_64 pick(0x9e3779b97f4a7c15ull);
        std::uniform_real_distribution<double> u01;
        for (const auto& w : where)
            if (u01(pick) < w.w)
                pts.push_back({w.at, w.bias_range, w.bias_nav, w.sigma_range, w.att_coef, w.pulse});
        f = grid_error_fields(h, pts, dem, dem_tif, truth, nav.position_sigma_m.z,
                              nav.attitude_sigma_rad);
    }
    const double r2 = b.ranging_sigma_m * b.ranging_sigma_m + bias_spread2;
    const double nw2 = std::max(0.0, b.navigation_sigma_m * b.navigation_sigma_m - drift2);
    double fixed2, fixed_lo2, rand2, white2;
    if (f) {
        fixed2 = f->fixed_ms, fixed_lo2 = f->fixed_lo_ms, rand2 = f->range_ms, white2 = f->white_ms;
        b.model =
            "Monte Carlo gridding on the expected point positions (DEM method, compare's warp)";
        b.area_weighted_bias_m = f->fixed_mean;
        b.dem_factor = r2 > 0 ? f->range_ms / (b.ranging_sigma_m * b.ranging_sigma_m) : 0.0;
        b.gridded_cells = f->cells;
    } else {  // a big cube is sampled by stride: fall back to TIN's mean barycentric E[Σw²] = 1/2
        b.model =
            stride > 1
                ? fmt::format(
                      "approximate: every {}th pulse, E[sum w^2] = 1/2, count-weighted biases",
                      stride)
                : "approximate: E[sum w^2] = 1/2, count-weighted biases (method min, or no CRS)";
        fixed2 = b.point_bias_m * b.point_bias_m + 0.5 * bias_spread2;
        fixed_lo2 = fixed2;
        rand2 = 0.5 * b.ranging_sigma_m * b.ranging_sigma_m;
        white2 = nw2;
        b.area_weighted_bias_m = b.point_bias_m;
        b.dem_factor = 0.5;
    }
    // This run: its own navigation errors (reported − true poses, from the cube), the ranging
    // errors along the reported line of sight, the real terrain under the points.
    if (stride == 1 && additive && truth) {
        std::vector<RealisedPoint> pts;
        std::mt19937_64 pick(0x9e3779b97f4a7c15ull);
        std::uniform_real_distribution<double> u01;
        for (const auto& w : where)
            if (u01(pick) < w.w)
                pts.push_back(
                    {w.at_true, w.at_placed, w.u_placed, w.range_bias_m, w.range_sigma_m});
        const double lo_scale = linear ? 0.75 : 1.0;
        const products::CrsInfo dem_crs = products::read_raster(dem_tif.string()).crs;
        const products::Raster truth_raster = products::read_raster(truth->string());
        if (const auto r = realised_dem_error(h, pts, dem, dem_crs, truth_raster, 1.0)) {
            b.run_rmse_m = r->rmse, b.run_bias_m = r->bias, b.run_cells = r->cells,
            b.run_ground_points = r->ground_points;
            b.run_non_ground_points = r->non_ground_points;
            const auto lo = lo_scale == 1.0
                                ? r
                                : realised_dem_error(h, pts, dem, dem_crs, truth_raster, lo_scale);
            b.run_band_low_m = std::min(r->rmse, lo ? lo->rmse : r->rmse);
            b.run_band_high_m = std::max(r->rmse, lo ? lo->rmse : r->rmse);
        }
    }
    // Band: the drift offset of one run is N(0, drift²), so RMSE² = rest + χ²₁·drift² (95 %:
    // χ²₁ in [0.00098, 5.02]); the linear discriminator's offset is taken from the noiseless
    // waveform, which the noisy one reaches within about a quarter (fixed errors × [0.75², 1]).
    const double fixed_lo = linear ? fixed_lo2 : fixed2;
    const double rest = rand2 + white2;
    b.predicted_rmse_m = std::sqrt(fixed2 + rest + drift2);
    b.band_low_m = std::sqrt(fixed_lo + rest + 0.00098 * drift2);
    b.band_high_m = std::sqrt(fixed2 + rest + 5.02 * drift2);
    return b;
}

std::string ErrorBudget::to_json() const {
    nlohmann::ordered_json j;
    if (!modelled()) {
        j["model"] = model;
        j["predicted_rmse_m"] = nullptr;
        j["band_m"] = nullptr;
        return j.dump();
    }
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
    j["gridded_cells"] = gridded_cells;
    j["model"] = model;
    j["assumes"] = "flat terrain; no slope, interpolation, noise-point or classification error";
    if (run_cells > 0) {
        j["this_run"] = {
            {"predicted_rmse_m", run_rmse_m},
            {"band_m", {run_band_low_m, run_band_high_m}},
            {"predicted_bias_m", run_bias_m},
            {"cells", run_cells},
            {"ground_points", run_ground_points},
            {"non_ground_points_left_out", run_non_ground_points},
            {"model",
             "this run's navigation errors (reported - true poses), the ranging errors, the truth "
             "terrain under the points, gridded and warped as dem and compare do"},
            {"assumes",
             "a perfect ground filter (returns > 0.5 m above the truth left out) and no noise "
             "points; not modelled: misclassification, noise points, multipath"}};
    }
    return j.dump();
}

std::string ErrorBudget::to_text() const {
    if (!modelled()) return "error budget: " + model + "\n";
    std::string s =
        fmt::format("error budget (flat terrain; range {:.0f} m, mean look angle {:.1f} deg):\n",
                    mean_range_m, mean_look_angle_deg);
    for (const auto& t : terms) s += fmt::format("  {:<58} {:8.4f} m\n", t.name, t.sigma_z_m);
    s += fmt::format(
        "  point: bias {:+.4f} m (area-weighted {:+.4f} m), sigma {:.4f} m (ranging {:.4f}, "
        "navigation {:.4f})\n",
        point_bias_m, area_weighted_bias_m, point_sigma_m, ranging_sigma_m, navigation_sigma_m);
    s += fmt::format(
        "  DEM RMSEz predicted {:.4f} m, band [{:.4f}, {:.4f}] m (gridding variance factor "
        "{:.3g})\n",
        predicted_rmse_m, band_low_m, band_high_m, dem_factor);
    if (run_cells > 0)
        s += fmt::format(
            "  this run on its terrain (realised navigation, truth surface, perfect ground "
            "filter): "
            "RMSEz {:.4f} m, band [{:.4f}, {:.4f}] m, bias {:+.4f} m\n",
            run_rmse_m, run_band_low_m, run_band_high_m, run_bias_m);
    return s;
}

}  // namespace photongate::app
