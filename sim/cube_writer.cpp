#include "sim/cube_writer.h"

#include <fmt/format.h>

#include "sim/core/error.h"
#include "sim/core/h5.h"

namespace photongate::sim {

struct CubeWriter::Impl {
    h5::File file;
    h5::Location cube_group, pulse_group;
    h5::AppendableDataset span_pulse, span_row, span_col, span_first, span_len, span_off, values;
    h5::AppendableDataset emission, gate_start, task, background, plat_pos, plat_q, mount, src_pos, src_q, rx_pos,
        rx_q, total, span_start, span_count, rep_pos, rep_q, line;
    // Buffered rows, flushed every few thousand pulses or million values.
    std::vector<uint32_t> b_pulse, b_row, b_col, b_first, b_len;
    std::vector<uint64_t> b_off;
    std::vector<float> b_values, b_background;
    std::vector<double> b_emission, b_gate, b_total, b_pp, b_pq, b_ma, b_sp, b_sq, b_rp, b_rq, b_rep_p, b_rep_q;
    std::vector<int32_t> b_line;
    std::vector<uint32_t> b_task;
    std::vector<uint64_t> b_ss, b_sc;
};

namespace {
void push3(std::vector<double>& v, const glm::dvec3& x) { v.insert(v.end(), {x.x, x.y, x.z}); }
void push4(std::vector<double>& v, const glm::dquat& q) { v.insert(v.end(), {q.w, q.x, q.y, q.z}); }
}  // namespace

CubeWriter::CubeWriter(const std::filesystem::path& path, const CubeHeader& h, const std::vector<glm::dvec3>& los_rx)
    : final_path_(path), partial_path_(path.string() + ".partial"), header_(h) {
    std::error_code ec;
    if (path.has_parent_path() && !std::filesystem::is_directory(path.parent_path(), ec))
        throw InputError(path.string(), "output directory does not exist");
    impl_ = std::make_unique<Impl>(Impl{h5::File::create(partial_path_), {}, {}});
    auto& f = impl_->file;
    f.write_attr("format", std::string(kCubeFormat));
    f.write_attr("format_version", kCubeFormatVersion);
    f.write_attr("complete", int64_t(0));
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

    h5::Location fp = f.create_group("focal_plane");
    std::vector<double> los;
    for (const auto& d : los_rx) push3(los, d);
    fp.write<double>("los_rx", los, {h.rows, h.cols, 3});

    impl_->cube_group = f.create_group("cube");
    impl_->pulse_group = f.create_group("pulses");
    auto& c = impl_->cube_group;
    auto& p = impl_->pulse_group;
    impl_->span_pulse = c.create_appendable<uint32_t>("span_pulse", {}, 16384);
    impl_->span_row = c.create_appendable<uint32_t>("span_row", {}, 16384);
    impl_->span_col = c.create_appendable<uint32_t>("span_col", {}, 16384);
    impl_->span_first = c.create_appendable<uint32_t>("span_first_bin", {}, 16384);
    impl_->span_len = c.create_appendable<uint32_t>("span_length", {}, 16384);
    impl_->span_off = c.create_appendable<uint64_t>("span_offset", {}, 16384);
    impl_->values = c.create_appendable<float>("values", {}, 65536);
    impl_->emission = p.create_appendable<double>("emission_time_s", {}, 4096);
    impl_->gate_start = p.create_appendable<double>("gate_start_s", {}, 4096);
    impl_->task = p.create_appendable<uint32_t>("task", {}, 4096);
    impl_->total = p.create_appendable<double>("total_counts", {}, 4096);
    impl_->span_start = p.create_appendable<uint64_t>("span_start", {}, 4096);
    impl_->span_count = p.create_appendable<uint64_t>("span_count", {}, 4096);
    impl_->plat_pos = p.create_appendable<double>("platform_position_enu_m", {3}, 1024);
    impl_->plat_q = p.create_appendable<double>("platform_q_enu_from_body", {4}, 1024);
    impl_->mount = p.create_appendable<double>("mount_angles_rad", {3}, 1024);
    impl_->src_pos = p.create_appendable<double>("source_position_enu_m", {3}, 1024);
    impl_->src_q = p.create_appendable<double>("source_q_enu_from_src", {4}, 1024);
    impl_->rx_pos = p.create_appendable<double>("receiver_position_enu_m", {3}, 1024);
    impl_->rx_q = p.create_appendable<double>("receiver_q_enu_from_rx", {4}, 1024);
    impl_->rep_pos = p.create_appendable<double>("reported_platform_position_enu_m", {3}, 1024);
    impl_->rep_q = p.create_appendable<double>("reported_platform_q_enu_from_body", {4}, 1024);
    impl_->line = p.create_appendable<int32_t>("flight_line", {}, 4096);
    const uint64_t chunk_pulses = std::max<uint64_t>(1, 65536 / (uint64_t(h.rows) * h.cols));
    impl_->background = p.create_appendable<float>("background_rate_hz", {h.rows, h.cols}, chunk_pulses);
}

CubeWriter::~CubeWriter() {
    if (finished_) return;
    impl_.reset();  // closes the file
    std::error_code ec;
    std::filesystem::remove(partial_path_, ec);
}

void CubeWriter::write_pulse(PulseRecord r, const SpanBuffer& s, std::span<const float> background) {
    if (r.index != pulses_) throw Error(fmt::format("internal error: cube pulse {} written as {}", r.index, pulses_));
    Impl& m = *impl_;
    const size_t n = s.row.size();
    r.span_start = spans_;
    r.span_count = n;
    for (size_t i = 0; i < n; ++i) {
        m.b_pulse.push_back(uint32_t(r.index));
        m.b_off.push_back(values_);
        values_ += s.length[i];
    }
    m.b_row.insert(m.b_row.end(), s.row.begin(), s.row.end());
    m.b_col.insert(m.b_col.end(), s.col.begin(), s.col.end());
    m.b_first.insert(m.b_first.end(), s.first_bin.begin(), s.first_bin.end());
    m.b_len.insert(m.b_len.end(), s.length.begin(), s.length.end());
    m.b_values.insert(m.b_values.end(), s.values.begin(), s.values.end());
    m.b_background.insert(m.b_background.end(), background.begin(), background.end());
    m.b_emission.push_back(r.emission_time_s);
    m.b_gate.push_back(r.gate_start_s);
    m.b_task.push_back(r.task);
    m.b_total.push_back(s.total_counts);
    m.b_ss.push_back(r.span_start);
    m.b_sc.push_back(r.span_count);
    push3(m.b_pp, r.platform_position_enu);
    push4(m.b_pq, r.q_enu_from_body);
    push3(m.b_ma, r.mount_angles_rad);
    push3(m.b_sp, r.source_position_enu);
    push4(m.b_sq, r.q_enu_from_src);
    push3(m.b_rp, r.receiver_position_enu);
    push4(m.b_rq, r.q_enu_from_rx);
    push3(m.b_rep_p, r.reported_position_enu);
    push4(m.b_rep_q, r.reported_q_enu_from_body);
    m.b_line.push_back(r.flight_line);
    spans_ += n;
    ++pulses_;
    if (m.b_values.size() > (1u << 20) || m.b_emission.size() >= 4096 || m.b_background.size() > (1u << 22)) flush_buffers();
}

void CubeWriter::flush_buffers() {
    Impl& m = *impl_;
    auto put = [](h5::AppendableDataset& d, auto& v) {
        d.append(std::span<const typename std::decay_t<decltype(v)>::value_type>(v));
        v.clear();
    };
    put(m.span_pulse, m.b_pulse), put(m.span_row, m.b_row), put(m.span_col, m.b_col);
    put(m.span_first, m.b_first), put(m.span_len, m.b_len), put(m.span_off, m.b_off);
    put(m.values, m.b_values), put(m.background, m.b_background);
    put(m.emission, m.b_emission), put(m.gate_start, m.b_gate), put(m.task, m.b_task), put(m.total, m.b_total);
    put(m.span_start, m.b_ss), put(m.span_count, m.b_sc);
    put(m.plat_pos, m.b_pp), put(m.plat_q, m.b_pq), put(m.mount, m.b_ma), put(m.src_pos, m.b_sp);
    put(m.src_q, m.b_sq), put(m.rx_pos, m.b_rp), put(m.rx_q, m.b_rq);
    put(m.rep_pos, m.b_rep_p), put(m.rep_q, m.b_rep_q), put(m.line, m.b_line);
}

void CubeWriter::finish() {
    flush_buffers();
    impl_->file.write_attr("n_pulses", int64_t(pulses_));
    impl_->file.write_attr("complete", int64_t(1));
    impl_->file.flush();
    impl_.reset();  // closes every handle, then the file
    std::error_code ec;
    std::filesystem::rename(partial_path_, final_path_, ec);
    if (ec) throw InputError(final_path_.string(), "cannot rename the finished cube into place: " + ec.message());
    finished_ = true;
}

}  // namespace photongate::sim
