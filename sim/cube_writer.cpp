#include "sim/cube_writer.h"

#include <fmt/format.h>
#include <oneapi/tbb/task_group.h>

#include <atomic>
#include <deque>
#include <exception>
#include <thread>

#include "sim/core/error.h"
#include "sim/core/h5.h"

namespace photongate::sim {
namespace {

// One chunk of a column on its way to the file: filled by the writer, compressed by whichever
// thread claims it first (a worker, or the writer itself when it needs the chunk written),
// written by the writer in chunk order.
struct ChunkJob {
    std::vector<uint8_t> raw, compressed;
    size_t value_size = 0;
    uint64_t index = 0, rows_after = 0;
    std::atomic<int> state{0};  // 0 waiting, 1 compressing, 2 done
    std::exception_ptr error;

    void run_if_unclaimed() {
        int expected = 0;
        if (!state.compare_exchange_strong(expected, 1)) return;
        try {
            compressed = h5::compress_chunk(raw.data(), raw.size(), value_size);
        } catch (...) {
            error = std::current_exception();
        }
        raw = {};
        state.store(2, std::memory_order_release);
    }
};

// A 1-D column of the cube written chunk by chunk with direct chunk writes, its chunks
// compressed in parallel on the TBB workers. The bytes are what HDF5's own filters would
// write, and the same whatever thread compressed a chunk.
template <class T>
class ChunkedColumn {
public:
    ChunkedColumn() = default;
    ChunkedColumn(h5::AppendableDataset ds, tbb::task_group* tasks) : ds_(std::move(ds)), tasks_(tasks) {}

    template <class Range>
    void append(const Range& values) {
        pending_.insert(pending_.end(), values.begin(), values.end());
        const size_t c = ds_.chunk_rows();
        size_t taken = 0;
        while (pending_.size() - taken >= c) {
            submit(pending_.data() + taken, c);
            taken += c;
        }
        if (taken) pending_.erase(pending_.begin(), pending_.begin() + ptrdiff_t(taken));
        write_ready(false);
    }
    void push_back(T v) { append(std::span<const T>(&v, 1)); }

    // Submits the last, partial chunk and writes everything.
    void finish() {
        if (!pending_.empty()) submit(pending_.data(), pending_.size());
        pending_.clear();
        write_ready(true);
    }

    uint64_t rows() const { return rows_; }

private:
    void submit(const T* data, size_t n) {
        // Shared with the task: it may run after the writer has compressed and written the
        // chunk itself, and then finds it claimed.
        auto job = std::make_shared<ChunkJob>();
        const size_t c = ds_.chunk_rows();
        job->raw.assign(c * sizeof(T), 0);  // a short last chunk is zero-padded, as HDF5 pads it
        std::memcpy(job->raw.data(), data, n * sizeof(T));
        job->value_size = sizeof(T);
        job->index = next_index_++;
        rows_ += n;
        job->rows_after = rows_;
        jobs_.push_back(job);
        tasks_->run([job] { job->run_if_unclaimed(); });
    }

    // Writes the front chunks (compressing one here if no worker has claimed it) until at most
    // kInFlight are left, or none with `all`. Which chunks are written at which pulse depends
    // only on the data, never on which thread was quicker, so the file's bytes (the order of
    // its HDF5 calls) are the same for any thread count and any machine.
    void write_ready(bool all) {
        while (!jobs_.empty() && (all || jobs_.size() > kInFlight)) {
            ChunkJob& j = *jobs_.front();
            j.run_if_unclaimed();
            // A worker is compressing it: compress a later chunk meanwhile rather than idle.
            for (size_t k = 1; j.state.load(std::memory_order_acquire) != 2;) {
                if (k < jobs_.size()) jobs_[k++]->run_if_unclaimed();
                else std::this_thread::yield();
            }
            if (j.error) std::rethrow_exception(j.error);
            ds_.write_compressed_chunk(j.index, j.compressed, j.rows_after);
            jobs_.pop_front();
        }
    }

    static constexpr size_t kInFlight = 16;  // chunks per column being compressed (values: 4 MiB)

    h5::AppendableDataset ds_;
    tbb::task_group* tasks_ = nullptr;
    std::vector<T> pending_;
    std::deque<std::shared_ptr<ChunkJob>> jobs_;
    uint64_t next_index_ = 0, rows_ = 0;
};

}  // namespace

struct CubeWriter::Impl {
    tbb::task_group tasks;  // first member: destroyed last, after every column is done with it
    h5::File file;
    ChunkedColumn<uint32_t> span_pulse, span_row, span_col, span_first, span_len;
    ChunkedColumn<uint64_t> span_off;
    ChunkedColumn<float> values;
    PulseTableWriter pulses;
    ~Impl() { tasks.wait(); }  // no worker may still hold a chunk of a column being destroyed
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
    tbb::task_group* t = &impl_->tasks;
    impl_->span_pulse = {c.create_appendable<uint32_t>("span_pulse", {}, 16384), t};
    impl_->span_row = {c.create_appendable<uint32_t>("span_row", {}, 16384), t};
    impl_->span_col = {c.create_appendable<uint32_t>("span_col", {}, 16384), t};
    impl_->span_first = {c.create_appendable<uint32_t>("span_first_bin", {}, 16384), t};
    impl_->span_len = {c.create_appendable<uint32_t>("span_length", {}, 16384), t};
    impl_->span_off = {c.create_appendable<uint64_t>("span_offset", {}, 16384), t};
    impl_->values = {c.create_appendable<float>("values", {}, 65536), t};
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
        m.span_pulse.push_back(uint32_t(r.index));
        m.span_off.push_back(values_);
        values_ += s.length[i];
    }
    m.span_row.append(s.row), m.span_col.append(s.col);
    m.span_first.append(s.first_bin), m.span_len.append(s.length);
    m.values.append(s.values);
    m.pulses.append(r, background);
    spans_ += n;
    ++pulses_;
    if (m.pulses.buffered() > (1u << 16)) m.pulses.flush();
}

void CubeWriter::finish() {
    Impl& m = *impl_;
    m.span_pulse.finish(), m.span_row.finish(), m.span_col.finish(), m.span_first.finish(), m.span_len.finish();
    m.span_off.finish();
    m.values.finish();
    m.pulses.flush();
    m.tasks.wait();
    m.file.write_attr("n_pulses", int64_t(pulses_));
    m.file.write_attr("complete", int64_t(1));
    m.file.flush();
    impl_.reset();  // closes every handle, then the file
    std::error_code ec;
    std::filesystem::rename(partial_path_, final_path_, ec);
    if (ec) throw InputError(final_path_.string(), "cannot rename the finished cube into place: " + ec.message());
    finished_ = true;
}

}  // namespace photongate::sim
