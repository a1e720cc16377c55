#include "apps/replicate.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>

#include "apps/pipeline.h"
#include "products/accuracy.h"
#include "products/compare_stage.h"
#include "products/dem.h"
#include "products/las_io.h"
#include "products/plot.h"
#include "products/point_cloud.h"
#include "products/raster_io_raster.h"
#include "products/raster_io_transform.h"
#include "sim/core/error.h"
#include "sim/core/geodesy.h"
#include "sim/core/log.h"
#include "sim/core/text_file.h"
#include "sim/core/units.h"
#include "sim/scene/crs.h"

namespace photongate::app {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

// The linear-mode waveform receiver of examples/detectors/linear_waveform.json, built in so the
// command needs no file from the source tree.
constexpr const char* kDefaultDetector = R"({
  "mode": "linear", "quantum_efficiency": 0.38, "dark_count_rate_hz": 1e6, "gain": 100,
  "excess_noise_k": 0.02, "impulse_response_fwhm_ns": 2.0, "thermal_noise_electrons": 600,
  "sample_period_ns": 1.0, "adc_bits": 12, "threshold_sigma": 5,
  "discriminator": "constant_fraction", "cfd_fraction": 0.5, "max_returns": 4, "seed": 1
})";

bool is_noise(const products::LasPoint& p) { return p.classification == 7 || p.classification == 18; }

struct Cloud {
    std::vector<products::LasPoint> points;  // working CRS, metres
    products::CrsInfo crs;
};

double percentile(std::vector<double> v, double p) {
    if (v.empty()) return std::nan("");
    std::sort(v.begin(), v.end());
    return products::percentile_sorted(v, p);
}

json distance_stats(const std::vector<double>& d) {
    std::vector<double> f;
    for (double x : d)
        if (std::isfinite(x)) f.push_back(x);
    if (f.empty()) return json{{"n", 0}};
    double s = 0, s2 = 0;
    for (double x : f) s += x, s2 += x * x;
    return json{{"n", f.size()},
                {"mean_m", s / f.size()},
                {"rmse_m", std::sqrt(s2 / f.size())},
                {"median_m", percentile(f, 0.5)},
                {"p90_m", percentile(f, 0.9)},
                {"p95_m", percentile(f, 0.95)}};
}

// Fractions of points by return number 1..7 (7 = 7 or more), noise excluded.
std::vector<double> return_fractions(const std::vector<products::LasPoint>& pts) {
    std::vector<double> f(7, 0.0);
    double n = 0;
    for (const auto& p : pts) {
        if (is_noise(p)) continue;
        f[size_t(std::clamp<int>(p.return_number, 1, 7) - 1)] += 1, n += 1;
    }
    for (double& x : f) x = n > 0 ? x / n : 0.0;
    return f;
}


}  // namespace

std::string run_replicate(const ReplicateOptions& opt) {
    const fs::path& out = opt.output_dir;
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec) throw InputError(out.string(), "cannot create the output directory: " + ec.message());
    fs::remove(out / "replicate_report.json", ec);
    const std::string name = opt.las.string();

    // 1. The real cloud, in a metric working CRS.
    products::LasReader reader(opt.las);
    const products::LasHeader h = reader.header();
    products::CrsInfo crs = h.crs;
    if (crs.empty()) {
        if (opt.assume_crs.empty())
            throw UsageError(name + " has no CRS; pass --assume-crs EPSG:n (the CRS its coordinates are in)");
        crs = products::crs_from_definition(opt.assume_crs, "--assume-crs", "value");
    }
    Cloud real;
    double canopy_gap_fraction = 0.0;
    real.points = reader.read_all();
    if (real.points.size() < 100) throw InputError(name, fmt::format("{} points: too few to replicate", real.points.size()));
    const double zscale = crs.vertical_unit_m > 0 ? crs.vertical_unit_m : 1.0;
    // Metric horizontally: keep the file's CRS, but drop a vertical part in other units once the
    // heights are converted to metres (else the files would say feet).
    const bool metric = crs.projected && crs.horizontal_unit == products::CrsUnit::kMetre &&
                        (zscale == 1.0 || crs.horizontal_epsg.has_value());
    glm::dvec3 lo(1e300), hi(-1e300);
    for (const auto& p : real.points) lo = glm::min(lo, glm::dvec3(p.x, p.y, p.z)), hi = glm::max(hi, glm::dvec3(p.x, p.y, p.z));
    const products::CrsToGeodetic to_geo(crs, name);
    const Geodetic centre = to_geo(0.5 * (lo + hi));
    if (metric) {
        real.crs = zscale == 1.0 ? crs
                                 : products::crs_from_definition(fmt::format("EPSG:{}", *crs.horizontal_epsg), "replicate",
                                                                 "working CRS");
        if (zscale != 1.0)
            for (auto& p : real.points) p.z *= zscale;
    } else {
        real.crs = products::crs_from_definition(fmt::format("EPSG:{}", sim::utm_epsg_for(centre.lat_rad, centre.lon_rad)),
                                                 "replicate", "working CRS");
        const products::GeodeticToCrs to_utm(real.crs, "replicate working CRS");
        for (auto& p : real.points) {
            const glm::dvec3 q = to_utm(to_geo({p.x, p.y, p.z}));
            p.x = q.x, p.y = q.y, p.z = q.z;
        }
    }
    {
        products::LasWriteOptions w;
        w.version_minor = 4;
        w.point_format = 6;
        w.crs = real.crs.wkt;
        glm::dvec3 rlo(1e300), rhi(-1e300);
        for (const auto& p : real.points) rlo = glm::min(rlo, glm::dvec3(p.x, p.y, p.z)), rhi = glm::max(rhi, glm::dvec3(p.x, p.y, p.z));
        w.offset = glm::floor(0.5 * (rlo + rhi));  // ±2147 km at 1 mm steps either side
        w.gps_time_type = h.gps_time_type();
        products::LasWriter writer(out / "real.las", w);
        for (const auto& p : real.points) {
            products::LasPoint q = p;
            q.return_number = std::clamp<uint8_t>(q.return_number, 1, 15);
            q.number_of_returns = std::clamp<uint8_t>(std::max(q.number_of_returns, q.return_number), 1, 15);
            writer.write(q);
        }
        writer.finish();
    }
    log::info("replicate", "{}: {} points, working CRS {} ({})", name, real.points.size(),
              real.crs.epsg ? fmt::format("EPSG:{}", *real.crs.epsg) : std::string("from the file"),
              metric ? "the file's own" : "UTM of the centre");

    // 2. Truth surfaces.
    products::DemOptions d;
    d.input = out / "real.las";
    d.resolution = opt.resolution_m;
    d.method = products::DemMethod::kTin;
    d.output = out / "real_dtm.tif";
    const products::DemStats dtm_st = products::run_dem(d);
    d.output = out / "real_dsm.tif";
    d.dsm = true;
    d.max_fill_cells = 10;
    products::run_dem(d);
    const products::Raster dsm = products::read_raster((out / "real_dsm.tif").string());
    // Canopy: DSM cells standing more than 2 m above the DTM, with gaps. The gap fraction is the
    // share of ground points among the points over such cells; a cell is a gap with that
    // probability (a fixed hash of the cell and the seed), so light reaches the terrain below.
    const products::Raster dtm_on_dsm = products::warp_to_grid(products::read_raster((out / "real_dtm.tif").string()), dsm);
    products::Raster canopy = dsm;
    uint64_t over_canopy = 0, ground_over_canopy = 0, canopy_cells = 0;
    {
        const auto& gt = dsm.geotransform;
        auto tall = [&](size_t k) { return std::isfinite(dsm.values[k]) && std::isfinite(dtm_on_dsm.values[k]) &&
                                           dsm.values[k] - dtm_on_dsm.values[k] > 2.0; };
        for (const auto& p : real.points) {
            const int c = int(std::floor((p.x - gt[0]) / gt[1])), r = int(std::floor((p.y - gt[3]) / gt[5]));
            if (c < 0 || r < 0 || c >= dsm.width || r >= dsm.height || is_noise(p)) continue;
            if (tall(size_t(r) * dsm.width + c)) ++over_canopy, ground_over_canopy += p.classification == 2;
        }
        const double gap = over_canopy ? std::clamp(double(ground_over_canopy) / double(over_canopy), 0.02, 0.9) : 0.0;
        for (size_t k = 0; k < canopy.values.size(); ++k) {
            uint64_t z = (uint64_t(k) + 1) * 0x9E3779B97F4A7C15ull ^ (opt.seed * 0xBF58476D1CE4E5B9ull);
            z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
            z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
            z ^= z >> 31;
            const double u = double(z >> 11) * 0x1.0p-53;
            if (!tall(k) || u < gap) canopy.values[k] = std::nan("");
            else ++canopy_cells;
        }
        canopy_gap_fraction = gap;
    }
    if (canopy_cells) products::write_geotiff_f32(canopy, (out / "real_canopy.tif").string());

    // 3-4. Scene origin and flight geometry, in the scene's ENU frame.
    double hsum = 0;
    size_t hn = 0;
    for (double v : dsm.values)
        if (std::isfinite(v)) hsum += v, ++hn;
    const products::CrsToGeodetic work_to_geo(real.crs, "replicate working CRS");
    glm::dvec2 wlo(1e300), whi(-1e300);
    for (const auto& p : real.points) wlo = glm::min(wlo, glm::dvec2(p.x, p.y)), whi = glm::max(whi, glm::dvec2(p.x, p.y));
    const Geodetic origin = [&] {
        Geodetic o = work_to_geo({0.5 * (wlo.x + whi.x), 0.5 * (wlo.y + whi.y), 0.0});
        o.h_m = hn ? hsum / double(hn) : 0.0;
        return o;
    }();
    const LocalFrame frame(origin);
    const size_t step = std::max<size_t>(1, real.points.size() / 50000);
    std::vector<glm::dvec3> enu;
    std::vector<const products::LasPoint*> sample;
    for (size_t i = 0; i < real.points.size(); i += step) {
        const auto& p = real.points[i];
        enu.push_back(frame.enu_from_geodetic(work_to_geo({p.x, p.y, p.z})));
        sample.push_back(&p);
    }
    const double density = products::first_return_density(real.points, dsm);
    // Scan half-angle.
    std::vector<double> scan;
    for (const auto* p : sample) scan.push_back(std::abs(p->scan_angle_rad));
    const double scan_p99 = percentile(scan, 0.99);
    const bool has_scan = scan_p99 > 0.5 * kDegToRad;
    const double half_angle = has_scan ? std::clamp(scan_p99, 3 * kDegToRad, 30 * kDegToRad) : 15 * kDegToRad;
    // Flight lines and heading.
    std::map<uint16_t, std::vector<size_t>> lines;
    for (size_t i = 0; i < sample.size(); ++i) lines[sample[i]->point_source_id].push_back(i);
    int n_lines = 0;
    size_t biggest = 0;
    uint16_t biggest_id = 0;
    for (const auto& [id, idx] : lines) {
        if (idx.size() >= 0.05 * sample.size()) ++n_lines;
        if (idx.size() > biggest) biggest = idx.size(), biggest_id = id;
    }
    n_lines = std::clamp(n_lines, 1, 6);
    double heading = 0, speed = 60.0;
    std::string heading_basis;
    {
        // Velocity from a least-squares fit of e(t), n(t) on the biggest line.
        const auto& idx = lines[biggest_id];
        double st = 0, st2 = 0, se = 0, sn = 0, ste = 0, stn = 0;
        for (size_t i : idx) {
            const double t = sample[i]->gps_time_s;
            st += t, st2 += t * t, se += enu[i].x, sn += enu[i].y, ste += t * enu[i].x, stn += t * enu[i].y;
        }
        const double n = double(idx.size());
        const double var_t = st2 / n - (st / n) * (st / n);
        if (var_t > 1e-6) {
            const double ve = (ste / n - st / n * se / n) / var_t, vn = (stn / n - st / n * sn / n) / var_t;
            const double v = std::hypot(ve, vn);
            if (v > 5 && v < 400) {
                heading = std::atan2(ve, vn);
                speed = v;
                heading_basis = fmt::format("GPS time along point source {}: {:.1f} m/s", biggest_id, v);
            }
        }
        if (heading_basis.empty()) {
            glm::dvec2 elo(1e300), ehi(-1e300);
            for (const auto& e : enu) elo = glm::min(elo, glm::dvec2(e)), ehi = glm::max(ehi, glm::dvec2(e));
            heading = (ehi.x - elo.x) >= (ehi.y - elo.y) ? kPi / 2 : 0.0;
            heading_basis = "no usable GPS time: along the tile's long axis, 60 m/s assumed";
        }
    }
    // Extents along and across the heading.
    const glm::dvec2 along(std::sin(heading), std::cos(heading)), right(std::cos(heading), -std::sin(heading));
    double a_lo = 1e300, a_hi = -1e300, c_lo = 1e300, c_hi = -1e300;
    for (const auto& e : enu) {
        const double a = e.x * along.x + e.y * along.y, c = e.x * right.x + e.y * right.y;
        a_lo = std::min(a_lo, a), a_hi = std::max(a_hi, a), c_lo = std::min(c_lo, c), c_hi = std::max(c_hi, c);
    }
    const double width = c_hi - c_lo, length = a_hi - a_lo;
    const double strip = width / n_lines;              // each line's share of the width
    const double half_swath = 0.6 * strip;             // 20 % overlap with each neighbour
    const double altitude = std::clamp(half_swath / std::tan(half_angle), 150.0, 2500.0);
    const double swath_half = altitude * std::tan(half_angle);
    const double target_density = density * opt.density_scale;
    const double prf = std::clamp(target_density * speed * strip, 50.0, 1e6);
    const double margin = 20.0;
    const double line_length = length + 2 * margin;
    const double pulses = prf * line_length / speed * n_lines;
    if (pulses > double(opt.max_pulses))
        throw UsageError(fmt::format("replicating {} needs {:.0f} pulses (> --max-pulses {}); lower --density-scale", name,
                                     pulses, opt.max_pulses));
    const double spacing = 1.0 / std::sqrt(std::max(1e-6, target_density));
    const double scan_rate = std::clamp(speed / (2 * spacing), 0.5, 400.0);
    // First line: the left-most strip's centre, starting `margin` before the tile.
    const double c_first = c_lo + 0.5 * strip;
    const glm::dvec2 start = along * (a_lo - margin) + right * c_first;

    json geometry = json::array({{{"type", "dem"}, {"path", "real_dtm.tif"}, {"material", "terrain"}}});
    if (canopy_cells) geometry.push_back({{"type", "dem"}, {"path", "real_canopy.tif"}, {"material", "canopy"}});
    json scene = {
        {"scene",
         {{"origin", {{"lat_deg", origin.lat_rad / kDegToRad}, {"lon_deg", origin.lon_rad / kDegToRad}, {"h_m", origin.h_m}}},
          {"geometry", geometry},
          {"materials", {{"terrain", {{"brdf", "lambertian"}, {"reflectance", 0.3}}},
                         {"canopy", {{"brdf", "lambertian"}, {"reflectance", 0.4}}}}},
          {"atmosphere", {{"extinction_per_m", 5e-5}}}}},
        {"instrument",
         {{"source",
           {{"wavelength_nm", 1064}, {"pulse_energy_uj", 10}, {"pulse_shape", "gaussian"}, {"pulse_fwhm_ns", 3.0},
            {"beam_profile", "gaussian"}, {"divergence_mrad", 0.3}, {"prf_hz", prf}}},
          {"receiver",
           {{"aperture_diameter_m", 0.1}, {"optics_transmission", 0.7},
            {"focal_plane", {{"rows", 1}, {"cols", 1}, {"ifov_urad", 400}}}}},
          {"gate", {{"mode", "range_tracking"}, {"window_ns", 400}, {"delta_ns", 0.5}}}}},
        {"platform",
         {{"flight_lines",
           json::array({{{"start_enu_m", {start.x, start.y, altitude}},
                         {"heading_deg", heading / kDegToRad},
                         {"speed_mps", speed},
                         {"length_m", line_length},
                         {"count", n_lines},
                         {"spacing_m", strip},
                         {"turn_s", 5}}})},
          {"mount", {{"type", "triangle"}, {"amplitude_deg", half_angle / kDegToRad}, {"scan_rate_hz", scan_rate}}}}},
        {"simulation", {{"photons_per_pulse", opt.photons_per_pulse}, {"seed", opt.seed}, {"max_bounces", 1}}}};
    write_text_atomic(out / "scene.json", "// Written by photongate replicate from " + name + "\n" + scene.dump(2) + "\n");
    if (opt.detector) {
        fs::copy_file(*opt.detector, out / "detector.json", fs::copy_options::overwrite_existing, ec);
        if (ec) throw InputError(opt.detector->string(), "cannot copy: " + ec.message());
    } else {
        write_text_atomic(out / "detector.json", std::string(kDefaultDetector) + "\n");
    }
    const json pipeline = {
        {"scene", "scene.json"},
        {"detector", "detector.json"},
        {"points", {{"crs", real.crs.epsg ? fmt::format("EPSG:{}", *real.crs.epsg) : real.crs.wkt},
                    {"ground", {{"cell_m", 1.0}, {"max_window_m", 20}, {"slope", 1.0}}}}},
        {"dem", {{"resolution_m", opt.resolution_m}, {"method", "tin"}}},
        {"compare", {{"truth", "real_dtm.tif"}}}};
    write_text_atomic(out / "pipeline.json", pipeline.dump(2) + "\n");
    log::info("replicate",
              "survey: {} line(s) {:.0f} m long, heading {:.1f} deg, {:.1f} m/s, altitude {:.0f} m, scan +-{:.1f} deg at {:.1f} Hz, "
              "PRF {:.0f} Hz ({:.0f} pulses) for {:.2f} pts/m2",
              n_lines, line_length, heading / kDegToRad, speed, altitude, half_angle / kDegToRad, scan_rate, prf, pulses,
              target_density);

    // 5. Simulate and process.
    const Pipeline p = Pipeline::load(out / "pipeline.json", {}, std::nullopt);
    RunOptions ro;
    ro.output_dir = out / "sim";
    ro.threads = opt.threads;
    ro.progress = opt.progress;
    ro.force = opt.force;
    ro.command_line = "photongate replicate " + name;
    const RunSummary run = run_pipeline(p, ro);

    // 6. Compare.
    Cloud simc;
    {
        products::LasReader r(out / "sim" / "points.las");
        simc.points = r.read_all();
    }
    const double sim_density = products::first_return_density(simc.points, dsm);
    auto xyz = [](const std::vector<products::LasPoint>& v, size_t stride) {
        std::vector<glm::dvec3> o;
        for (size_t i = 0; i < v.size(); i += stride)
            if (!is_noise(v[i])) o.push_back({v[i].x, v[i].y, v[i].z});
        return o;
    };
    const auto real_xyz = xyz(real.points, std::max<size_t>(1, real.points.size() / 200000));
    const auto sim_xyz = xyz(simc.points, std::max<size_t>(1, simc.points.size() / 200000));
    const auto real_to_sim = products::kth_nearest_distance(sim_xyz, real_xyz, 1);
    const auto sim_to_real = products::kth_nearest_distance(real_xyz, sim_xyz, 1);
    const auto rf = return_fractions(real.points), sf = return_fractions(simc.points);

    std::optional<json> given;
    if (opt.truth_dtm) {
        products::Raster t = products::read_raster(opt.truth_dtm->string());
        if (t.crs.empty()) {
            if (opt.assume_crs.empty()) throw UsageError(opt.truth_dtm->string() + " has no CRS; pass --assume-crs");
            t.crs = products::crs_from_definition(opt.assume_crs, "--assume-crs", "value");
        }
        products::write_geotiff_f32(t, (out / "given_dtm.tif").string());
        const auto res = products::run_compare({out / "real_dtm.tif", out / "given_dtm.tif", out / "real_vs_given_dtm", std::nullopt});
        given = json::parse(res.report_json);
    }

    json rep;
    rep["real"] = {{"file", name},
                   {"points", real.points.size()},
                   {"las_version", fmt::format("{}.{}", h.version_major, h.version_minor)},
                   {"point_format", h.point_format},
                   {"crs", crs.epsg ? json(fmt::format("EPSG:{}", *crs.epsg)) : json(crs.wkt)},
                   {"crs_assumed", h.crs.empty()},
                   {"working_crs", real.crs.epsg ? json(fmt::format("EPSG:{}", *real.crs.epsg)) : json(real.crs.wkt)},
                   {"ground_points_in_dtm", dtm_st.points_used}};
    rep["inferred_survey"] = {{"first_return_density_pts_m2", density},
                              {"scan_half_angle_deg", half_angle / kDegToRad},
                              {"scan_angle_basis", has_scan ? "99th percentile of |scan angle|" : "no scan angles in the file: 15 deg assumed"},
                              {"flight_lines", n_lines},
                              {"canopy_cells", canopy_cells},
                              {"canopy_gap_fraction", canopy_gap_fraction},
                              {"canopy_basis", "DSM cells > 2 m above the DTM; gap fraction = ground share of the points over them"},
                              {"heading_deg", heading / kDegToRad},
                              {"speed_mps", speed},
                              {"heading_basis", heading_basis},
                              {"altitude_m", altitude},
                              {"swath_half_width_m", swath_half},
                              {"prf_hz", prf},
                              {"scan_rate_hz", scan_rate},
                              {"pulses", uint64_t(pulses)},
                              {"density_scale", opt.density_scale}};
    rep["density_pts_m2"] = {{"real", density}, {"simulated", sim_density}, {"simulated_over_real", density > 0 ? sim_density / density : 0.0}};
    json rn = json::array();
    for (size_t i = 0; i < rf.size(); ++i) rn.push_back({{"return", i + 1}, {"real", rf[i]}, {"simulated", sf[i]}});
    rep["return_number_fractions"] = rn;
    rep["cloud_to_cloud"] = {{"real_to_simulated", distance_stats(real_to_sim)}, {"simulated_to_real", distance_stats(sim_to_real)}};
    rep["dem_difference"] = run.report_json ? json::parse(*run.report_json) : json();
    rep["dem_difference_note"] = "simulated DTM (sim/dem.tif) against the real DTM (real_dtm.tif); the same numbers as "
                                 "photongate compare sim/dem.tif --truth real_dtm.tif";
    if (given) rep["real_dtm_vs_given_dtm"] = *given;

    // Plots.
    {
        products::PlotSpec s;
        s.title = "return-number distribution: real vs simulated";
        s.x_label = "return number";
        s.y_label = "fraction of points";
        products::PlotSeries a, b;
        a.label = "real", b.label = "simulated";
        for (size_t i = 0; i < rf.size(); ++i) a.x.push_back(double(i + 1)), a.y.push_back(rf[i]), b.x.push_back(double(i + 1)), b.y.push_back(sf[i]);
        s.series = {a, b};
        products::write_png(products::render_plot(s), (out / "return_numbers.png").string());
    }
    {
        products::PlotSpec s;
        s.title = "cloud-to-cloud distance (3D nearest neighbour)";
        s.x_label = "distance (m)";
        s.y_label = "fraction of points within";
        s.log_x = true;
        for (const auto& [label, dist] : {std::pair{"real to simulated", &real_to_sim}, {"simulated to real", &sim_to_real}}) {
            std::vector<double> v;
            for (double x : *dist)
                if (std::isfinite(x)) v.push_back(std::max(x, 1e-3));
            std::sort(v.begin(), v.end());
            products::PlotSeries c;
            c.label = label;
            c.markers = false;
            const size_t n = v.size();
            for (size_t k = 0; k < 200 && n; ++k) {
                const size_t i = std::min(n - 1, k * n / 200);
                c.x.push_back(v[i]), c.y.push_back(double(i + 1) / double(n));
            }
            s.series.push_back(c);
        }
        products::write_png(products::render_plot(s), (out / "c2c_distance_cdf.png").string());
    }
    const std::string text = rep.dump(2) + "\n";
    write_text_atomic(out / "replicate_report.json", text);
    return text;
}

}  // namespace photongate::app
