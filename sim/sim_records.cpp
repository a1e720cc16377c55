#include "sim/sim_records.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>

#include "sim/chunked_column.h"
#include "sim/core/check.h"
#include "sim/core/error.h"
#include "sim/core/h5.h"

namespace photongate::sim {

const std::vector<CubeField>& cube_schema() {
    static const std::vector<CubeField> schema = {
        {"@format", "string", "", "\"photongate-cube\""},
        {"@format_version", "int64", "", "layout version (1)"},
        {"@complete", "int64", "", "1 once every pulse was written (a partial file never has it)"},
        {"@rows, @cols", "int64", "", "focal-plane shape"},
        {"@n_bins, @n_pulses", "int64", "", "bins per gate, pulses in the file"},
        {"@gate_start_s, @gate_stop_s, @gate_delta_s", "float64", "s",
         "bin k covers [start + k·delta, start + (k+1)·delta) after emission (nominal; per pulse "
         "in /pulses/gate_start_s)"},
        {"@wavelength_m", "float64", "m", "source wavelength"},
        {"@pulse_shape, @pulse_fwhm_s, @pulse_sigma_s", "string, float64", "s", "temporal profile"},
        {"@pulse_cdf_t_s, @pulse_cdf", "float64 [n]", "s, 1",
         "emitted pulse: cumulative energy fraction at times after its peak (linear between; the "
         "receiver's T0 reference)"},
        {"@beam_profile, @divergence_rad", "string, float64", "rad",
         "angular profile and its half-angle"},
        {"@pulse_energy_j, @photons_per_pulse_emitted", "float64", "J, photons",
         "E and N0 = E·λ/(h·c)"},
        {"@photons_per_pulse_modeled, @seed", "int64", "", "Monte Carlo photons per pulse, seed"},
        {"@ifov_x_rad, @ifov_y_rad", "float64", "rad",
         "pixel IFOV along rows (rx +x) and columns (rx +y)"},
        {"@receiver_aperture_diameter_m, @optics_transmission", "float64", "m, 1", "receiver"},
        {"@origin_lat_deg, @origin_lon_deg, @origin_h_m", "float64", "deg, deg, m",
         "scene origin (WGS84) of the ENU frame"},
        {"@crs_wkt", "string", "",
         "CRS of the products (scene DEM's, else UTM zone of the origin)"},
        {"@gate_mode", "string", "", "\"fixed\" or \"range_tracking\""},
        {"@motion, @mount", "string", "",
         "platform motion (static, flight_lines, trajectory) and scan pattern"},
        {"@lever_arm_body_m, @q_body_from_boresight", "float64 [3], [4]", "m; w, x, y, z",
         "instrument mounting in the body frame"},
        {"@source_position_instr_m, @q_instr_from_src", "float64 [3], [4]", "m; w, x, y, z",
         "source pose in the instrument frame"},
        {"@receiver_position_instr_m, @q_instr_from_rx", "float64 [3], [4]", "m; w, x, y, z",
         "receiver pose in the instrument frame"},
        {"@config_json, @software_version", "string", "",
         "resolved config (defaults and --set applied), version"},
        {"/focal_plane/los_rx", "float64 [rows][cols][3]", "unit",
         "pixel-centre line of sight, receiver frame"},
        {"/cube/span_pulse, /cube/span_row, /cube/span_col", "uint32 [n_spans]", "",
         "the (pulse, pixel) of each span"},
        {"/cube/span_first_bin, /cube/span_length", "uint32 [n_spans]", "bins",
         "the span's first bin and length"},
        {"/cube/span_offset", "uint64 [n_spans]", "",
         "index of the span's first value in /cube/values"},
        {"/cube/values", "float32 [n_values]", "photons",
         "expected counts at the detector (after optics), fractional"},
        {"/pulses/emission_time_s", "float64 [n_pulses]", "s",
         "trajectory time of emission (peak of the pulse)"},
        {"/pulses/gate_start_s", "float64 [n_pulses]", "s", "gate start after emission"},
        {"/pulses/task", "uint32 [n_pulses]", "", "task window index"},
        {"/pulses/background_rate_hz", "float32 [n_pulses][rows][cols]", "photons/s",
         "passive background rate (zeros if none)"},
        {"/pulses/platform_position_enu_m", "float64 [n_pulses][3]", "m, ENU", "true body origin"},
        {"/pulses/platform_q_enu_from_body", "float64 [n_pulses][4]", "w, x, y, z",
         "true attitude"},
        {"/pulses/reported_platform_position_enu_m", "float64 [n_pulses][3]", "m, ENU",
         "body origin as the GNSS/INS reports it"},
        {"/pulses/reported_platform_q_enu_from_body", "float64 [n_pulses][4]", "w, x, y, z",
         "attitude as reported"},
        {"/pulses/flight_line", "int32 [n_pulses]", "", "generated flight line id (-1 if none)"},
        {"/pulses/mount_angles_rad", "float64 [n_pulses][3]", "rad",
         "mount rotation about body x, y, z"},
        {"/pulses/source_position_enu_m", "float64 [n_pulses][3]", "m, ENU", "laser exit position"},
        {"/pulses/source_q_enu_from_src", "float64 [n_pulses][4]", "w, x, y, z",
         "beam axis is src +z"},
        {"/pulses/receiver_position_enu_m", "float64 [n_pulses][3]", "m, ENU",
         "receiver entrance pupil"},
        {"/pulses/receiver_q_enu_from_rx", "float64 [n_pulses][4]", "w, x, y, z",
         "optical axis is rx +z"},
        {"/pulses/total_counts", "float64 [n_pulses]", "photons", "Σ of the pulse's values"},
        {"/pulses/span_start, /pulses/span_count", "uint64 [n_pulses]", "",
         "the pulse's rows of /cube/span_*"},
    };
    return schema;
}

namespace {

glm::dvec3 vec3_at(const std::vector<double>& v, size_t i) {
    return {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
}
glm::dquat quat_at(const std::vector<double>& v, size_t i) {
    return glm::dquat(v[4 * i], v[4 * i + 1], v[4 * i + 2], v[4 * i + 3]);
}

// A rotation quaternion's norm, and whether a norm is one (quaternions, lines of sight; to 1e-3:
// float round trips and the renormalisations of a trajectory's interpolation stay far inside; NaN
// is not).
double quat_norm(const glm::dquat& q) {
    return std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
}
bool unit_norm(double n) {
    return std::abs(n - 1.0) <= 1e-3;
}

}  // namespace

void check_pulse_geometry(const std::string& file, const PulseRecord& r) {
    auto bad = [&](const char* what, const std::string& why) {
        throw InputError(file, fmt::format("pulse {}: {} {}", r.index, what, why));
    };
    auto quat = [&](const char* what, const glm::dquat& q) {
        if (const double n = quat_norm(q); !unit_norm(n))
            bad(what, fmt::format("has norm {} (a rotation quaternion has norm 1)", n));
    };
    auto vec = [&](const char* what, const glm::dvec3& v) {
        if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
            bad(what, "is not finite");
    };
    if (!std::isfinite(r.emission_time_s)) bad("emission_time_s", "is not finite");
    if (!std::isfinite(r.gate_start_s)) bad("gate_start_s", "is not finite");
    vec("platform_position_enu_m", r.platform_position_enu);
    vec("reported_platform_position_enu_m", r.reported_position_enu);
    vec("source_position_enu_m", r.source_position_enu);
    vec("receiver_position_enu_m", r.receiver_position_enu);
    vec("mount_angles_rad", r.mount_angles_rad);
    quat("platform_q_enu_from_body", r.q_enu_from_body);
    quat("reported_platform_q_enu_from_body", r.reported_q_enu_from_body);
    quat("source_q_enu_from_src", r.q_enu_from_src);
    quat("receiver_q_enu_from_rx", r.q_enu_from_rx);
}

void check_line_of_sight(const std::string& file, size_t pixel, const glm::dvec3& d) {
    const double n = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    if (!unit_norm(n))
        throw InputError(
            file,
            fmt::format(
                "focal_plane/los_rx of pixel {} has norm {} (a line of sight is a unit vector)",
                pixel, n));
}

namespace {

// The pulse table's columns and the values per row each must have.
struct PulseColumn {
    const char* name;
    uint64_t width;
};
const PulseColumn kPulseColumns[] = {{"pulses/emission_time_s", 1},
                                     {"pulses/gate_start_s", 1},
                                     {"pulses/task", 1},
                                     {"pulses/total_counts", 1},
                                     {"pulses/span_start", 1},
                                     {"pulses/span_count", 1},
                                     {"pulses/platform_position_enu_m", 3},
                                     {"pulses/platform_q_enu_from_body", 4},
                                     {"pulses/mount_angles_rad", 3},
                                     {"pulses/source_position_enu_m", 3},
                                     {"pulses/source_q_enu_from_src", 4},
                                     {"pulses/receiver_position_enu_m", 3},
                                     {"pulses/receiver_q_enu_from_rx", 4},
                                     {"pulses/reported_platform_position_enu_m", 3},
                                     {"pulses/reported_platform_q_enu_from_body", 4},
                                     {"pulses/flight_line", 1}};

template <class T>
std::vector<T> rows_of(const h5::Location& f, const char* name, uint64_t first, uint64_t count,
                       size_t width) {
    std::vector<T> v(size_t(count) * width);
    h5::RowReader(f, name).read(first, count, v.data());
    return v;
}

}  // namespace

void check_pulse_table(const h5::Location& f, uint64_t n) {
    for (const auto& [name, width] : kPulseColumns) {
        const auto d = f.dims(name);
        if (d.empty() || d[0] != n)
            throw InputError(f.file_name(), fmt::format("{} has {} rows, expected {}", name,
                                                        d.empty() ? 0 : d[0], n));
        uint64_t row = 1;
        for (size_t k = 1; k < d.size(); ++k) row *= d[k];
        if (row != width || (width == 1 && d.size() != 1))
            throw InputError(f.file_name(),
                             fmt::format("{} has {} values a row, expected {}", name, row, width));
    }
    const auto d = f.dims("pulses/background_rate_hz");
    if (d.empty() || d[0] != n)
        throw InputError(f.file_name(), fmt::format("pulses/background_rate_hz has {} rows, "
                                                    "expected {}",
                                                    d.empty() ? 0 : d[0], n));
}

std::vector<PulseRecord> read_pulse_rows(const h5::Location& f, uint64_t first, uint64_t count) {
    const std::string& path = f.file_name();
    const auto t = rows_of<double>(f, "pulses/emission_time_s", first, count, 1);
    const auto g = rows_of<double>(f, "pulses/gate_start_s", first, count, 1);
    const auto task = rows_of<uint32_t>(f, "pulses/task", first, count, 1);
    const auto tot = rows_of<double>(f, "pulses/total_counts", first, count, 1);
    const auto ss = rows_of<uint64_t>(f, "pulses/span_start", first, count, 1);
    const auto sc = rows_of<uint64_t>(f, "pulses/span_count", first, count, 1);
    const auto pp = rows_of<double>(f, "pulses/platform_position_enu_m", first, count, 3);
    const auto pq = rows_of<double>(f, "pulses/platform_q_enu_from_body", first, count, 4);
    const auto ma = rows_of<double>(f, "pulses/mount_angles_rad", first, count, 3);
    const auto sp = rows_of<double>(f, "pulses/source_position_enu_m", first, count, 3);
    const auto sq = rows_of<double>(f, "pulses/source_q_enu_from_src", first, count, 4);
    const auto rp = rows_of<double>(f, "pulses/receiver_position_enu_m", first, count, 3);
    const auto rq = rows_of<double>(f, "pulses/receiver_q_enu_from_rx", first, count, 4);
    const auto ep = rows_of<double>(f, "pulses/reported_platform_position_enu_m", first, count, 3);
    const auto eq = rows_of<double>(f, "pulses/reported_platform_q_enu_from_body", first, count, 4);
    const auto fl = rows_of<int32_t>(f, "pulses/flight_line", first, count, 1);
    std::vector<PulseRecord> pulses(count);
    for (uint64_t i = 0; i < count; ++i) {
        PulseRecord& r = pulses[i];
        r.index = first + i;
        r.task = task[i];
        r.emission_time_s = t[i];
        r.gate_start_s = g[i];
        r.total_counts = tot[i];
        r.span_start = ss[i];
        r.span_count = sc[i];
        r.platform_position_enu = vec3_at(pp, i);
        r.q_enu_from_body = quat_at(pq, i);
        r.mount_angles_rad = vec3_at(ma, i);
        r.source_position_enu = vec3_at(sp, i);
        r.q_enu_from_src = quat_at(sq, i);
        r.receiver_position_enu = vec3_at(rp, i);
        r.q_enu_from_rx = quat_at(rq, i);
        r.reported_position_enu = vec3_at(ep, i);
        r.reported_q_enu_from_body = quat_at(eq, i);
        r.flight_line = fl[i];
        check_pulse_geometry(path, r);
    }
    return pulses;
}

std::vector<PulseRecord> read_pulse_table(const h5::Location& f, uint64_t n) {
    check_pulse_table(f, n);
    return read_pulse_rows(f, 0, n);
}

// The pulse table's columns (names and shapes in cube_schema()), in the order of their column
// ids (after the writer's own: `column_base` + k).
struct PulseTableWriter::Impl {
    tbb::task_group tasks;  // first member: destroyed last, after every column is done with it
    std::vector<h5::AppendableDataset> datasets;
    std::optional<ChunkedColumn<double>> emission, gate_start, total, plat_pos, plat_q, mount,
        src_pos, src_q, rx_pos, rx_q, rep_pos, rep_q;
    std::optional<ChunkedColumn<uint32_t>> task;
    std::optional<ChunkedColumn<uint64_t>> span_start, span_count;
    std::optional<ChunkedColumn<int32_t>> line;
    std::optional<ChunkedColumn<float>> background;
    ~Impl() { tasks.wait(); }

    // out(k) gives column k's output.
    void make_columns(uint32_t rows, uint32_t cols, uint64_t first_pulse, bool whole_chunks_only,
                      const PrecompressedChunks* pre, int column_base,
                      const std::function<ChunkOutput(int)>& out) {
        int k = 0;
        auto make = [&](auto& column, uint64_t chunk_rows, uint64_t row_size) {
            ChunkedColumnOptions o;
            o.column = column_base + k, o.chunk_rows = chunk_rows, o.row_size = row_size,
            o.first_row = first_pulse;
            o.whole_chunks_only = whole_chunks_only, o.pre = pre;
            column.emplace(o, out(k), &tasks);
            ++k;
        };
        make(emission, 4096, 1), make(gate_start, 4096, 1), make(task, 4096, 1),
            make(total, 4096, 1);
        make(span_start, 4096, 1), make(span_count, 4096, 1);
        make(plat_pos, 1024, 3), make(plat_q, 1024, 4), make(mount, 1024, 3),
            make(src_pos, 1024, 3);
        make(src_q, 1024, 4), make(rx_pos, 1024, 3), make(rx_q, 1024, 4), make(rep_pos, 1024, 3),
            make(rep_q, 1024, 4);
        make(line, 4096, 1);
        make(background, std::max<uint64_t>(1, 65536 / (uint64_t(rows) * cols)),
             uint64_t(rows) * cols);
    }
};

namespace {
void put3(ChunkedColumn<double>& c, const glm::dvec3& x) {
    const double v[3] = {x.x, x.y, x.z};
    c.append(std::span<const double>(v, 3));
}
void put4(ChunkedColumn<double>& c, const glm::dquat& q) {
    const double v[4] = {q.w, q.x, q.y, q.z};
    c.append(std::span<const double>(v, 4));
}
}  // namespace

PulseTableWriter::PulseTableWriter(h5::Location p, uint32_t rows, uint32_t cols,
                                   const PrecompressedChunks* pre, int column_base)
    : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    auto& d = m.datasets;
    d.push_back(p.create_appendable<double>("emission_time_s", {}, 4096));
    d.push_back(p.create_appendable<double>("gate_start_s", {}, 4096));
    d.push_back(p.create_appendable<uint32_t>("task", {}, 4096));
    d.push_back(p.create_appendable<double>("total_counts", {}, 4096));
    d.push_back(p.create_appendable<uint64_t>("span_start", {}, 4096));
    d.push_back(p.create_appendable<uint64_t>("span_count", {}, 4096));
    d.push_back(p.create_appendable<double>("platform_position_enu_m", {3}, 1024));
    d.push_back(p.create_appendable<double>("platform_q_enu_from_body", {4}, 1024));
    d.push_back(p.create_appendable<double>("mount_angles_rad", {3}, 1024));
    d.push_back(p.create_appendable<double>("source_position_enu_m", {3}, 1024));
    d.push_back(p.create_appendable<double>("source_q_enu_from_src", {4}, 1024));
    d.push_back(p.create_appendable<double>("receiver_position_enu_m", {3}, 1024));
    d.push_back(p.create_appendable<double>("receiver_q_enu_from_rx", {4}, 1024));
    d.push_back(p.create_appendable<double>("reported_platform_position_enu_m", {3}, 1024));
    d.push_back(p.create_appendable<double>("reported_platform_q_enu_from_body", {4}, 1024));
    d.push_back(p.create_appendable<int32_t>("flight_line", {}, 4096));
    const uint64_t chunk_pulses = std::max<uint64_t>(1, 65536 / (uint64_t(rows) * cols));
    d.push_back(p.create_appendable<float>("background_rate_hz", {rows, cols}, chunk_pulses));
    m.make_columns(rows, cols, 0, false, pre, column_base, [&m](int k) -> ChunkOutput {
        return [&m, k](uint64_t index, std::span<const uint8_t> bytes, uint64_t rows_after) {
            m.datasets[size_t(k)].write_compressed_chunk(index, bytes, rows_after);
        };
    });
}

PulseTableWriter::PulseTableWriter(ChunkFileWriter& chunks, uint32_t rows, uint32_t cols,
                                   uint64_t first_pulse, int column_base)
    : impl_(std::make_unique<Impl>()) {
    impl_->make_columns(rows, cols, first_pulse, true, nullptr, column_base,
                        [&chunks, column_base](int k) { return chunks.output(column_base + k); });
}

PulseTableWriter::PulseTableWriter() = default;
PulseTableWriter::~PulseTableWriter() = default;
PulseTableWriter::PulseTableWriter(PulseTableWriter&&) noexcept = default;
PulseTableWriter& PulseTableWriter::operator=(PulseTableWriter&&) noexcept = default;

void PulseTableWriter::append(const PulseRecord& r, std::span<const float> background) {
    Impl& m = *impl_;
    m.background->append(background);
    m.emission->push_back(r.emission_time_s);
    m.gate_start->push_back(r.gate_start_s);
    m.task->push_back(r.task);
    m.total->push_back(r.total_counts);
    m.span_start->push_back(r.span_start);
    m.span_count->push_back(r.span_count);
    put3(*m.plat_pos, r.platform_position_enu);
    put4(*m.plat_q, r.q_enu_from_body);
    put3(*m.mount, r.mount_angles_rad);
    put3(*m.src_pos, r.source_position_enu);
    put4(*m.src_q, r.q_enu_from_src);
    put3(*m.rx_pos, r.receiver_position_enu);
    put4(*m.rx_q, r.q_enu_from_rx);
    put3(*m.rep_pos, r.reported_position_enu);
    put4(*m.rep_q, r.reported_q_enu_from_body);
    m.line->push_back(r.flight_line);
}

void PulseTableWriter::finish() {
    Impl& m = *impl_;
    m.background->finish();
    m.emission->finish(), m.gate_start->finish(), m.task->finish(), m.total->finish();
    m.span_start->finish(), m.span_count->finish();
    m.plat_pos->finish(), m.plat_q->finish(), m.mount->finish(), m.src_pos->finish();
    m.src_q->finish(), m.rx_pos->finish(), m.rx_q->finish(), m.rep_pos->finish(), m.rep_q->finish();
    m.line->finish();
    m.tasks.wait();
}

void write_common_attributes(h5::Location& f, const CubeHeader& h) {
    f.write_attr("rows", int64_t(h.rows));
    f.write_attr("cols", int64_t(h.cols));
    f.write_attr("n_bins", int64_t(h.n_bins));
    f.write_attr("n_pulses", int64_t(0));
    f.write_attr("gate_start_s", h.gate_start_s);
    f.write_attr("gate_stop_s", h.gate_stop_s);
    f.write_attr("gate_delta_s", h.gate_delta_s);
    f.write_attr("wavelength_m", h.wavelength_m);
    f.write_attr("pulse_shape", h.pulse_shape);
    f.write_attr("pulse_fwhm_s", h.pulse_fwhm_s);
    f.write_attr("pulse_sigma_s", h.pulse_sigma_s);
    if (!h.pulse_cdf_t_s.empty()) {
        f.write_attr("pulse_cdf_t_s", h.pulse_cdf_t_s);
        f.write_attr("pulse_cdf", h.pulse_cdf);
    }
    f.write_attr("beam_profile", h.beam_profile);
    f.write_attr("divergence_rad", h.divergence_rad);
    f.write_attr("pulse_energy_j", h.pulse_energy_j);
    f.write_attr("photons_per_pulse_emitted", h.photons_per_pulse_emitted);
    f.write_attr("photons_per_pulse_modeled", int64_t(h.photons_per_pulse_modeled));
    f.write_attr("ifov_x_rad", h.ifov_x_rad);
    f.write_attr("ifov_y_rad", h.ifov_y_rad);
    f.write_attr("receiver_aperture_diameter_m", h.aperture_diameter_m);
    f.write_attr("optics_transmission", h.optics_transmission);
    f.write_attr("origin_lat_deg", h.origin_lat_deg);
    f.write_attr("origin_lon_deg", h.origin_lon_deg);
    f.write_attr("origin_h_m", h.origin_h_m);
    f.write_attr("crs_wkt", h.crs_wkt);
    f.write_attr("gate_mode", h.gate_mode);
    f.write_attr("motion", h.motion);
    f.write_attr("mount", h.mount);
    auto v3 = [](const glm::dvec3& v) { return std::vector<double>{v.x, v.y, v.z}; };
    auto v4 = [](const glm::dquat& q) { return std::vector<double>{q.w, q.x, q.y, q.z}; };
    f.write_attr("lever_arm_body_m", v3(h.lever_arm_body_m));
    f.write_attr("q_body_from_boresight", v4(h.q_body_from_boresight));
    f.write_attr("source_position_instr_m", v3(h.source_position_instr_m));
    f.write_attr("q_instr_from_src", v4(h.q_instr_from_src));
    f.write_attr("receiver_position_instr_m", v3(h.receiver_position_instr_m));
    f.write_attr("q_instr_from_rx", v4(h.q_instr_from_rx));
    f.write_attr("seed", int64_t(h.seed));
    f.write_attr("config_json", h.config_json);
    f.write_attr("software_version", h.software_version);
}

CubeHeader read_common_attributes(const h5::Location& f) {
    CubeHeader h;
    h.format_version = f.attr_int("format_version");
    h.rows = uint32_t(f.attr_int("rows"));
    h.cols = uint32_t(f.attr_int("cols"));
    h.n_bins = uint32_t(f.attr_int("n_bins"));
    h.n_pulses = uint64_t(f.attr_int("n_pulses"));
    h.gate_start_s = f.attr_double("gate_start_s");
    h.gate_stop_s = f.attr_double("gate_stop_s");
    h.gate_delta_s = f.attr_double("gate_delta_s");
    // The shape and the gate every reader relies on: out of range is a damaged file.
    auto check = [&](const char* name, double v, double lo, double hi) {
        if (!(v >= lo && v <= hi))
            throw InputError(
                f.file_name(),
                fmt::format("attribute {} = {}: must be in [{:g}, {:g}]", name, v, lo, hi));
    };
    check("rows", double(f.attr_int("rows")), 1, 65536);
    check("cols", double(f.attr_int("cols")), 1, 65536);
    check("n_bins", double(f.attr_int("n_bins")), 1, 1e9);
    check("n_pulses", double(f.attr_int("n_pulses")), 0, 1e15);
    check("gate_delta_s", h.gate_delta_s, 1e-15, 1.0);
    check("gate_start_s", h.gate_start_s, -1.0, 1.0);
    check("gate_stop_s", h.gate_stop_s, h.gate_start_s, 10.0);
    h.wavelength_m = f.attr_double("wavelength_m");
    h.pulse_shape = f.attr_string("pulse_shape");
    h.pulse_fwhm_s = f.attr_double("pulse_fwhm_s");
    h.pulse_sigma_s = f.attr_double("pulse_sigma_s");
    if (f.has_attr("pulse_cdf_t_s")) {
        h.pulse_cdf_t_s = f.attr_doubles("pulse_cdf_t_s");
        h.pulse_cdf = f.attr_doubles("pulse_cdf");
        bool ok = h.pulse_cdf_t_s.size() >= 2 && h.pulse_cdf.size() == h.pulse_cdf_t_s.size();
        for (size_t i = 1; ok && i < h.pulse_cdf_t_s.size(); ++i)
            ok =
                h.pulse_cdf_t_s[i] > h.pulse_cdf_t_s[i - 1] && h.pulse_cdf[i] >= h.pulse_cdf[i - 1];
        ok = ok && h.pulse_cdf.front() == 0.0 && h.pulse_cdf.back() == 1.0;
        if (!ok)
            throw InputError(f.file_name(),
                             "attributes pulse_cdf_t_s and pulse_cdf must be equally long (>= 2), "
                             "with increasing "
                             "times and a cdf rising from 0 to 1");
    }
    h.beam_profile = f.attr_string("beam_profile");
    h.divergence_rad = f.attr_double("divergence_rad");
    h.pulse_energy_j = f.attr_double("pulse_energy_j");
    h.photons_per_pulse_emitted = f.attr_double("photons_per_pulse_emitted");
    h.photons_per_pulse_modeled = uint64_t(f.attr_int("photons_per_pulse_modeled"));
    h.ifov_x_rad = f.attr_double("ifov_x_rad");
    h.ifov_y_rad = f.attr_double("ifov_y_rad");
    h.aperture_diameter_m = f.attr_double("receiver_aperture_diameter_m");
    h.optics_transmission = f.attr_double("optics_transmission");
    h.origin_lat_deg = f.attr_double("origin_lat_deg");
    h.origin_lon_deg = f.attr_double("origin_lon_deg");
    h.origin_h_m = f.attr_double("origin_h_m");
    h.crs_wkt = f.attr_string("crs_wkt");
    h.gate_mode = f.attr_string("gate_mode");
    h.motion = f.attr_string("motion");
    h.mount = f.attr_string("mount");
    auto v3 = [&](const char* n) {
        const auto v = f.attr_doubles(n);
        if (v.size() != 3)
            throw InputError(f.file_name(), std::string("attribute ") + n + " must hold 3 numbers");
        for (double x : v)
            if (!std::isfinite(x))
                throw InputError(
                    f.file_name(),
                    fmt::format("attribute {} = [{}, {}, {}] is not finite", n, v[0], v[1], v[2]));
        return glm::dvec3(v[0], v[1], v[2]);
    };
    // The mounting rotations: unit quaternions, as the per-pulse ones (check_pulse_geometry).
    auto v4 = [&](const char* n) {
        const auto v = f.attr_doubles(n);
        if (v.size() != 4)
            throw InputError(f.file_name(), std::string("attribute ") + n + " must hold 4 numbers");
        const glm::dquat q = quat_at(v, 0);
        if (const double norm = quat_norm(q); !unit_norm(norm))
            throw InputError(f.file_name(),
                             fmt::format("attribute {} = [{}, {}, {}, {}] has norm {} (a rotation "
                                         "quaternion has norm 1)",
                                         n, v[0], v[1], v[2], v[3], norm));
        return q;
    };
    h.lever_arm_body_m = v3("lever_arm_body_m");
    h.q_body_from_boresight = v4("q_body_from_boresight");
    h.source_position_instr_m = v3("source_position_instr_m");
    h.q_instr_from_src = v4("q_instr_from_src");
    h.receiver_position_instr_m = v3("receiver_position_instr_m");
    h.q_instr_from_rx = v4("q_instr_from_rx");
    h.seed = uint64_t(f.attr_int("seed"));
    h.config_json = f.attr_string("config_json");
    h.software_version = f.attr_string("software_version");

    return h;
}

// Pulses are read in blocks of consecutive pulses: an HDF5 read call costs microseconds of its
// own, which per pulse and dataset (seven a pulse) dominated the detect stage.
constexpr uint64_t kBlockPulses = 4096;
constexpr uint64_t kRecordBlock = 4096;  // records per block of a streamed pulse table
constexpr uint64_t kBlockSpans = uint64_t(1) << 18;
constexpr uint64_t kBlockValues = uint64_t(1) << 22;
constexpr uint64_t kBlockBackground = uint64_t(1) << 22;

struct CubeReader::Impl {
    h5::File file;
    // Open for the reader's life: HDF5 keeps their decompressed chunks between pulses.
    h5::RowReader row, col, first_bin, length, offset, values;
    bool values_open = false;  // opened on the first read_pulse (read_pulse is const)
    h5::RowReader background;
    bool background_open = false;
    // The block of pulses [block_first, block_end): their spans from span block_span0 on, their
    // values from value block_value0 on.
    uint64_t block_first = 0, block_end = 0, block_span0 = 0, block_value0 = 0;
    std::vector<uint32_t> b_row, b_col, b_first_bin, b_length;
    std::vector<uint64_t> b_offset;
    std::vector<float> b_values;
    uint64_t bg_first = 0, bg_end = 0;
    std::vector<float> b_background;
};

CubeReader::CubeReader(const std::filesystem::path& path, PulseTable table)
    : impl_(std::make_unique<Impl>(Impl{h5::File::open(path)})),
      table_(table),
      path_(path.string()) {
    h5::File& f = impl_->file;
    if (!f.has_attr("format") || f.attr_string("format") != kCubeFormat)
        throw InputError(path_, "not a photongate cube (attribute format != \"photongate-cube\")");
    header_ = read_common_attributes(f);
    CubeHeader& h = header_;
    h.format_version = f.attr_int("format_version");
    if (h.format_version != kCubeFormatVersion)
        throw InputError(
            path_, fmt::format("cube format_version {} is not supported (this build reads {})",
                               h.format_version, kCubeFormatVersion));
    if (!f.has_attr("complete") || f.attr_int("complete") != 1)
        throw InputError(path_, "the cube is incomplete (its simulation did not finish)");
    const uint64_t n = h.n_pulses;
    auto check_len = [&](const std::string& name, uint64_t expect) {
        const auto d = f.dims(name);
        if (d.empty() || d[0] != expect)
            throw InputError(path_, fmt::format("{} has {} rows, expected {}", name,
                                                d.empty() ? 0 : d[0], expect));
    };
    n_pulses_ = n;
    check_pulse_table(f, n);
    const uint64_t n_spans = f.dims("cube/span_row").at(0);
    for (const char* name : {"cube/span_pulse", "cube/span_col", "cube/span_first_bin",
                             "cube/span_length", "cube/span_offset"})
        check_len(name, n_spans);
    // The block reads size their buffers by rows: every span column and the values are 1-D, and
    // the background rates one rows × cols image a pulse.
    for (const char* name :
         {"cube/span_row", "cube/span_pulse", "cube/span_col", "cube/span_first_bin",
          "cube/span_length", "cube/span_offset", "cube/values"})
        if (f.dims(name).size() != 1)
            throw InputError(
                path_, fmt::format("{} has {} dimensions, expected 1", name, f.dims(name).size()));
    const auto bg = f.dims("pulses/background_rate_hz");
    if (bg.size() != 3 || bg[1] != h.rows || bg[2] != h.cols)
        throw InputError(path_, fmt::format("pulses/background_rate_hz is not one rows × cols "
                                            "({} × {}) image a pulse",
                                            h.rows, h.cols));
    auto check_spans = [&](const std::vector<PulseRecord>& rows) {
        for (const PulseRecord& r : rows)
            if (r.span_count > n_spans || r.span_start > n_spans - r.span_count)  // no overflow
                throw InputError(
                    path_,
                    fmt::format("pulse {}: spans [{}, {}) beyond the {} spans stored", r.index,
                                r.span_start, r.span_start + r.span_count, n_spans));
    };
    if (table_ == PulseTable::kInMemory) {
        pulses_ = read_pulse_rows(f, 0, n);
        check_spans(pulses_);
    } else {  // checked block by block, kept one block at a time
        for (uint64_t first = 0; first < n; first += kRecordBlock) {
            pulses_ = read_pulse_rows(f, first, std::min(kRecordBlock, n - first));
            check_spans(pulses_);
            records_first_ = first;
        }
    }
    const auto los = f.read<double>("focal_plane/los_rx");
    if (los.size() != size_t(h.rows) * h.cols * 3)
        throw InputError(path_, "focal_plane/los_rx does not match rows × cols");
    los_rx_.resize(size_t(h.rows) * h.cols);
    for (size_t i = 0; i < los_rx_.size(); ++i)
        los_rx_[i] = vec3_at(los, i), check_line_of_sight(path_, i, los_rx_[i]);
}

const std::vector<PulseRecord>& CubeReader::pulses() const {
    PG_CHECK(table_ == PulseTable::kInMemory);
    return pulses_;
}

const PulseRecord& CubeReader::record(uint64_t pulse) const {
    if (pulse >= n_pulses_)
        throw InputError(path_, fmt::format("no pulse {} (the cube has {})", pulse, n_pulses_));
    if (table_ == PulseTable::kStreamed &&
        (pulse < records_first_ || pulse >= records_first_ + pulses_.size())) {
        std::vector<PulseRecord> block =
            read_pulse_rows(impl_->file, pulse, std::min(kRecordBlock, n_pulses_ - pulse));
        pulses_ = std::move(block), records_first_ = pulse;  // both only once the read succeeded
    }
    return pulses_[pulse - (table_ == PulseTable::kStreamed ? records_first_ : 0)];
}

CubeReader::~CubeReader() = default;
CubeReader::CubeReader(CubeReader&&) noexcept = default;

std::vector<float> CubeReader::background_rate_hz(uint64_t pulse) const {
    const size_t n_px = size_t(header_.rows) * header_.cols;
    Impl& m = *impl_;
    if (!m.background_open) {
        m.background = h5::RowReader(m.file, "pulses/background_rate_hz");
        m.background_open = true;
    }
    if (pulse < m.bg_first || pulse >= m.bg_end) {
        if (pulse >= n_pulses_)
            throw InputError(path_, fmt::format("no pulse {} (the cube has {})", pulse, n_pulses_));
        const uint64_t count = std::min<uint64_t>(
            {kBlockPulses, std::max<uint64_t>(1, kBlockBackground / std::max<size_t>(1, n_px)),
             n_pulses_ - pulse});
        m.b_background.resize(count * n_px);
        m.background.read(pulse, count, m.b_background.data());
        m.bg_first = pulse, m.bg_end = pulse + count;
    }
    const float* row = m.b_background.data() + (pulse - m.bg_first) * n_px;
    // A rate is finite and not negative; anything else is a damaged or foreign file (a NaN rate
    // would silently empty the pulse's detections).
    for (size_t i = 0; i < n_px; ++i)
        if (!(row[i] >= 0.0f) || !std::isfinite(row[i]))
            throw InputError(path_, fmt::format("pulse {}: pulses/background_rate_hz of pixel {} "
                                                "is {} (a photon rate is finite and >= 0)",
                                                pulse, i, row[i]));
    return std::vector<float>(row, row + n_px);
}

void CubeReader::load_block(uint64_t pulse) const {
    Impl& m = *impl_;
    // Consecutive pulses whose spans follow each other, up to the block's limits.
    const uint64_t s0 = record(pulse).span_start;
    uint64_t end = pulse + 1, s1 = s0 + record(pulse).span_count;
    while (end < n_pulses_ && end - pulse < kBlockPulses && record(end).span_start == s1 &&
           s1 + record(end).span_count - s0 <= kBlockSpans)
        s1 += record(end++).span_count;
    const uint64_t n = s1 - s0;
    m.b_row.resize(n), m.b_col.resize(n), m.b_first_bin.resize(n), m.b_length.resize(n),
        m.b_offset.resize(n);
    m.row.read(s0, n, m.b_row.data());
    m.col.read(s0, n, m.b_col.data());
    m.first_bin.read(s0, n, m.b_first_bin.data());
    m.length.read(s0, n, m.b_length.data());
    m.offset.read(s0, n, m.b_offset.data());
    // The values of the pulses that fit (at least the first pulse's).
    uint64_t v0 = n ? m.b_offset[0] : 0, v1 = v0;
    uint64_t last = pulse, spans = 0;
    for (; last < end; ++last) {
        const uint64_t c = record(last).span_count;
        uint64_t hi = v1;
        for (uint64_t i = spans; i < spans + c; ++i) {
            // Checked before the values are sized by them: a damaged offset or length must be
            // an error, not a multi-gigabyte buffer.
            if (m.b_length[i] > header_.n_bins || m.b_length[i] > m.values.rows() ||
                m.b_offset[i] > m.values.rows() - m.b_length[i])
                throw InputError(
                    path_,
                    fmt::format("pulse {}: span {} (offset {}, length {}) reaches beyond the "
                                "{} values stored or the {} bins of the gate",
                                last, s0 + i, m.b_offset[i], m.b_length[i], m.values.rows(),
                                header_.n_bins));
            hi = std::max(hi, m.b_offset[i] + m.b_length[i]);
        }
        if (last > pulse && hi - v0 > kBlockValues) break;
        v1 = hi, spans += c;
    }
    m.b_values.resize(v1 - v0);
    if (v1 > v0) m.values.read(v0, v1 - v0, m.b_values.data());
    m.block_first = pulse, m.block_end = last, m.block_span0 = s0, m.block_value0 = v0;
}

void CubeReader::read_pulse(uint64_t pulse, PulseSpans& out) const {
    const PulseRecord r = record(pulse);  // a copy: load_block may move a streamed table on
    Impl& m = *impl_;
    const uint64_t n = r.span_count;
    out.row.resize(n), out.col.resize(n), out.first_bin.resize(n), out.length.resize(n),
        out.offset.resize(n);
    out.values.clear();
    if (n == 0) return;
    if (!m.values_open) {
        const h5::File& f = m.file;
        m.row = h5::RowReader(f, "cube/span_row");
        m.col = h5::RowReader(f, "cube/span_col");
        m.first_bin = h5::RowReader(f, "cube/span_first_bin");
        m.length = h5::RowReader(f, "cube/span_length");
        m.offset = h5::RowReader(f, "cube/span_offset");
        m.values = h5::RowReader(f, "cube/values");
        m.values_open = true;
    }
    if (pulse < m.block_first || pulse >= m.block_end) load_block(pulse);
    const uint64_t k = r.span_start - m.block_span0;
    std::copy_n(m.b_row.begin() + long(k), n, out.row.begin());
    std::copy_n(m.b_col.begin() + long(k), n, out.col.begin());
    std::copy_n(m.b_first_bin.begin() + long(k), n, out.first_bin.begin());
    std::copy_n(m.b_length.begin() + long(k), n, out.length.begin());
    std::copy_n(m.b_offset.begin() + long(k), n, out.offset.begin());
    const uint64_t v0 = out.offset[0];
    uint64_t total = 0;
    for (uint64_t i = 0; i < n; ++i) {
        if (out.offset[i] != v0 + total || out.row[i] >= header_.rows ||
            out.col[i] >= header_.cols ||
            uint64_t(out.first_bin[i]) + out.length[i] > header_.n_bins)
            throw InputError(
                path_,
                fmt::format("pulse {}: span {} is inconsistent (pixel {},{} bins {}+{} offset {})",
                            pulse, r.span_start + i, out.row[i], out.col[i], out.first_bin[i],
                            out.length[i], out.offset[i]));
        out.offset[i] -= v0;
        total += out.length[i];
    }
    if (v0 < m.block_value0 || v0 + total > m.block_value0 + m.b_values.size())
        throw InputError(
            path_, fmt::format("pulse {}: its values [{}, {}) lie outside the spans' run", pulse,
                               v0, v0 + total));
    out.values.assign(m.b_values.begin() + long(v0 - m.block_value0),
                      m.b_values.begin() + long(v0 - m.block_value0 + total));
    // Expected counts are finite and not negative; anything else is a damaged or foreign file.
    for (size_t i = 0; i < out.values.size(); ++i)
        if (!(out.values[i] >= 0.0f) || !std::isfinite(out.values[i]))
            throw InputError(
                path_,
                fmt::format(
                    "pulse {}: value {} of its spans is {} (expected counts are finite and >= 0)",
                    pulse, i, out.values[i]));
}

}  // namespace photongate::sim
