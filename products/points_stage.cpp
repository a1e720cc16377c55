#include "products/points_stage.h"

#include <fmt/format.h>
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/enumerable_thread_specific.h>
#include <oneapi/tbb/parallel_for.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "detect/detect_records.h"
#include "products/crs_patch.h"
#include "products/denoise_auto.h"
#include "products/first_photon.h"
#include "products/georef.h"
#include "products/las_io.h"
#include "products/point_cloud.h"
#include "products/raster_io.h"
#include "products/raster_io_transform.h"
#include "sim/core/default_init_allocator.h"
#include "sim/core/error.h"
#include "sim/core/geodesy.h"
#include "sim/core/h5.h"
#include "sim/core/text_file.h"
#include "sim/core/units.h"

namespace photongate::products {
namespace {

bool uncorrelated(uint8_t label) {
    return label == uint8_t(detect::Label::kBackground) || label == uint8_t(detect::Label::kDark);
}

// The per-pulse, per-pixel passive background rates of a detections file.
std::vector<float> read_background(const PointsOptions& opt, const detect::DetectionsReader& det) {
    const sim::CubeHeader& h = det.cube_header();
    if (det.in_memory()) return det.background_rate_hz();
    std::vector<float> background;
    const h5::File f = h5::File::open(opt.detections);
    if (f.exists("pulses/background_rate_hz"))
        background = f.read<float>("pulses/background_rate_hz");
    if (background.size() != det.pulses().size() * h.rows * h.cols)
        throw InputError(opt.detections.string(),
                         "/pulses/background_rate_hz does not match n_pulses × rows × cols");
    return background;
}

// The automatic Geiger noise filter (denoise_auto.h): classes removed points 7, fills the stats
// and returns the filter's processing record with the derived parameters, the predicted and
// measured noise survival and precision / recall against the truth labels.
nlohmann::json run_auto_denoise(const PointsOptions& opt, const detect::DetectionsReader& det,
                                const std::vector<glm::dvec3>& enu,
                                const std::vector<NoiseOrigin>& origins,
                                const std::vector<uint8_t>& labels, std::vector<uint8_t>& cls,
                                PointsStats& st) {
    const std::string name = opt.detections.string();
    if (det.mode() != "geiger")
        throw InputError(
            name, fmt::format("--denoise-auto models Geiger-mode noise; the detections are {} mode",
                              det.mode()));
    const sim::CubeHeader& h = det.cube_header();
    const std::vector<float> background = read_background(opt, det);
    const GeigerNoiseParams rates = geiger_noise_params(det.detector_json(), name);
    const NoiseModelInputs in{h,          det.pulses(), det.los_rx(),          det.detections(),
                              background, rates,        PoseSource::kReported, 1.0};
    AutoDenoiseParams par;
    par.target_survival = opt.denoise_target_survival;
    par.signal_keep = opt.denoise_signal_keep;
    const AutoDenoiseResult res = auto_denoise(enu, origins, in, par);
    const double r = res.radius_m;

    // Against the truth labels: all noise, and uncorrelated noise (dark + background); survival
    // measured on uncorrelated noise with no signal point within r (the model's assumption).
    std::vector<glm::dvec3> signal, unc;
    std::vector<size_t> unc_index;
    for (size_t i = 0; i < enu.size(); ++i) {
        if (labels[i] == uint8_t(detect::Label::kSignal)) signal.push_back(enu[i]);
        if (uncorrelated(labels[i])) unc.push_back(enu[i]), unc_index.push_back(i);
    }
    const std::vector<uint32_t> signal_near = count_within(signal, unc, r);
    uint64_t removed = 0, removed_noise = 0, removed_unc = 0, noise = 0, unc_kept = 0, iso = 0,
             iso_kept = 0;
    double iso_pred = 0, iso_var = 0;
    for (size_t i = 0; i < enu.size(); ++i) {
        const bool is_noise = labels[i] != uint8_t(detect::Label::kSignal);
        noise += is_noise;
        if (!res.keep[i])
            cls[i] = 7, ++removed, removed_noise += is_noise,
            removed_unc += uncorrelated(labels[i]);
    }
    for (size_t k = 0; k < unc_index.size(); ++k) {
        const size_t i = unc_index[k];
        unc_kept += res.keep[i];
        if (signal_near[k]) continue;
        ++iso, iso_kept += res.keep[i];
        iso_pred += res.noise_survival[i],
            iso_var += res.noise_survival[i] * (1 - res.noise_survival[i]);
    }
    st.noise_removed = removed;
    st.noise_precision = removed ? double(removed_noise) / removed : 1.0;
    st.noise_recall = noise ? double(removed_noise) / noise : 1.0;
    st.noise_recall_uncorrelated = unc.empty() ? 1.0 : double(removed_unc) / unc.size();
    st.noise_radius_m = r;
    st.noise_isolated = iso;
    st.noise_survival_predicted = iso ? iso_pred / iso : 0.0;
    st.noise_survival_measured = iso ? double(iso_kept) / iso : 0.0;

    std::vector<int> ks = res.min_neighbors;
    std::sort(ks.begin(), ks.end());
    std::vector<double> mus = res.expected_noise;
    std::sort(mus.begin(), mus.end());
    double bg_mean = 0;
    for (float b : background) bg_mean += b;
    bg_mean = background.empty() ? 0.0 : bg_mean / background.size();
    nlohmann::json scan = nlohmann::json::array();
    for (const auto& [rr, keep] : res.radius_scan) scan.push_back({rr, keep});
    nlohmann::json j;
    j["type"] = "density_noise_auto";
    j["radius_m"] = r;
    j["radius_frame"] = "ENU metres";
    j["target_survival"] = par.target_survival;
    j["signal_keep_target"] = par.signal_keep;
    j["min_neighbors"] =
        ks.empty() ? nlohmann::json()
                   : nlohmann::json{
                         {"min", ks.front()}, {"median", ks[ks.size() / 2]}, {"max", ks.back()}};
    j["expected_noise_neighbors"] = mus.empty() ? nlohmann::json()
                                                : nlohmann::json{{"min", mus.front()},
                                                                 {"median", mus[mus.size() / 2]},
                                                                 {"max", mus.back()}};
    j["noise_model"] = {{"dark_count_rate_hz", rates.dark_count_rate_hz},
                        {"background_rate_hz_mean", bg_mean},
                        {"pde", rates.pde},
                        {"fill_factor", rates.fill_factor},
                        {"dead_time_s", rates.dead_time_s},
                        {"arming_delay_s", rates.arming_delay_s},
                        {"crosstalk_probability", rates.crosstalk_probability},
                        {"afterpulse_probability", rates.afterpulse_probability}};
    j["surface_density_per_m2"] = res.surface_density_per_m2;
    j["surface_sample"] = res.surface_sample;
    j["predicted_signal_keep"] = res.predicted_signal_keep;
    j["radius_scan"] = scan;
    j["predicted_noise_detections"] = res.expected_noise_points;
    j["predicted_noise_survival"] = res.predicted_noise_survival;
    j["predicted_noise_survival_sample"] = res.noise_sample;
    j["class"] = 7;
    j["removed"] = removed;
    j["signal_removed"] = removed - removed_noise;
    j["signal_points"] = enu.size() - noise;
    j["precision_vs_truth"] = st.noise_precision;
    j["recall_vs_truth"] = st.noise_recall;
    j["uncorrelated_noise"] = {
        {"labels", "background, dark"},
        {"count", unc.size()},
        {"removed", removed_unc},
        {"precision_vs_truth", removed ? double(removed_unc) / removed : 1.0},
        {"recall_vs_truth", st.noise_recall_uncorrelated},
        {"survival", unc.empty() ? 0.0 : double(unc_kept) / unc.size()},
        {"isolated_count", iso},
        {"isolated_survival_measured", st.noise_survival_measured},
        {"isolated_survival_predicted", st.noise_survival_predicted},
        {"isolated_survivors_predicted_sigma_binomial", std::sqrt(iso_var)}};
    return j;
}

}  // namespace

PointsStats run_points(const PointsOptions& opt, Progress& progress) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::string name =
        opt.in_memory ? std::string("the survey's detections") : opt.detections.string();
    if (opt.denoise_auto && (opt.signal_only || opt.denoise_radius))
        throw Error(
            "the automatic noise filter excludes --signal-only and a manual --denoise-radius");
    // Georeferencing needs only the reported trajectory's columns of the pulse table; the
    // Geiger filters read the rest.
    const bool all_columns = opt.denoise_auto || opt.first_photon_correction;
    std::optional<detect::DetectionsReader> from_file;
    const detect::DetectionsReader& det =
        opt.in_memory ? *opt.in_memory
                      : from_file.emplace(opt.detections,
                                          all_columns ? detect::PulseColumns::kAll
                                                      : detect::PulseColumns::kGeoreferencing);
    const sim::CubeHeader& h = det.cube_header();
    const CrsInfo crs = opt.crs.empty() ? crs_from_wkt(h.crs_wkt, name, "@crs_wkt")
                                        : crs_from_definition(opt.crs, "--crs", "--crs");
    if (crs.empty())
        throw InputError(name, "no output CRS: the detections file has none; give --crs EPSG:n");
    if (crs.geocentric)
        throw InputError(opt.crs.empty() ? name : "--crs " + opt.crs,
                         "a geocentric CRS (Earth-centred X, Y, Z) is not an output CRS here: "
                         "points are written as "
                         "easting/northing or longitude/latitude with a height; give a projected "
                         "or geographic CRS");
    // One transformation per worker thread: OSR transformations are not shared across threads
    // (each holds its thread's PROJ context). This thread's is made here, so that a CRS PROJ
    // cannot reach fails before any work.
    const std::string crs_what = opt.crs.empty() ? name + " @crs_wkt" : "--crs " + opt.crs;
    tbb::enumerable_thread_specific<std::unique_ptr<GeodeticToCrs>> to_crs;
    to_crs.local() = std::make_unique<GeodeticToCrs>(crs, crs_what);
    const LocalFrame frame(
        Geodetic{h.origin_lat_deg * kDegToRad, h.origin_lon_deg * kDegToRad, h.origin_h_m});

    // Geometry per pulse from the reported trajectory.
    // Scan angle: the beam axis in the body frame, from nadir, positive to the right, clamped to
    // what the LAS format holds.
    std::vector<PulseGeometry> geo(det.pulses().size());
    std::vector<double> scan_angle_rad(det.pulses().size());
    const LasFormatLimits limits = las_format_limits(opt.point_format);
    const double scan_limit = limits.max_scan_angle_deg * kDegToRad;
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, geo.size(), 4096), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t i = r.begin(); i != r.end(); ++i) {
                const sim::PulseRecord& rec = det.pulses()[i];
                geo[i] = pulse_geometry(h, rec, PoseSource::kReported);
                const glm::dvec3 axis = h.q_body_from_boresight *
                                        quat_from_xyz_angles(rec.mount_angles_rad) *
                                        glm::dvec3(0, 0, 1);
                scan_angle_rad[i] = std::clamp(std::atan2(axis.y, axis.z), -scan_limit, scan_limit);
            }
        });

    // Intensity: amplitude scaled so the largest maps to 65535 (Geiger amplitudes are all 1).
    double max_amp = 0;
    for (const auto& d : det.detections()) max_amp = std::max(max_amp, double(d.amplitude));
    const double amp_scale = max_amp > 0 ? 65535.0 / max_amp : 0.0;

    LasWriteOptions w;
    w.version_minor = uint8_t(opt.las_minor);
    w.point_format = uint8_t(opt.point_format);
    w.crs = crs.wkt;
    w.gps_time_type = GpsTimeType::kWeekSeconds;
    ExtraBytesField label;
    label.name = "truth_label";
    label.description = "0 sig 1 bg 2 dark 3 xt 4 ap 5 th";
    label.type = ExtraBytesType::kUint8;
    w.extra_fields = {label};
    // Offsets near the data keep 1 mm steps inside int32: use the first point's position.
    // Left uninitialised by resize(): the parallel georeferencing loop is its first touch.
    std::vector<glm::dvec3, DefaultInitAllocator<glm::dvec3>> xyz;
    std::vector<glm::dvec3> enu;
    std::vector<uint8_t> is_noise_truth, labels;
    std::vector<NoiseOrigin> origins;
    xyz.reserve(det.detections().size());
    // Times of flight: the discriminator's times less the receiver calibration (T0 and walk) and,
    // if asked, the Geiger first-photon bias.
    const detect::RangeCalibration& cal = det.calibration();
    PointsStats st;
    nlohmann::json first_photon_record;
    std::vector<double> first_photon;
    if (opt.first_photon_correction) {
        if (det.mode() != "geiger")
            throw InputError(name, fmt::format("the first-photon correction is for Geiger-mode "
                                               "data; the detections are {} mode",
                                               det.mode()));
        const FirstPhotonResult fp =
            first_photon_correction(det, geiger_noise_params(det.detector_json(), name),
                                    read_background(opt, det), opt.first_photon_window_pulses);
        first_photon = fp.correction_s;
        st.first_photon_corrected = fp.corrected, st.first_photon_windows = fp.windows;
        st.first_photon_saturated_windows = fp.saturated_windows,
        st.first_photon_mean_mu = fp.mean_mu;
        st.first_photon_mean_correction_s = fp.mean_correction_s,
        st.first_photon_uncertainty_s = fp.mean_uncertainty_s;
        first_photon_record = {
            {"type", "first_photon_bias_correction"},
            {"method",
             "per-pixel detection probability over windows of consecutive pulses (Poisson "
             "inversion); fire-time spread where saturated (first_photon.h)"},
            {"window_pulses", fp.window_pulses},
            {"corrected", fp.corrected},
            {"windows", fp.windows},
            {"saturated_windows", fp.saturated_windows},
            {"saturated_windows_mu_from_spread", fp.saturated_from_spread},
            {"mean_mu", fp.mean_mu},
            {"mean_correction_s", fp.mean_correction_s},
            {"mean_uncertainty_s", fp.mean_uncertainty_s},
            {"residual",
             "saturated windows (every pulse fired) take mu from the pixel's fire-time spread, "
             "else the lower bound ln 2N (under-corrected)"}};
    }
    const detect::Detection* first_detection = det.detections().data();
    auto time_of_flight_s = [&](const detect::Detection& d) {
        const double fp = first_photon.empty() ? 0.0 : first_photon[size_t(&d - first_detection)];
        return d.time_s - cal.correction_s(d.amplitude, d.width_s) - fp;
    };
    // The detections kept, in order; each one's ENU and CRS position in parallel (pure functions
    // of the detection). ENU → CRS through second-order patches, each within 50 m of its anchor
    // (crs_patch.h: nm-level against the exact map, 20 exact transforms a patch), exactly where
    // a patch fails its check or none pays. Blocks are fixed index ranges, so the patches, and
    // the bytes, do not depend on the thread count or the scheduling.
    std::vector<uint32_t> kept;
    kept.reserve(det.detections().size());
    for (size_t i = 0; i < det.detections().size(); ++i)
        if (!opt.signal_only || det.detections()[i].label == detect::Label::kSignal)
            kept.push_back(uint32_t(i));
    std::vector<glm::dvec3> kept_enu(opt.denoise_auto ? kept.size()
                                                      : 0);  // the noise model's input
    xyz.resize(kept.size());
    constexpr size_t kBlock = 4096;
    const size_t blocks = (kept.size() + kBlock - 1) / kBlock;
    std::atomic<size_t> patches{0}, exact_points{0};
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, blocks, 1), [&](const tbb::blocked_range<size_t>& r) {
            std::unique_ptr<GeodeticToCrs>& crs_here = to_crs.local();
            if (!crs_here) crs_here = std::make_unique<GeodeticToCrs>(crs, crs_what);
            std::vector<Geodetic> geodetic;
            std::vector<size_t> exact_at;
            std::vector<glm::dvec3> exact_xyz;
            for (size_t b = r.begin(); b != r.end(); ++b) {
                CrsPatchCache patches_here;
                geodetic.clear(), exact_at.clear();
                for (size_t i = b * kBlock; i < std::min(kept.size(), (b + 1) * kBlock); ++i) {
                    const detect::Detection& d = det.detections()[kept[i]];
                    const glm::dvec3 p_enu = georeference(
                        geo[d.pulse], det.los_rx()[d.row * h.cols + d.col], time_of_flight_s(d));
                    if (opt.denoise_auto) kept_enu[i] = p_enu;
                    if (const EnuToCrsPatch* patch = patches_here.find(p_enu, frame, *crs_here)) {
                        xyz[i] = (*patch)(p_enu);
                    } else {
                        geodetic.push_back(frame.geodetic_from_enu(p_enu));
                        exact_at.push_back(i);
                    }
                }
                exact_xyz.resize(geodetic.size());
                crs_here->transform(geodetic, exact_xyz);
                for (size_t k = 0; k < exact_at.size(); ++k) xyz[exact_at[k]] = exact_xyz[k];
                patches += patches_here.built(), exact_points += exact_at.size();
            }
        });
    st.crs_patches = patches, st.crs_exact_points = exact_points;
    for (size_t i = 0; i < kept.size(); ++i) {
        const detect::Detection& d = det.detections()[kept[i]];
        is_noise_truth.push_back(d.label != detect::Label::kSignal);
        if (opt.denoise_auto) {
            enu.push_back(kept_enu[i]);
            labels.push_back(uint8_t(d.label));
            origins.push_back({d.pulse, d.row, d.col, d.time_s});
        }
    }
    const auto t_georeferenced = std::chrono::steady_clock::now();
    // Classes: 7 noise (density filter), 2 ground, 1 the rest.
    std::vector<uint8_t> cls(xyz.size(), 1);
    nlohmann::json auto_record;
    if (opt.denoise_auto) auto_record = run_auto_denoise(opt, det, enu, origins, labels, cls, st);
    if (opt.denoise_radius) {
        const auto keep = density_filter_keep(xyz, *opt.denoise_radius, opt.denoise_min_neighbors);
        uint64_t tp = 0, noise = 0;
        for (size_t i = 0; i < xyz.size(); ++i) {
            noise += is_noise_truth[i];
            if (!keep[i]) cls[i] = 7, ++st.noise_removed, tp += is_noise_truth[i];
        }
        st.noise_precision = st.noise_removed ? double(tp) / st.noise_removed : 1.0;
        st.noise_recall = noise ? double(tp) / noise : 1.0;
    }
    if (opt.ground) {
        std::vector<glm::dvec3> kept;
        std::vector<size_t> index;
        for (size_t i = 0; i < xyz.size(); ++i)
            if (cls[i] != 7) kept.push_back(xyz[i]), index.push_back(i);
        const auto g = classify_ground(kept, *opt.ground);
        for (size_t k = 0; k < kept.size(); ++k)
            if (g[k]) cls[index[k]] = 2, ++st.ground;
    }
    // Offsets near the data, so the int32 coordinates (scale 0.001 m, or 1e-8 degree: ±21.47°
    // of range) reach every point: whole kilometres, or whole degrees.
    if (!xyz.empty()) {
        const double step = crs.horizontal_unit == CrsUnit::kDegree ? 1.0 : 1000.0;
        w.offset = glm::dvec3(std::round(xyz.front().x / step) * step,
                              std::round(xyz.front().y / step) * step,
                              std::round(xyz.front().z / 1000.0) * 1000.0);
    }
    w.scale = glm::dvec3(crs.horizontal_unit == CrsUnit::kDegree ? 1e-8 : 0.001,
                         crs.horizontal_unit == CrsUnit::kDegree ? 1e-8 : 0.001, 0.001);
    // Voxel thinning last: it drops points (the kept ones keep their classes and attributes).
    std::vector<uint8_t> thin_keep;
    if (opt.thin_voxel) thin_keep = voxel_thin_keep(xyz, *opt.thin_voxel);
    const auto t_filtered = std::chrono::steady_clock::now();
    uint64_t written = 0;
    // The processing record in the file itself (the sidecar JSON repeats it with the results).
    nlohmann::json history;
    history["software"] = "photongate points";
    history["input"] = opt.in_memory ? std::string("(in memory: photongate survey)")
                                     : opt.detections.filename().string();
    history["trajectory"] = "reported";
    history["range_calibration"] = {{"method", detect::calibration_method_name(cal.method)},
                                    {"t0_s", cal.t0_s},
                                    {"walk_entries", cal.walk_amplitude.size()}};
    history["signal_only"] = opt.signal_only;
    history["filters"] = nlohmann::json::array();
    if (opt.first_photon_correction) history["filters"].push_back(first_photon_record);
    if (opt.denoise_auto) history["filters"].push_back(auto_record);
    if (opt.denoise_radius)
        history["filters"].push_back({{"type", "density_noise"},
                                      {"radius", *opt.denoise_radius},
                                      {"min_neighbors", opt.denoise_min_neighbors},
                                      {"class", 7},
                                      {"removed", st.noise_removed},
                                      {"precision_vs_truth", st.noise_precision},
                                      {"recall_vs_truth", st.noise_recall}});
    if (opt.ground)
        history["filters"].push_back(
            {{"type", opt.ground->exact ? "progressive_morphological"
                                        : "approximate_progressive_morphological"},
             {"cell_size", opt.ground->cell_size},
             {"max_window_size", opt.ground->max_window_size},
             {"slope", opt.ground->slope},
             {"class", 2},
             {"ground_points", st.ground}});
    if (opt.thin_voxel) {
        uint64_t kept = 0;
        for (auto v : thin_keep) kept += v;
        history["filters"].push_back(
            {{"type", "voxel_thinning"}, {"voxel", *opt.thin_voxel}, {"kept", kept}});
    }
    const std::string history_text = history.dump();
    LasVlr vlr;
    vlr.user_id = "photongate";
    vlr.record_id = 1;
    vlr.description = "processing history (JSON)";
    vlr.data.assign(history_text.begin(), history_text.end());
    if (vlr.data.size() <= 65535) w.extra_vlrs.push_back(vlr);
    LasWriter writer(opt.output, w);
    const uint8_t max_ret = limits.max_return_number;
    size_t k = 0;
    std::vector<uint8_t> extra(1);
    for (const auto& d : det.detections()) {
        if (opt.signal_only && d.label != detect::Label::kSignal) continue;
        if (!thin_keep.empty() && !thin_keep[k]) {
            ++k;
            continue;
        }
        const sim::PulseRecord& r = det.pulses()[d.pulse];
        LasPoint p;
        p.x = xyz[k].x, p.y = xyz[k].y, p.z = xyz[k].z;
        ++k;
        ++written;
        p.intensity = uint16_t(std::lround(std::min(65535.0, d.amplitude * amp_scale)));
        p.return_number = std::min(d.return_number, max_ret);
        p.number_of_returns = std::min(d.return_count, max_ret);
        p.gps_time_s = r.emission_time_s + time_of_flight_s(d);
        p.scan_angle_rad = scan_angle_rad[d.pulse];
        p.point_source_id = uint16_t(std::max(0, r.flight_line));
        p.classification = cls[k - 1];
        extra[0] = uint8_t(d.label);
        writer.write(p, extra);
    }
    writer.finish();
    const auto t_written = std::chrono::steady_clock::now();
    progress.advance(det.detections().size());

    // Sidecar: what was done.
    nlohmann::json side;
    side["input"] = name;
    side["crs_wkt"] = crs.wkt;
    side["crs_epsg"] = crs.epsg ? nlohmann::json(*crs.epsg) : nlohmann::json();
    side["trajectory"] = "reported";
    side["range_calibration"] = nlohmann::json::parse(cal.to_json());
    side["signal_only"] = opt.signal_only;
    side["filters"] = history["filters"];
    side["points"] = written;
    side["intensity_scale_per_amplitude"] = amp_scale;
    side["z"] = "WGS84 ellipsoidal height in the CRS's vertical unit";
    write_text_atomic(opt.output.string() + ".json", side.dump(2) + "\n");

    st.detections = det.detections().size();
    st.points = written;
    st.crs_name = crs.epsg ? fmt::format("EPSG:{}", *crs.epsg) : std::string("custom CRS");
    using seconds = std::chrono::duration<double>;
    st.wall_s = seconds(std::chrono::steady_clock::now() - t0).count();
    st.georeference_s = seconds(t_georeferenced - t0).count();
    st.filters_s = seconds(t_filtered - t_georeferenced).count();
    st.write_s = seconds(t_written - t_filtered).count();
    return st;
}

}  // namespace photongate::products
