#include "products/points_stage.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "detect/detect_records.h"
#include "products/georef.h"
#include "products/las_io.h"
#include "products/point_cloud.h"
#include "products/raster_io.h"
#include "products/raster_io_transform.h"
#include "sim/core/error.h"
#include "sim/core/geodesy.h"
#include "sim/core/units.h"

namespace photongate::products {

PointsStats run_points(const PointsOptions& opt, Progress& progress) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::string name = opt.detections.string();
    detect::DetectionsReader det(opt.detections);
    const sim::CubeHeader& h = det.cube_header();
    const CrsInfo crs = opt.crs.empty() ? crs_from_wkt(h.crs_wkt, name, "@crs_wkt")
                                        : crs_from_definition(opt.crs, "--crs", "--crs");
    if (crs.empty()) throw InputError(name, "no output CRS: the detections file has none; give --crs EPSG:n");
    const GeodeticToCrs to_crs(crs, opt.crs.empty() ? name + " @crs_wkt" : "--crs " + opt.crs);
    const LocalFrame frame(Geodetic{h.origin_lat_deg * kDegToRad, h.origin_lon_deg * kDegToRad, h.origin_h_m});

    // Geometry per pulse from the reported trajectory.
    std::vector<PulseGeometry> geo;
    geo.reserve(det.pulses().size());
    for (const auto& r : det.pulses()) geo.push_back(pulse_geometry(h, r, PoseSource::kReported));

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
    std::vector<glm::dvec3> xyz;
    std::vector<uint8_t> is_noise_truth;
    xyz.reserve(det.detections().size());
    for (const auto& d : det.detections()) {
        if (opt.signal_only && d.label != detect::Label::kSignal) continue;
        const glm::dvec3 p_enu = georeference(geo[d.pulse], det.los_rx()[d.row * h.cols + d.col], d.time_s);
        xyz.push_back(to_crs(frame.geodetic_from_enu(p_enu)));
        is_noise_truth.push_back(d.label != detect::Label::kSignal);
    }
    // Classes: 7 noise (density filter), 2 ground, 1 the rest.
    std::vector<uint8_t> cls(xyz.size(), 1);
    PointsStats st;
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
    if (!xyz.empty()) w.offset = glm::round(xyz.front() / 1000.0) * 1000.0;
    w.scale = glm::dvec3(crs.horizontal_unit == CrsUnit::kDegree ? 1e-8 : 0.001, crs.horizontal_unit == CrsUnit::kDegree ? 1e-8 : 0.001, 0.001);
    // Voxel thinning last: it drops points (the kept ones keep their classes and attributes).
    std::vector<uint8_t> thin_keep;
    if (opt.thin_voxel) thin_keep = voxel_thin_keep(xyz, *opt.thin_voxel);
    uint64_t written = 0;
    // The processing record in the file itself (the sidecar JSON repeats it with the results).
    nlohmann::json history;
    history["software"] = "photongate points";
    history["input"] = opt.detections.filename().string();
    history["trajectory"] = "reported";
    history["signal_only"] = opt.signal_only;
    history["filters"] = nlohmann::json::array();
    if (opt.denoise_radius)
        history["filters"].push_back({{"type", "density_noise"}, {"radius", *opt.denoise_radius},
                                      {"min_neighbors", opt.denoise_min_neighbors}, {"class", 7},
                                      {"removed", st.noise_removed}, {"precision_vs_truth", st.noise_precision},
                                      {"recall_vs_truth", st.noise_recall}});
    if (opt.ground)
        history["filters"].push_back({{"type", opt.ground->exact ? "progressive_morphological" : "approximate_progressive_morphological"},
                                      {"cell_size", opt.ground->cell_size}, {"max_window_size", opt.ground->max_window_size},
                                      {"slope", opt.ground->slope}, {"class", 2}, {"ground_points", st.ground}});
    if (opt.thin_voxel) {
        uint64_t kept = 0;
        for (auto v : thin_keep) kept += v;
        history["filters"].push_back({{"type", "voxel_thinning"}, {"voxel", *opt.thin_voxel}, {"kept", kept}});
    }
    const std::string history_text = history.dump();
    LasVlr vlr;
    vlr.user_id = "photongate";
    vlr.record_id = 1;
    vlr.description = "processing history (JSON)";
    vlr.data.assign(history_text.begin(), history_text.end());
    if (vlr.data.size() <= 65535) w.extra_vlrs.push_back(vlr);
    LasWriter writer(opt.output, w);
    const uint8_t max_ret = opt.las_minor >= 4 ? 15 : 7;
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
        p.gps_time_s = r.emission_time_s + d.time_s;
        // Scan angle: the beam axis in the body frame, from nadir, positive to the right.
        const glm::dvec3 axis = h.q_body_from_boresight * quat_from_xyz_angles(r.mount_angles_rad) * glm::dvec3(0, 0, 1);
        const double limit = opt.las_minor >= 4 ? 179.99 * kDegToRad : 90.0 * kDegToRad;  // what the formats hold
        p.scan_angle_rad = std::clamp(std::atan2(axis.y, axis.z), -limit, limit);
        p.point_source_id = uint16_t(std::max(0, r.flight_line));
        p.classification = cls[k - 1];
        extra[0] = uint8_t(d.label);
        writer.write(p, extra);
    }
    writer.finish();
    progress.advance(det.detections().size());

    // Sidecar: what was done.
    nlohmann::json side;
    side["input"] = name;
    side["crs_wkt"] = crs.wkt;
    side["crs_epsg"] = crs.epsg ? nlohmann::json(*crs.epsg) : nlohmann::json();
    side["trajectory"] = "reported";
    side["signal_only"] = opt.signal_only;
    side["filters"] = history["filters"];
    side["points"] = written;
    side["intensity_scale_per_amplitude"] = amp_scale;
    side["z"] = "WGS84 ellipsoidal height in the CRS's vertical unit";
    std::ofstream(opt.output.string() + ".json") << side.dump(2) << "\n";

    st.detections = det.detections().size();
    st.points = written;
    st.crs_name = crs.epsg ? fmt::format("EPSG:{}", *crs.epsg) : std::string("custom CRS");
    st.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return st;
}

}  // namespace photongate::products
