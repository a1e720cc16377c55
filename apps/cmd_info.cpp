#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <glm/common.hpp>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "apps/command.h"
#include "detect/detect_records.h"
#include "products/las_io.h"
#include "sim/core/error.h"
#include "sim/core/geodesy.h"
#include "sim/core/h5.h"
#include "sim/core/moments.h"
#include "sim/core/units.h"
#include "sim/sim_records.h"

namespace photongate::app {
namespace {

struct InfoArgs {
    std::string file;
    bool json = false;
    bool schema = false;
    int64_t max_pulses = 20;
};

// Count-weighted arrival statistics of one pulse (bin centres, relative to emission).
struct ArrivalStats {
    double total = 0, mean_s = 0, std_s = 0;
};

ArrivalStats arrival_stats(const sim::PulseSpans& s, double gate_start_s, double delta_s) {
    // Two passes with a shifted origin keep the variance exact for a narrow return far out.
    double sw = 0, swt = 0;
    for (size_t i = 0; i < s.row.size(); ++i)
        for (uint32_t b = 0; b < s.length[i]; ++b) {
            const double v = s.values[s.offset[i] + b];
            sw += v;
            swt += v * (s.first_bin[i] + b + 0.5);
        }
    ArrivalStats a;
    a.total = sw;
    if (sw <= 0) return a;
    const double mean_bin = swt / sw;
    double sv = 0;
    for (size_t i = 0; i < s.row.size(); ++i)
        for (uint32_t b = 0; b < s.length[i]; ++b) {
            const double d = s.first_bin[i] + b + 0.5 - mean_bin;
            sv += s.values[s.offset[i] + b] * d * d;
        }
    a.mean_s = gate_start_s + mean_bin * delta_s;
    a.std_s = std::sqrt(sv / sw) * delta_s;
    return a;
}

int info_cube(const InfoArgs& a) {
    // Streamed, and with --json the pulses written as they are read: memory that does not grow
    // with the number of pulses (a million-pulse cube's table alone is 312 MB, its JSON 2 GB).
    sim::CubeReader cube(a.file, sim::PulseTable::kStreamed);
    const sim::CubeHeader& h = cube.header();
    nlohmann::json j;
    j["file"] = a.file;
    j["format"] = sim::kCubeFormat;
    j["format_version"] = h.format_version;
    j["rows"] = h.rows, j["cols"] = h.cols, j["n_bins"] = h.n_bins, j["n_pulses"] = h.n_pulses;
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

    sim::PulseSpans spans;
    WeightedMoments arrival;  // every pulse's return pooled (stable far from emission)
    // Ground footprint: each pulse's count-weighted return, placed along the receiver's optical
    // axis at range c·t/2 (co-axial approximation).
    glm::dvec3 fmin(1e300), fmax(-1e300), pmin(1e300), pmax(-1e300);
    double gmin = 1e300, gmax = -1e300;
    int32_t max_line = -1;
    uint64_t n_spans = 0, n_values = 0;
    // Passive (solar) background per pixel-pulse.
    double bg_sum = 0, bg_max = 0;
    uint64_t bg_lit = 0, bg_n = 0;
    double t_begin = 0.0, t_end = 0.0;
    struct Listed {
        uint64_t index;
        double emission_time_s;
        ArrivalStats arrival;
    };
    std::vector<Listed> listed;  // the text listing's first --max-pulses pulses
    // With --json each pulse's line goes to a scratch file as it is read; stdout gets the whole
    // object only once every pulse is read, so a cube that fails half-way prints no JSON at all.
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> pulse_lines(
        a.json ? std::tmpfile() : nullptr, [](std::FILE* f) { return f ? std::fclose(f) : 0; });
    if (a.json && !pulse_lines)
        throw InputError(a.file,
                         std::string("cannot make a scratch file: ") + std::strerror(errno));
    for (uint64_t i = 0; i < cube.pulse_count(); ++i) {
        const sim::PulseRecord r = cube.record(i);
        if (i == 0) t_begin = r.emission_time_s;
        t_end = r.emission_time_s;
        cube.read_pulse(r.index, spans);
        for (float b : cube.background_rate_hz(r.index)) {
            bg_sum += b, bg_max = std::max(bg_max, double(b)), bg_lit += b > 0.0f, ++bg_n;
        }
        const ArrivalStats s = arrival_stats(spans, r.gate_start_s, h.gate_delta_s);
        n_spans += spans.row.size();
        n_values += spans.values.size();
        pmin = glm::min(pmin, r.platform_position_enu),
        pmax = glm::max(pmax, r.platform_position_enu);
        gmin = std::min(gmin, r.gate_start_s), gmax = std::max(gmax, r.gate_start_s);
        max_line = std::max(max_line, r.flight_line);
        if (s.total > 0) {
            const glm::dvec3 p =
                r.receiver_position_enu +
                0.5 * kSpeedOfLight_mps * s.mean_s * (r.q_enu_from_rx * glm::dvec3(0, 0, 1));
            fmin = glm::min(fmin, p), fmax = glm::max(fmax, p);
        }
        arrival.merge(s.total, s.mean_s, s.std_s * s.std_s);
        if (!a.json && int64_t(i) < a.max_pulses) listed.push_back({r.index, r.emission_time_s, s});
        if (a.json) {
            const std::string line =
                (i ? ",\n    " : "\n    ") +
                nlohmann::json{
                    {"index", r.index},
                    {"emission_time_s", r.emission_time_s},
                    {"total_counts", s.total},
                    {"mean_arrival_s", s.total > 0 ? nlohmann::json(s.mean_s) : nlohmann::json()},
                    {"arrival_std_s", s.total > 0 ? nlohmann::json(s.std_s) : nlohmann::json()},
                    {"spans", spans.row.size()}}
                    .dump();
            if (std::fwrite(line.data(), 1, line.size(), pulse_lines.get()) != line.size())
                throw InputError(
                    a.file, std::string("cannot write the scratch file: ") + std::strerror(errno));
        }
    }
    const double all_w = arrival.weight(), mean = arrival.mean(), sd = arrival.std_dev();
    const bool any = cube.pulse_count() > 0;
    if (any) {
        j["trajectory"] = {{"motion", h.motion},
                           {"mount", h.mount},
                           {"t_begin_s", t_begin},
                           {"t_end_s", t_end},
                           {"flight_lines", max_line + 1},
                           {"platform_enu_min_m", {pmin.x, pmin.y, pmin.z}},
                           {"platform_enu_max_m", {pmax.x, pmax.y, pmax.z}}};
        j["gate"]["mode"] = h.gate_mode;
        j["gate"]["pulse_start_min_s"] = gmin;
        j["gate"]["pulse_start_max_s"] = gmax;
    }
    const bool has_fp = fmin.x <= fmax.x;
    const LocalFrame frame(
        Geodetic{h.origin_lat_deg * kDegToRad, h.origin_lon_deg * kDegToRad, h.origin_h_m});
    Geodetic g0, g1;
    if (has_fp) {
        g0 = frame.geodetic_from_enu(fmin), g1 = frame.geodetic_from_enu(fmax);
        j["footprint"] = {{"enu_min_m", {fmin.x, fmin.y, fmin.z}},
                          {"enu_max_m", {fmax.x, fmax.y, fmax.z}},
                          {"lat_deg", {g0.lat_rad / kDegToRad, g1.lat_rad / kDegToRad}},
                          {"lon_deg", {g0.lon_rad / kDegToRad, g1.lon_rad / kDegToRad}}};
    }
    j["n_spans"] = n_spans;
    j["n_values"] = n_values;
    j["total_counts"] = all_w;
    j["mean_counts_per_pulse"] = h.n_pulses ? all_w / h.n_pulses : 0.0;
    j["mean_arrival_s"] = all_w > 0 ? nlohmann::json(mean) : nlohmann::json();
    j["arrival_std_s"] = all_w > 0 ? nlohmann::json(sd) : nlohmann::json();
    const double bg_mean = bg_n ? bg_sum / double(bg_n) : 0.0;
    const double gate_s = h.n_bins * h.gate_delta_s;
    j["background_rate_hz"] = {{"mean", bg_mean},
                               {"max", bg_max},
                               {"lit_fraction", bg_n ? double(bg_lit) / double(bg_n) : 0.0},
                               {"mean_photons_per_gate", bg_mean * gate_s}};
    if (a.json) {
        // The pulses first, then the rest of the object (dump(2) less its opening brace).
        const std::string rest =
            j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace).substr(2);
        std::cout << "{\n  \"pulses\": [";
        std::rewind(pulse_lines.get());
        char buf[1 << 16];
        for (size_t n; (n = std::fread(buf, 1, sizeof buf, pulse_lines.get())) > 0;)
            std::cout.write(buf, std::streamsize(n));
        std::cout << "\n  ],\n" << rest << "\n";
        return 0;
    }
    std::cout << fmt::format("{}: photongate cube v{} ({})\n", a.file, h.format_version,
                             h.software_version);
    std::cout << fmt::format(
        "  shape          {} pulses x {} x {} pixels x {} bins ({} spans, {} values stored)\n",
        h.n_pulses, h.rows, h.cols, h.n_bins, n_spans, n_values);
    if (h.gate_mode == "range_tracking")
        std::cout << fmt::format(
            "  gate           range tracking, {:.4g} ns window of {:.4g} ns bins, starts {:.3f} .. "
            "{:.3f} ns\n",
            h.n_bins * h.gate_delta_s * 1e9, h.gate_delta_s * 1e9, gmin * 1e9, gmax * 1e9);
    else
        std::cout << fmt::format(
            "  gate           {:.3f} .. {:.3f} ns after emission, {:.4g} ns bins\n",
            h.gate_start_s * 1e9, h.gate_stop_s * 1e9, h.gate_delta_s * 1e9);
    if (any)
        std::cout << fmt::format(
            "  platform       {} ({} flight lines), mount {}; pulses {:.6f} .. {:.6f} s; "
            "track E {:.1f}..{:.1f} N {:.1f}..{:.1f} U {:.1f}..{:.1f} m\n",
            h.motion, max_line + 1, h.mount, t_begin, t_end, pmin.x, pmax.x, pmin.y, pmax.y, pmin.z,
            pmax.z);
    if (has_fp)
        std::cout << fmt::format(
            "  footprint      E {:.1f}..{:.1f} N {:.1f}..{:.1f} U {:.1f}..{:.1f} m ENU; "
            "lat {:.6f}..{:.6f}, lon {:.6f}..{:.6f} deg\n",
            fmin.x, fmax.x, fmin.y, fmax.y, fmin.z, fmax.z, g0.lat_rad / kDegToRad,
            g1.lat_rad / kDegToRad, g0.lon_rad / kDegToRad, g1.lon_rad / kDegToRad);
    std::cout << fmt::format(
        "  source         {:.1f} nm, {:.4g} uJ ({:.4g} photons), {} pulse FWHM {:.4g} ns, {} beam "
        "{:.4g} mrad\n",
        h.wavelength_m * 1e9, h.pulse_energy_j * 1e6, h.photons_per_pulse_emitted, h.pulse_shape,
        h.pulse_fwhm_s * 1e9, h.beam_profile, h.divergence_rad * 1e3);
    std::cout << fmt::format(
        "  receiver       aperture {:.4g} m, optics {:.3g}, IFOV {:.4g} x {:.4g} urad\n",
        h.aperture_diameter_m, h.optics_transmission, h.ifov_x_rad * 1e6, h.ifov_y_rad * 1e6);
    std::cout << fmt::format(
        "  origin         {:.7f} deg, {:.7f} deg, {:.3f} m; seed {}; {} photons/pulse modeled\n",
        h.origin_lat_deg, h.origin_lon_deg, h.origin_h_m, h.seed, h.photons_per_pulse_modeled);
    std::cout << fmt::format("  counts         {:.6g} photons in all, {:.6g} per pulse\n", all_w,
                             h.n_pulses ? all_w / h.n_pulses : 0.0);
    if (all_w > 0)
        std::cout << fmt::format(
            "  arrival        mean {:.4f} ns (range {:.4f} m), spread {:.4f} ns\n", mean * 1e9,
            0.5 * kSpeedOfLight_mps * mean, sd * 1e9);
    if (bg_lit > 0)
        std::cout << fmt::format(
            "  background     passive (solar) {:.4g} photons/s per pixel on average, {:.4g} at "
            "most, "
            "{:.1f} % of pixel-pulses lit; {:.4g} photons per pixel in the {:.4g} ns gate\n",
            bg_mean, bg_max, 100.0 * double(bg_lit) / double(bg_n), bg_mean * gate_s, gate_s * 1e9);
    else
        std::cout << "  background     none (no sun, or night)\n";
    std::cout << "  pulse  emission_s      counts        mean_ns      std_ns\n";
    for (const Listed& p : listed)
        std::cout << fmt::format(
            "  {:5d}  {:<14.6f}  {:<12.6g}  {:<11s} {}\n", p.index, p.emission_time_s,
            p.arrival.total,
            p.arrival.total > 0 ? fmt::format("{:.4f}", p.arrival.mean_s * 1e9) : "-",
            p.arrival.total > 0 ? fmt::format("{:.4f}", p.arrival.std_s * 1e9) : "-");
    if (int64_t(cube.pulse_count()) > a.max_pulses)
        std::cout << fmt::format("  ... {} more pulses (--max-pulses, or --json for all)\n",
                                 cube.pulse_count() - uint64_t(a.max_pulses));
    return 0;
}

int info_detections(const InfoArgs& a) {
    detect::DetectionsReader r(a.file);
    const sim::CubeHeader& h = r.cube_header();
    const auto& det = r.detections();
    uint64_t by_label[detect::kLabelCount] = {};
    uint64_t max_returns = 0;
    for (const auto& d : det)
        ++by_label[int(d.label)], max_returns = std::max<uint64_t>(max_returns, d.return_count);
    const uint64_t noise = det.size() - by_label[int(detect::Label::kSignal)];
    const double gate_s = h.n_bins * h.gate_delta_s;
    const double pixel_pulses = double(h.n_pulses) * h.rows * h.cols;
    const double far_hz = pixel_pulses > 0 ? noise / (pixel_pulses * gate_s) : 0.0;
    const double pd = r.pixel_pulses_with_signal() ? double(r.pixel_pulses_with_signal_detected()) /
                                                         r.pixel_pulses_with_signal()
                                                   : 0.0;
    nlohmann::json j;
    j["file"] = a.file;
    j["format"] = detect::kDetectionsFormat;
    j["mode"] = r.mode();
    j["rows"] = h.rows, j["cols"] = h.cols, j["n_bins"] = h.n_bins, j["n_pulses"] = h.n_pulses;
    j["gate"] = {{"delta_s", h.gate_delta_s}, {"duration_s", gate_s}, {"mode", h.gate_mode}};
    j["n_detections"] = det.size();
    nlohmann::json labels;
    for (int i = 0; i < detect::kLabelCount; ++i)
        labels[detect::label_name(detect::Label(i))] = by_label[i];
    j["counts_by_label"] = labels;
    j["pixel_pulses_with_signal"] = r.pixel_pulses_with_signal();
    j["detection_probability"] = pd;
    j["false_alarm_rate_hz"] = far_hz;
    j["max_returns_per_pixel"] = max_returns;
    j["detector"] = nlohmann::json::parse(r.detector_json());
    const detect::RangeCalibration& cal = r.calibration();
    j["range_calibration"] = nlohmann::json::parse(cal.to_json());
    if (a.json) {
        std::cout << j.dump(2) << "\n";
        return 0;
    }
    std::cout << fmt::format("{}: photongate detections ({} mode)\n", a.file, r.mode());
    std::cout << fmt::format("  shape          {} pulses x {} x {} pixels, gate {:.4g} ns ({})\n",
                             h.n_pulses, h.rows, h.cols, gate_s * 1e9, h.gate_mode);
    std::cout << fmt::format(
        "  detections     {} ({:.4g} per pulse, up to {} per pixel and pulse)\n", det.size(),
        h.n_pulses ? double(det.size()) / h.n_pulses : 0.0, max_returns);
    std::cout << "  by label      ";
    for (int i = 0; i < detect::kLabelCount; ++i)
        if (by_label[i])
            std::cout << fmt::format(" {} {}", detect::label_name(detect::Label(i)), by_label[i]);
    std::cout << "\n";
    std::cout << fmt::format("  detection p    {:.4f} over {} pixel-pulses with expected signal\n",
                             pd, r.pixel_pulses_with_signal());
    std::cout << fmt::format(
        "  false alarms   {:.4g} per pixel per second of gate ({} non-signal detections)\n", far_hz,
        noise);
    if (cal.empty()) {
        std::cout << "  calibration    none (raw discriminator times)\n";
    } else {
        std::cout << fmt::format(
            "  calibration    {}: T0 {:.4f} ns (+/- {:.2g} ns over sampling phases)",
            detect::calibration_method_name(cal.method), cal.t0_s * 1e9,
            cal.t0_phase_sigma_s * 1e9);
        if (!cal.walk_amplitude.empty()) {
            double lo = cal.walk_s.front(), hi = lo;
            for (double w : cal.walk_s) lo = std::min(lo, w), hi = std::max(hi, w);
            std::cout << fmt::format(
                "; walk {:.4f}..{:.4f} ns over {} entries ({:.4g}..{:.4g}), residual mean {:.2g} "
                "ns, "
                "rms {:.2g} ns",
                lo * 1e9, hi * 1e9, cal.walk_amplitude.size(), cal.walk_amplitude.front(),
                cal.walk_amplitude.back(), cal.residual_mean_s * 1e9, cal.residual_rms_s * 1e9);
        }
        std::cout << "\n";
    }
    return 0;
}

int info_las(const InfoArgs& a) {
    products::LasReader las(a.file);
    const products::LasHeader& h = las.header();
    std::map<int, uint64_t> classes, returns;
    products::LasPoint p;
    glm::dvec3 lo(1e300), hi(-1e300);
    uint64_t n = 0;
    while (las.read(p)) {
        ++classes[p.classification], ++returns[p.return_number], ++n;
        lo = glm::min(lo, glm::dvec3(p.x, p.y, p.z)), hi = glm::max(hi, glm::dvec3(p.x, p.y, p.z));
    }
    if (n == 0) lo = hi = glm::dvec3(0.0);
    nlohmann::json j;
    j["file"] = a.file;
    j["point_count"] = h.point_count;
    j["las_version"] = fmt::format("{}.{}", h.version_major, h.version_minor);
    j["point_format"] = h.point_format;
    j["crs_epsg"] = h.crs.epsg ? nlohmann::json(*h.crs.epsg) : nlohmann::json();
    j["crs_wkt"] = h.crs.wkt;
    j["horizontal_unit"] = products::crs_unit_name(h.crs.horizontal_unit);
    j["vertical_unit"] = products::crs_unit_name(h.crs.vertical_unit);
    j["vertical_unit_assumed"] = h.crs.vertical_unit_assumed;
    j["bounds"] = {{"min", {lo.x, lo.y, lo.z}}, {"max", {hi.x, hi.y, hi.z}}};
    j["header_bounds"] = {{"min", {h.min.x, h.min.y, h.min.z}},
                          {"max", {h.max.x, h.max.y, h.max.z}}};
    nlohmann::json cc = nlohmann::json::object(), rc = nlohmann::json::object();
    for (auto [k, v] : classes) cc[std::to_string(k)] = v;
    for (auto [k, v] : returns) rc[std::to_string(k)] = v;
    j["class_counts"] = cc;
    j["return_counts"] = rc;
    j["extra_bytes"] = nlohmann::json::array();
    for (const auto& f : h.extra_fields) j["extra_bytes"].push_back(f.name);
    j["system_identifier"] = h.system_identifier;
    j["generating_software"] = h.generating_software;
    if (a.json) {
        std::cout << j.dump(2) << "\n";
        return 0;
    }
    std::cout << fmt::format("{}: LAS {}.{}, point format {}, {} points ({} bytes each)\n", a.file,
                             h.version_major, h.version_minor, int(h.point_format), h.point_count,
                             h.point_record_length);
    std::cout << fmt::format(
        "  crs            {} ({}), units {} / {}{}\n",
        h.crs.epsg ? fmt::format("EPSG:{}", *h.crs.epsg) : (h.crs.empty() ? "none" : "custom"),
        h.crs_source.empty() ? "-" : h.crs_source, products::crs_unit_name(h.crs.horizontal_unit),
        products::crs_unit_name(h.crs.vertical_unit),
        h.crs.vertical_unit_assumed ? " (vertical assumed)" : "");
    std::cout << fmt::format(
        "  bounds         x {:.3f}..{:.3f}  y {:.3f}..{:.3f}  z {:.3f}..{:.3f} (file units)\n",
        lo.x, hi.x, lo.y, hi.y, lo.z, hi.z);
    std::cout << "  classes       ";
    for (auto [k, v] : classes) std::cout << fmt::format(" {}:{}", k, v);
    std::cout << "\n  returns       ";
    for (auto [k, v] : returns) std::cout << fmt::format(" {}:{}", k, v);
    std::cout << "\n";
    return 0;
}

int run_info(const InfoArgs& a) {
    if (a.schema) {
        std::cout << "| path (@ = root attribute) | type | unit | meaning |\n|---|---|---|---|\n";
        for (const auto& f : sim::cube_schema())
            std::cout << fmt::format("| `{}` | {} | {} | {} |\n", f.path, f.type, f.unit,
                                     f.meaning);
        return 0;
    }
    if (a.file.empty()) throw UsageError("info: a FILE is required (or --schema)");
    const std::string ext = std::filesystem::path(a.file).extension().string();
    if (ext == ".las" || ext == ".laz" || ext == ".LAS" || ext == ".LAZ") return info_las(a);
    std::string format;
    {
        const h5::File f = h5::File::open(a.file);
        if (!f.has_attr("format"))
            throw InputError(a.file, "HDF5 file without a photongate 'format' attribute");
        format = f.attr_string("format");
    }
    if (format == detect::kDetectionsFormat) return info_detections(a);
    return info_cube(a);
}

}  // namespace

CommandSpec info_command(GlobalOptions&) {
    // Owned by the spec (its option targets point into it, its run holds it): each command line
    // parses into fresh defaults, however many run in one process (the Python module).
    const auto a = std::make_shared<InfoArgs>();
    CommandSpec c;
    c.name = "info";
    c.summary =
        "describe a file: a cube (shape, gate, counts, arrival times), detections (labels, Pd, "
        "false alarms) or LAS (header, CRS, units, classes)";
    c.options = {
        {"file", "file to describe", &a->file, false},
        {"--schema", "print the cube file schema as a Markdown table", &a->schema, false},
        {"--json", "machine-readable output", &a->json, false},
        {"--max-pulses", "pulses listed in the human-readable table", &a->max_pulses, false},
    };
    c.run = [a] { return run_info(*a); };
    return c;
}

}  // namespace photongate::app
