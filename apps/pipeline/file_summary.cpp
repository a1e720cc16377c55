#include "apps/pipeline/file_summary.h"

#include <fmt/format.h>

#include <cmath>
#include <glm/common.hpp>

#include "detect/detect_records.h"
#include "sim/core/geodesy.h"
#include "sim/core/units.h"

namespace photongate::app {

ArrivalStats arrival_stats(const sim::PulseSpans& s, double gate_start_s, double delta_s) {
    WeightedMoments bins;  // bin centres in bins, weighted by count
    for (size_t i = 0; i < s.row.size(); ++i)
        for (uint32_t b = 0; b < s.length[i]; ++b)
            bins.add(s.first_bin[i] + b + 0.5, s.values[s.offset[i] + b]);
    ArrivalStats a;
    a.total = bins.weight();
    if (a.total <= 0) return a;
    a.mean_s = gate_start_s + bins.mean() * delta_s;
    a.std_s = bins.std_dev() * delta_s;
    return a;
}

namespace {

nlohmann::json null_unless(bool any, double v) {
    return any ? nlohmann::json(v) : nlohmann::json();
}

}  // namespace

nlohmann::json to_json(const CubePulse& p) {
    const bool any = p.arrival.total > 0;
    return {{"index", p.index},
            {"emission_time_s", p.emission_time_s},
            {"total_counts", p.arrival.total},
            {"mean_arrival_s", null_unless(any, p.arrival.mean_s)},
            {"arrival_std_s", null_unless(any, p.arrival.std_s)},
            {"spans", p.spans}};
}

CubeSummary summarize_cube(const std::string& path,
                           const std::function<void(const CubePulse&)>& each) {
    // Streamed: a million-pulse cube's table alone is 312 MB.
    sim::CubeReader cube(path, sim::PulseTable::kStreamed);
    CubeSummary s;
    s.path = path;
    s.header = cube.header();
    const sim::CubeHeader& h = s.header;
    s.pulses = cube.pulse_count();
    sim::PulseSpans spans;
    glm::dvec3 fmin(1e300), fmax(-1e300);
    int32_t max_line = -1;
    double bg_sum = 0;
    for (uint64_t i = 0; i < s.pulses; ++i) {
        const sim::PulseRecord r = cube.record(i);
        if (i == 0) s.t_begin_s = r.emission_time_s;
        s.t_end_s = r.emission_time_s;
        cube.read_pulse(r.index, spans);
        for (float b : cube.background_rate_hz(r.index)) {
            bg_sum += b, s.background_max_hz = std::max(s.background_max_hz, double(b));
            s.background_lit += b > 0.0f, ++s.background_n;
        }
        const ArrivalStats a = arrival_stats(spans, r.gate_start_s, h.gate_delta_s);
        s.spans += spans.row.size();
        s.values += spans.values.size();
        s.platform_min_enu = glm::min(s.platform_min_enu, r.platform_position_enu);
        s.platform_max_enu = glm::max(s.platform_max_enu, r.platform_position_enu);
        s.gate_start_min_s = std::min(s.gate_start_min_s, r.gate_start_s);
        s.gate_start_max_s = std::max(s.gate_start_max_s, r.gate_start_s);
        max_line = std::max(max_line, r.flight_line);
        if (a.total > 0) {
            const glm::dvec3 p =
                r.receiver_position_enu +
                0.5 * kSpeedOfLight_mps * a.mean_s * (r.q_enu_from_rx * glm::dvec3(0, 0, 1));
            fmin = glm::min(fmin, p), fmax = glm::max(fmax, p);
        }
        s.arrival.merge(a.total, a.mean_s, a.std_s * a.std_s);
        s.within_variance_weighted += a.total * a.std_s * a.std_s;
        if (each) each(CubePulse{r.index, r.emission_time_s, a, spans.row.size()});
    }
    s.flight_lines = max_line + 1;
    if (fmin.x <= fmax.x) s.footprint_enu = std::pair{fmin, fmax};
    s.background_mean_hz = s.background_n ? bg_sum / double(s.background_n) : 0.0;
    return s;
}

bool CubeSummary::arrival_spread_resolved() const {
    const double w = arrival.weight();
    const double within = w > 0 ? std::sqrt(within_variance_weighted / w) : 0.0;
    return header.pulse_sigma_s >= 0.5 * header.gate_delta_s || within >= header.gate_delta_s;
}

bool CubeSummary::pulse_spread_resolved(const CubePulse& p) const {
    return header.pulse_sigma_s >= 0.5 * header.gate_delta_s ||
           p.arrival.std_s >= header.gate_delta_s;
}

namespace {

std::pair<Geodetic, Geodetic> footprint_geodetic(const CubeSummary& s) {
    const sim::CubeHeader& h = s.header;
    const LocalFrame frame(
        Geodetic{h.origin_lat_deg * kDegToRad, h.origin_lon_deg * kDegToRad, h.origin_h_m});
    return {frame.geodetic_from_enu(s.footprint_enu->first),
            frame.geodetic_from_enu(s.footprint_enu->second)};
}

// What a cube's and a detections file's objects both open with: the file, its format and shape.
nlohmann::json shape_json(const std::string& path, const char* format, const sim::CubeHeader& h) {
    nlohmann::json j;
    j["file"] = path;
    j["format"] = format;
    j["rows"] = h.rows, j["cols"] = h.cols, j["n_bins"] = h.n_bins, j["n_pulses"] = h.n_pulses;
    return j;
}

}  // namespace

nlohmann::json to_json(const CubeSummary& s) {
    const sim::CubeHeader& h = s.header;
    nlohmann::json j = shape_json(s.path, sim::kCubeFormat, h);
    j["format_version"] = h.format_version;
    j["gate"] = {
        {"start_s", h.gate_start_s}, {"stop_s", h.gate_stop_s}, {"delta_s", h.gate_delta_s}};
    j["wavelength_m"] = h.wavelength_m;
    j["pulse"] = {{"shape", h.pulse_shape},
                  {"fwhm_s", h.pulse_fwhm_s},
                  {"sigma_s", h.pulse_sigma_s},
                  {"energy_j", h.pulse_energy_j},
                  {"photons_emitted", h.photons_per_pulse_emitted}};
    j["beam"] = {{"profile", h.beam_profile}, {"divergence_rad", h.divergence_rad}};
    j["focal_plane"] = {{"ifov_x_rad", h.ifov_x_rad}, {"ifov_y_rad", h.ifov_y_rad}};
    j["receiver"] = {{"aperture_diameter_m", h.aperture_diameter_m},
                     {"optics_transmission", h.optics_transmission}};
    j["origin"] = {
        {"lat_deg", h.origin_lat_deg}, {"lon_deg", h.origin_lon_deg}, {"h_m", h.origin_h_m}};
    j["seed"] = h.seed;
    j["photons_per_pulse_modeled"] = h.photons_per_pulse_modeled;
    j["software_version"] = h.software_version;
    if (s.pulses > 0) {
        const glm::dvec3 &pmin = s.platform_min_enu, &pmax = s.platform_max_enu;
        j["trajectory"] = {{"motion", h.motion},
                           {"mount", h.mount},
                           {"t_begin_s", s.t_begin_s},
                           {"t_end_s", s.t_end_s},
                           {"flight_lines", s.flight_lines},
                           {"platform_enu_min_m", {pmin.x, pmin.y, pmin.z}},
                           {"platform_enu_max_m", {pmax.x, pmax.y, pmax.z}}};
        j["gate"]["mode"] = h.gate_mode;
        j["gate"]["pulse_start_min_s"] = s.gate_start_min_s;
        j["gate"]["pulse_start_max_s"] = s.gate_start_max_s;
    }
    if (s.footprint_enu) {
        const auto& [fmin, fmax] = *s.footprint_enu;
        const auto [g0, g1] = footprint_geodetic(s);
        j["footprint"] = {{"enu_min_m", {fmin.x, fmin.y, fmin.z}},
                          {"enu_max_m", {fmax.x, fmax.y, fmax.z}},
                          {"lat_deg", {g0.lat_rad / kDegToRad, g1.lat_rad / kDegToRad}},
                          {"lon_deg", {g0.lon_rad / kDegToRad, g1.lon_rad / kDegToRad}}};
    }
    const double all_w = s.arrival.weight();
    j["n_spans"] = s.spans;
    j["n_values"] = s.values;
    j["total_counts"] = all_w;
    j["mean_counts_per_pulse"] = h.n_pulses ? all_w / h.n_pulses : 0.0;
    j["mean_arrival_s"] = null_unless(all_w > 0, s.arrival.mean());
    j["arrival_std_s"] = null_unless(all_w > 0, s.arrival.std_dev());
    j["arrival_std_resolved"] =
        all_w > 0 ? nlohmann::json(s.arrival_spread_resolved()) : nlohmann::json();
    const double gate_s = h.n_bins * h.gate_delta_s;
    j["background_rate_hz"] = {
        {"mean", s.background_mean_hz},
        {"max", s.background_max_hz},
        {"lit_fraction", s.background_n ? double(s.background_lit) / double(s.background_n) : 0.0},
        {"mean_photons_per_gate", s.background_mean_hz * gate_s}};
    return j;
}

std::string to_text(const CubeSummary& s, const std::vector<CubePulse>& listed) {
    const sim::CubeHeader& h = s.header;
    std::string t =
        fmt::format("{}: photongate cube v{} ({})\n", s.path, h.format_version, h.software_version);
    t += fmt::format(
        "  shape          {} pulses x {} x {} pixels x {} bins ({} spans, {} values stored)\n",
        h.n_pulses, h.rows, h.cols, h.n_bins, s.spans, s.values);
    if (h.gate_mode == "range_tracking")
        t += fmt::format(
            "  gate           range tracking, {:.4g} ns window of {:.4g} ns bins, starts {:.3f} .. "
            "{:.3f} ns\n",
            h.n_bins * h.gate_delta_s * 1e9, h.gate_delta_s * 1e9, s.gate_start_min_s * 1e9,
            s.gate_start_max_s * 1e9);
    else
        t += fmt::format("  gate           {:.3f} .. {:.3f} ns after emission, {:.4g} ns bins\n",
                         h.gate_start_s * 1e9, h.gate_stop_s * 1e9, h.gate_delta_s * 1e9);
    if (s.pulses > 0) {
        const glm::dvec3 &pmin = s.platform_min_enu, &pmax = s.platform_max_enu;
        t += fmt::format(
            "  platform       {} ({} flight lines), mount {}; pulses {:.6f} .. {:.6f} s; "
            "track E {:.1f}..{:.1f} N {:.1f}..{:.1f} U {:.1f}..{:.1f} m\n",
            h.motion, s.flight_lines, h.mount, s.t_begin_s, s.t_end_s, pmin.x, pmax.x, pmin.y,
            pmax.y, pmin.z, pmax.z);
    }
    if (s.footprint_enu) {
        const auto& [fmin, fmax] = *s.footprint_enu;
        const auto [g0, g1] = footprint_geodetic(s);
        t += fmt::format(
            "  footprint      E {:.1f}..{:.1f} N {:.1f}..{:.1f} U {:.1f}..{:.1f} m ENU; "
            "lat {:.6f}..{:.6f}, lon {:.6f}..{:.6f} deg\n",
            fmin.x, fmax.x, fmin.y, fmax.y, fmin.z, fmax.z, g0.lat_rad / kDegToRad,
            g1.lat_rad / kDegToRad, g0.lon_rad / kDegToRad, g1.lon_rad / kDegToRad);
    }
    t += fmt::format(
        "  source         {:.1f} nm, {:.4g} uJ ({:.4g} photons), {} pulse FWHM {:.4g} ns, {} beam "
        "{:.4g} mrad\n",
        h.wavelength_m * 1e9, h.pulse_energy_j * 1e6, h.photons_per_pulse_emitted, h.pulse_shape,
        h.pulse_fwhm_s * 1e9, h.beam_profile, h.divergence_rad * 1e3);
    t += fmt::format(
        "  receiver       aperture {:.4g} m, optics {:.3g}, IFOV {:.4g} x {:.4g} urad\n",
        h.aperture_diameter_m, h.optics_transmission, h.ifov_x_rad * 1e6, h.ifov_y_rad * 1e6);
    t += fmt::format(
        "  origin         {:.7f} deg, {:.7f} deg, {:.3f} m; seed {}; {} photons/pulse modeled\n",
        h.origin_lat_deg, h.origin_lon_deg, h.origin_h_m, h.seed, h.photons_per_pulse_modeled);
    const double all_w = s.arrival.weight();
    t += fmt::format("  counts         {:.6g} photons in all, {:.6g} per pulse\n", all_w,
                     h.n_pulses ? all_w / h.n_pulses : 0.0);
    if (all_w > 0 && s.arrival_spread_resolved())
        t += fmt::format("  arrival        mean {:.4f} ns (range {:.4f} m), spread {:.4f} ns\n",
                         s.arrival.mean() * 1e9, 0.5 * kSpeedOfLight_mps * s.arrival.mean(),
                         s.arrival.std_dev() * 1e9);
    else if (all_w > 0)
        t += fmt::format(
            "  arrival        mean {:.4f} ns (range {:.4f} m), spread not resolved: the returns "
            "are narrower than the {:.4g} ns bins (pooled bin-centre spread {:.4f} ns)\n",
            s.arrival.mean() * 1e9, 0.5 * kSpeedOfLight_mps * s.arrival.mean(),
            h.gate_delta_s * 1e9, s.arrival.std_dev() * 1e9);
    const double gate_s = h.n_bins * h.gate_delta_s;
    if (s.background_lit > 0)
        t += fmt::format(
            "  background     passive (solar) {:.4g} photons/s per pixel on average, {:.4g} at "
            "most, "
            "{:.1f} % of pixel-pulses lit; {:.4g} photons per pixel in the {:.4g} ns gate\n",
            s.background_mean_hz, s.background_max_hz,
            100.0 * double(s.background_lit) / double(s.background_n),
            s.background_mean_hz * gate_s, gate_s * 1e9);
    else
        t += "  background     none (no sun, or night)\n";
    t += "  pulse  emission_s      counts        mean_ns      std_ns\n";
    for (const CubePulse& p : listed) {
        const std::string mean =
            p.arrival.total > 0 ? fmt::format("{:.4f}", p.arrival.mean_s * 1e9) : "-";
        const std::string spread = p.arrival.total <= 0 ? std::string("-")
                                   : s.pulse_spread_resolved(p)
                                       ? fmt::format("{:.4f}", p.arrival.std_s * 1e9)
                                       : std::string("< bin");
        t += fmt::format("  {:5d}  {:<14.6f}  {:<12.6g}  {:<11s} {}\n", p.index, p.emission_time_s,
                         p.arrival.total, mean, spread);
    }
    if (s.pulses > listed.size())
        t += fmt::format("  ... {} more pulses (--max-pulses, or --json for all)\n",
                         s.pulses - listed.size());
    return t;
}

DetectionsSummary summarize_detections(const std::string& path) {
    detect::DetectionsReader r(path);
    DetectionsSummary s;
    s.path = path;
    s.mode = r.mode();
    s.detector_json = r.detector_json();
    s.header = r.cube_header();
    s.calibration = r.calibration();
    const auto& det = r.detections();
    uint64_t by_label[detect::kLabelCount] = {};
    for (const auto& d : det)
        ++by_label[int(d.label)], s.max_returns = std::max<uint64_t>(s.max_returns, d.return_count);
    for (int i = 0; i < detect::kLabelCount; ++i)
        s.by_label.emplace_back(detect::label_name(detect::Label(i)), by_label[i]);
    s.detections = det.size();
    s.noise = det.size() - by_label[int(detect::Label::kSignal)];
    const sim::CubeHeader& h = s.header;
    const double gate_s = h.n_bins * h.gate_delta_s;
    const double pixel_pulses = double(h.n_pulses) * h.rows * h.cols;
    s.false_alarm_rate_hz = pixel_pulses > 0 ? s.noise / (pixel_pulses * gate_s) : 0.0;
    s.pixel_pulses_with_signal = r.pixel_pulses_with_signal();
    s.detection_probability =
        s.pixel_pulses_with_signal
            ? double(r.pixel_pulses_with_signal_detected()) / s.pixel_pulses_with_signal
            : 0.0;
    return s;
}

nlohmann::json to_json(const DetectionsSummary& s) {
    const sim::CubeHeader& h = s.header;
    nlohmann::json j = shape_json(s.path, detect::kDetectionsFormat, h);
    j["mode"] = s.mode;
    j["gate"] = {{"delta_s", h.gate_delta_s},
                 {"duration_s", h.n_bins * h.gate_delta_s},
                 {"mode", h.gate_mode}};
    j["n_detections"] = s.detections;
    nlohmann::json labels;
    for (const auto& [name, n] : s.by_label) labels[name] = n;
    j["counts_by_label"] = labels;
    j["pixel_pulses_with_signal"] = s.pixel_pulses_with_signal;
    j["detection_probability"] = s.detection_probability;
    j["false_alarm_rate_hz"] = s.false_alarm_rate_hz;
    j["max_returns_per_pixel"] = s.max_returns;
    j["detector"] = nlohmann::json::parse(s.detector_json);
    j["range_calibration"] = nlohmann::json::parse(s.calibration.to_json());
    return j;
}

std::string to_text(const DetectionsSummary& s) {
    const sim::CubeHeader& h = s.header;
    std::string t = fmt::format("{}: photongate detections ({} mode)\n", s.path, s.mode);
    t += fmt::format("  shape          {} pulses x {} x {} pixels, gate {:.4g} ns ({})\n",
                     h.n_pulses, h.rows, h.cols, h.n_bins * h.gate_delta_s * 1e9, h.gate_mode);
    t += fmt::format("  detections     {} ({:.4g} per pulse, up to {} per pixel and pulse)\n",
                     s.detections, h.n_pulses ? double(s.detections) / h.n_pulses : 0.0,
                     s.max_returns);
    t += "  by label      ";
    for (const auto& [name, n] : s.by_label)
        if (n) t += fmt::format(" {} {}", name, n);
    t += "\n";
    t += fmt::format("  detection p    {:.4f} over {} pixel-pulses with expected signal\n",
                     s.detection_probability, s.pixel_pulses_with_signal);
    t += fmt::format(
        "  false alarms   {:.4g} per pixel per second of gate ({} non-signal detections)\n",
        s.false_alarm_rate_hz, s.noise);
    const detect::RangeCalibration& cal = s.calibration;
    if (cal.empty()) return t + "  calibration    none (raw discriminator times)\n";
    t += fmt::format("  calibration    {}: T0 {:.4f} ns (+/- {:.2g} ns over sampling phases)",
                     detect::calibration_method_name(cal.method), cal.t0_s * 1e9,
                     cal.t0_phase_sigma_s * 1e9);
    if (!cal.walk_amplitude.empty()) {
        double lo = cal.walk_s.front(), hi = lo;
        for (double w : cal.walk_s) lo = std::min(lo, w), hi = std::max(hi, w);
        t += fmt::format(
            "; walk {:.4f}..{:.4f} ns over {} entries ({:.4g}..{:.4g}), residual mean {:.2g} ns, "
            "rms {:.2g} ns",
            lo * 1e9, hi * 1e9, cal.walk_amplitude.size(), cal.walk_amplitude.front(),
            cal.walk_amplitude.back(), cal.residual_mean_s * 1e9, cal.residual_rms_s * 1e9);
    }
    return t + "\n";
}

LasSummary summarize_las(const std::string& path) {
    products::LasReader las(path);
    LasSummary s;
    s.path = path;
    s.header = las.header();
    products::LasPoint p;
    glm::dvec3 lo(1e300), hi(-1e300);
    while (las.read(p)) {
        ++s.classes[p.classification], ++s.returns[p.return_number], ++s.points_read;
        lo = glm::min(lo, glm::dvec3(p.x, p.y, p.z)), hi = glm::max(hi, glm::dvec3(p.x, p.y, p.z));
    }
    if (s.points_read) s.min = lo, s.max = hi;
    return s;
}

nlohmann::json to_json(const LasSummary& s) {
    const products::LasHeader& h = s.header;
    nlohmann::json j;
    j["file"] = s.path;
    j["point_count"] = h.point_count;
    j["las_version"] = fmt::format("{}.{}", h.version_major, h.version_minor);
    j["point_format"] = h.point_format;
    j["crs_epsg"] = h.crs.epsg ? nlohmann::json(*h.crs.epsg) : nlohmann::json();
    j["crs_wkt"] = h.crs.wkt;
    j["horizontal_unit"] = products::crs_unit_name(h.crs.horizontal_unit);
    j["vertical_unit"] = products::crs_unit_name(h.crs.vertical_unit);
    j["vertical_unit_assumed"] = h.crs.vertical_unit_assumed;
    j["bounds"] = {{"min", {s.min.x, s.min.y, s.min.z}}, {"max", {s.max.x, s.max.y, s.max.z}}};
    j["header_bounds"] = {{"min", {h.min.x, h.min.y, h.min.z}},
                          {"max", {h.max.x, h.max.y, h.max.z}}};
    nlohmann::json cc = nlohmann::json::object(), rc = nlohmann::json::object();
    for (auto [k, v] : s.classes) cc[std::to_string(k)] = v;
    for (auto [k, v] : s.returns) rc[std::to_string(k)] = v;
    j["class_counts"] = cc;
    j["return_counts"] = rc;
    j["extra_bytes"] = nlohmann::json::array();
    for (const auto& f : h.extra_fields) j["extra_bytes"].push_back(f.name);
    j["system_identifier"] = h.system_identifier;
    j["generating_software"] = h.generating_software;
    return j;
}

std::string to_text(const LasSummary& s) {
    const products::LasHeader& h = s.header;
    std::string t = fmt::format("{}: LAS {}.{}, point format {}, {} points ({} bytes each)\n",
                                s.path, h.version_major, h.version_minor, int(h.point_format),
                                h.point_count, h.point_record_length);
    t += fmt::format(
        "  crs            {} ({}), units {} / {}{}\n",
        h.crs.epsg ? fmt::format("EPSG:{}", *h.crs.epsg) : (h.crs.empty() ? "none" : "custom"),
        h.crs_source.empty() ? "-" : h.crs_source, products::crs_unit_name(h.crs.horizontal_unit),
        products::crs_unit_name(h.crs.vertical_unit),
        h.crs.vertical_unit_assumed ? " (vertical assumed)" : "");
    t += fmt::format(
        "  bounds         x {:.3f}..{:.3f}  y {:.3f}..{:.3f}  z {:.3f}..{:.3f} (file units)\n",
        s.min.x, s.max.x, s.min.y, s.max.y, s.min.z, s.max.z);
    t += "  classes       ";
    for (auto [k, v] : s.classes) t += fmt::format(" {}:{}", k, v);
    t += "\n  returns       ";
    for (auto [k, v] : s.returns) t += fmt::format(" {}:{}", k, v);
    return t + "\n";
}

}  // namespace photongate::app
