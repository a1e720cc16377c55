#include "sim/cube_writer.h"

#include <fmt/format.h>
#include <oneapi/tbb/task_group.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <deque>
#include <exception>
#include <functional>
#include <thread>

#include "sim/chunked_column.h"
#include "sim/core/error.h"
#include "sim/core/h5.h"
#include "sim/pulse_spool.h"

namespace photongate::sim {
namespace {

// The cube's chunked columns, in this order (the column ids of PrecompressedChunks), with
// their chunk sizes in rows.
enum Column {
    kSpanPulse,
    kSpanRow,
    kSpanCol,
    kSpanFirstBin,
    kSpanLength,
    kSpanOffset,
    kValues,
    kColumns
};
constexpr const char* kColumnNames[kColumns] = {
    "span_pulse", "span_row", "span_col", "span_first_bin", "span_length", "span_offset", "values"};
constexpr uint64_t kSpanChunkRows = 16384, kValueChunkRows = 65536;

// The span and value columns of a cube, filled pulse by pulse exactly as the cube holds them.
struct CubeColumns {
    ChunkedColumn<uint32_t> pulse, row, col, first_bin, length;
    ChunkedColumn<uint64_t> offset;
    ChunkedColumn<float> values;
    uint64_t next_value;                  // the cube's value offset of the next span
    std::vector<uint32_t> pulse_of_span;  // scratch of add()
    std::vector<uint64_t> offset_of_span;

    // out(column) gives each column's output; first rows are the spans and values before.
    CubeColumns(const std::function<ChunkOutput(int)>& out, uint64_t spans_before,
                uint64_t values_before, bool whole_chunks_only, const PrecompressedChunks* pre,
                tbb::task_group* t)
        : pulse(opt(kSpanPulse, spans_before, whole_chunks_only, pre), out(kSpanPulse), t),
          row(opt(kSpanRow, spans_before, whole_chunks_only, pre), out(kSpanRow), t),
          col(opt(kSpanCol, spans_before, whole_chunks_only, pre), out(kSpanCol), t),
          first_bin(opt(kSpanFirstBin, spans_before, whole_chunks_only, pre), out(kSpanFirstBin),
                    t),
          length(opt(kSpanLength, spans_before, whole_chunks_only, pre), out(kSpanLength), t),
          offset(opt(kSpanOffset, spans_before, whole_chunks_only, pre), out(kSpanOffset), t),
          values(opt(kValues, values_before, whole_chunks_only, pre), out(kValues), t),
          next_value(values_before) {}

    static ChunkedColumnOptions opt(int column, uint64_t first_row, bool whole,
                                    const PrecompressedChunks* pre) {
        return {column, column == kValues ? kValueChunkRows : kSpanChunkRows, 1, first_row, whole,
                pre};
    }

    void add(uint64_t pulse_index, const SpanBuffer& s) {
        // The two derived columns of the pulse's spans, appended once like the others.
        pulse_of_span.assign(s.row.size(), uint32_t(pulse_index));
        offset_of_span.resize(s.row.size());
        for (size_t i = 0; i < s.row.size(); ++i)
            offset_of_span[i] = next_value, next_value += s.length[i];
        pulse.append(pulse_of_span), offset.append(offset_of_span);
        row.append(s.row), col.append(s.col), first_bin.append(s.first_bin),
            length.append(s.length);
        values.append(s.values);
    }
    void finish() {
        pulse.finish(), row.finish(), col.finish(), first_bin.finish(), length.finish(),
            offset.finish();
        values.finish();
    }
    uint64_t reused() const {
        return pulse.reused() + row.reused() + col.reused() + first_bin.reused() + length.reused() +
               offset.reused() + values.reused();
    }
    uint64_t compressed() const {
        return pulse.compressed() + row.compressed() + col.compressed() + first_bin.compressed() +
               length.compressed() + offset.compressed() + values.compressed();
    }
};

}  // namespace

uint64_t compress_spool_chunks(const std::filesystem::path& spool, const CubeHeader& header,
                               uint64_t spans_before, uint64_t values_before,
                               const std::filesystem::path& chunks) {
    ChunkFileWriter file(chunks);
    tbb::task_group tasks;
    try {
        CubeColumns cols([&file](int c) { return file.output(c); }, spans_before, values_before,
                         true, nullptr, &tasks);
        std::optional<PulseTableWriter> table;
        SpoolReader in(spool);
        PulseOutput o;
        uint64_t spans = spans_before;
        while (in.next(o)) {
            if (!table) table.emplace(file, header.rows, header.cols, o.record.index, kColumns);
            // The record as the merging writer completes it.
            o.record.span_start = spans, o.record.span_count = o.spans.row.size(),
            o.record.total_counts = o.spans.total_counts;
            spans += o.spans.row.size();
            cols.add(o.record.index, o.spans);
            table->append(o.record, o.background_rate_hz);
        }
        cols.finish();
        if (table) table->finish();
    } catch (...) {
        tasks.wait();
        throw;
    }
    tasks.wait();
    file.finish();
    return file.records();
}

// ---- the writer ----

struct CubeWriter::Impl {
    tbb::task_group tasks;  // first member: destroyed last, after every column is done with it
    h5::File file;
    std::vector<h5::AppendableDataset> datasets;  // by Column
    std::optional<CubeColumns> columns;
    PulseTableWriter pulses;
    ~Impl() { tasks.wait(); }  // no worker may still hold a chunk of a column being destroyed
};

CubeWriter::CubeWriter(const std::filesystem::path& path, const CubeHeader& h,
                       const std::vector<glm::dvec3>& los_rx, const PrecompressedChunks* pre)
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
    auto& ds = impl_->datasets;
    for (int k = kSpanPulse; k <= kSpanLength; ++k)
        ds.push_back(c.create_appendable<uint32_t>(kColumnNames[k], {}, kSpanChunkRows));
    ds.push_back(c.create_appendable<uint64_t>(kColumnNames[kSpanOffset], {}, kSpanChunkRows));
    ds.push_back(c.create_appendable<float>(kColumnNames[kValues], {}, kValueChunkRows));
    auto out = [this](int column) -> ChunkOutput {
        return [this, column](uint64_t index, std::span<const uint8_t> bytes, uint64_t rows_after) {
            impl_->datasets[size_t(column)].write_compressed_chunk(index, bytes, rows_after);
        };
    };
    impl_->columns.emplace(out, 0, 0, false, pre, &impl_->tasks);
    impl_->pulses = PulseTableWriter(f.create_group("pulses"), h.rows, h.cols, pre, kColumns);
}

CubeWriter::~CubeWriter() {
    if (finished_) return;
    impl_.reset();  // closes the file
    std::error_code ec;
    std::filesystem::remove(partial_path_, ec);
}

void CubeWriter::write_pulse(PulseRecord r, const SpanBuffer& s,
                             std::span<const float> background) {
    if (r.index != pulses_)
        throw Error(fmt::format("internal error: cube pulse {} written as {}", r.index, pulses_));
    Impl& m = *impl_;
    r.span_start = spans_;
    r.span_count = s.row.size();
    r.total_counts = s.total_counts;
    m.columns->add(r.index, s);
    values_ = m.columns->next_value;
    m.pulses.append(r, background);
    spans_ += s.row.size();
    ++pulses_;
}

void CubeWriter::finish() {
    Impl& m = *impl_;
    m.columns->finish();
    chunks_reused_ = m.columns->reused(), chunks_compressed_ = m.columns->compressed();
    m.pulses.finish();
    m.tasks.wait();
    m.file.write_attr("n_pulses", int64_t(pulses_));
    m.file.write_attr("complete", int64_t(1));
    m.file.flush();
    impl_.reset();  // closes every handle, then the file
    std::error_code ec;
    std::filesystem::rename(partial_path_, final_path_, ec);
    if (ec)
        throw InputError(final_path_.string(),
                         "cannot rename the finished cube into place: " + ec.message());
    finished_ = true;
}

}  // namespace photongate::sim
