#include "sim/cube_writer.h"

#include <fmt/format.h>

#include "sim/core/error.h"
#include "sim/core/h5.h"

namespace photongate::sim {

struct CubeWriter::Impl {
    h5::File file;
    h5::AppendableDataset span_pulse, span_row, span_col, span_first, span_len, span_off, values;
    PulseTableWriter pulses;
    // Buffered rows, flushed every few thousand pulses or million values.
    std::vector<uint32_t> b_pulse, b_row, b_col, b_first, b_len;
    std::vector<uint64_t> b_off;
    std::vector<float> b_values;
    size_t buffered_pulses = 0;
};

CubeWriter::CubeWriter(const std::filesystem::path& path, const CubeHeader& h, const std::vector<glm::dvec3>& los_rx)
    : final_path_(path), partial_path_(path.string() + ".partial"), header_(h) {
    std::error_code ec;
    if (path.has_parent_path() && !std::filesystem::is_directory(path.parent_path(), ec))
        throw InputError(path.string(), "output directory does not exist");
    impl_ = std::make_unique<Impl>();
    impl_->file = h5::File::create(partial_path_);
    auto& f = impl_->file;
    f.write_attr("format", std::string(kCubeFormat));
    f.write_attr("format_version", kCubeFormatVersion);
    f.write_attr("complete", int64_t(0));
    write_common_attributes(f, h);

    h5::Location fp = f.create_group("focal_plane");
    std::vector<double> los;
    for (const auto& d : los_rx) los.insert(los.end(), {d.x, d.y, d.z});
    fp.write<double>("los_rx", los, {h.rows, h.cols, 3});

    h5::Location c = f.create_group("cube");
    impl_->span_pulse = c.create_appendable<uint32_t>("span_pulse", {}, 16384);
    impl_->span_row = c.create_appendable<uint32_t>("span_row", {}, 16384);
    impl_->span_col = c.create_appendable<uint32_t>("span_col", {}, 16384);
    impl_->span_first = c.create_appendable<uint32_t>("span_first_bin", {}, 16384);
    impl_->span_len = c.create_appendable<uint32_t>("span_length", {}, 16384);
    impl_->span_off = c.create_appendable<uint64_t>("span_offset", {}, 16384);
    impl_->values = c.create_appendable<float>("values", {}, 65536);
    impl_->pulses = PulseTableWriter(f.create_group("pulses"), h.rows, h.cols);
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
    r.total_counts = s.total_counts;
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
    m.pulses.append(r, background);
    spans_ += n;
    ++pulses_;
    if (++m.buffered_pulses >= 4096 || m.b_values.size() > (1u << 20) || m.pulses.buffered() > (1u << 16))
        flush_buffers();
}

void CubeWriter::flush_buffers() {
    Impl& m = *impl_;
    auto put = [](h5::AppendableDataset& d, auto& v) {
        d.append(std::span<const typename std::decay_t<decltype(v)>::value_type>(v));
        v.clear();
    };
    put(m.span_pulse, m.b_pulse), put(m.span_row, m.b_row), put(m.span_col, m.b_col);
    put(m.span_first, m.b_first), put(m.span_len, m.b_len), put(m.span_off, m.b_off);
    put(m.values, m.b_values);
    m.pulses.flush();
    m.buffered_pulses = 0;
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
