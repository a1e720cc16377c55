// Chunked 1-D and row columns of our HDF5 files (cube, detections), written with direct chunk
// writes: each chunk is deflated on a TBB worker (h5::compress_chunk, the datasets' own filter
// pipeline) and handed to its output in chunk order, at points fixed by the data, so the file's
// bytes are the same for any thread count and any machine. Under MPI the ranks compress the
// chunks inside their share beforehand into chunk files (ChunkFileWriter) and the merging
// writer takes those (PrecompressedChunks) instead of compressing again.
#pragma once

#include <oneapi/tbb/task_group.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <deque>
#include <exception>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <thread>
#include <vector>

#include "sim/core/h5.h"

namespace photongate::sim {

// Where a column's finished chunks go: chunk index, compressed bytes, the column's rows after it.
using ChunkOutput = std::function<void(uint64_t, std::span<const uint8_t>, uint64_t)>;

// Chunks compressed by the MPI ranks, read on demand from their chunk files. Columns are
// numbered by the writers (cube columns, then the pulse table's). Thread-safe once loaded.
class PrecompressedChunks {
  public:
    PrecompressedChunks() = default;
    ~PrecompressedChunks();
    PrecompressedChunks(const PrecompressedChunks&) = delete;
    PrecompressedChunks& operator=(const PrecompressedChunks&) = delete;
    void add_file(const std::filesystem::path& chunks);
    std::optional<std::vector<uint8_t>> find(int column, uint64_t index) const;
    size_t size() const { return where_.size(); }

  private:
    struct Where {
        size_t file;
        uint64_t offset, bytes;
    };
    std::vector<std::FILE*> files_;
    std::vector<std::filesystem::path> paths_;
    std::map<std::pair<int, uint64_t>, Where> where_;
};

// A chunk file: "PGCHUNK1", records (column i32, pad i32, index u64, bytes u64, the bytes),
// "PGCHEND1" and the record count. Scratch: native byte order, deleted after the merge.
class ChunkFileWriter {
  public:
    explicit ChunkFileWriter(const std::filesystem::path& path);
    ~ChunkFileWriter();
    ChunkFileWriter(const ChunkFileWriter&) = delete;
    ChunkFileWriter& operator=(const ChunkFileWriter&) = delete;
    ChunkOutput output(int column);
    void finish();
    uint64_t records() const { return records_; }

  private:
    void put(const void* data, size_t bytes);
    std::filesystem::path path_;
    std::FILE* file_ = nullptr;
    uint64_t records_ = 0;
};

namespace detail {

// One chunk on its way to the file: filled by the writer, compressed by whichever thread
// claims it first (a worker, or the writer itself when it needs the chunk written).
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

}  // namespace detail

struct ChunkedColumnOptions {
    int column = 0;  // id in PrecompressedChunks
    uint64_t chunk_rows = 1, row_size = 1, first_row = 0;
    bool whole_chunks_only = false;
    const PrecompressedChunks* pre = nullptr;
};

// A column of rows of `row_size` values cut into chunks of `chunk_rows` rows. Its first row is
// row `first_row` of the dataset; with `whole_chunks_only`, chunks reaching outside the rows it
// is given (a rank's share) are dropped, not compressed. Not thread-safe (one writer); the
// task group must outlive the column's chunks (wait() on it before destroying either).
template <class T>
class ChunkedColumn {
  public:
    using Options = ChunkedColumnOptions;
    ChunkedColumn(const Options& o, ChunkOutput out, tbb::task_group* tasks)
        : o_(o),
          out_(std::move(out)),
          tasks_(tasks),
          next_index_(o.first_row / o.chunk_rows),
          rows_(o.first_row) {
        if (o_.whole_chunks_only && o_.first_row % o_.chunk_rows)
            skip_rows_ = o_.chunk_rows - o_.first_row % o_.chunk_rows, ++next_index_;
    }

    // Whole rows (values.size() a multiple of row_size).
    void append(std::span<const T> values) {
        if (skip_rows_) {  // the rest of a chunk that began before this column's rows
            const uint64_t n = std::min<uint64_t>(skip_rows_, values.size() / o_.row_size);
            skip_rows_ -= n, rows_ += n;
            values = values.subspan(n * o_.row_size);
        }
        pending_.insert(pending_.end(), values.begin(), values.end());
        const size_t chunk = o_.chunk_rows * o_.row_size;
        size_t taken = 0;
        while (pending_.size() - taken >= chunk) {
            submit(pending_.data() + taken, o_.chunk_rows);
            taken += chunk;
        }
        if (taken) pending_.erase(pending_.begin(), pending_.begin() + ptrdiff_t(taken));
        write_ready(false);
    }
    void push_back(T v) { append(std::span<const T>(&v, 1)); }

    // Submits the last, partial chunk (unless whole_chunks_only) and writes everything.
    void finish() {
        if (!pending_.empty() && !o_.whole_chunks_only)
            submit(pending_.data(), pending_.size() / o_.row_size);
        pending_.clear();
        write_ready(true);
    }

    uint64_t reused() const { return reused_; }
    uint64_t compressed() const { return compressed_; }

  private:
    void submit(const T* data, uint64_t rows) {
        // Shared with the task: it may run after the writer has compressed and written the
        // chunk itself, and then finds it claimed.
        auto job = std::make_shared<detail::ChunkJob>();
        job->index = next_index_++;
        rows_ += rows;
        job->rows_after = rows_;
        jobs_.push_back(job);
        if (o_.pre)
            if (auto bytes = o_.pre->find(o_.column, job->index)) {
                job->compressed = std::move(*bytes);
                job->state.store(2);
                ++reused_;
                return;
            }
        // A short last chunk is zero-padded, as HDF5 pads it.
        job->raw.assign(o_.chunk_rows * o_.row_size * sizeof(T), 0);
        std::memcpy(job->raw.data(), data, rows * o_.row_size * sizeof(T));
        job->value_size = sizeof(T);
        ++compressed_;
        tasks_->run([job] { job->run_if_unclaimed(); });
    }

    // Writes the front chunks (compressing one here if no worker has claimed it) until at most
    // kInFlight are left, or none with `all`. Which chunks are written at which row depends
    // only on the data, never on which thread was quicker.
    void write_ready(bool all) {
        while (!jobs_.empty() && (all || jobs_.size() > kInFlight)) {
            detail::ChunkJob& j = *jobs_.front();
            j.run_if_unclaimed();
            // A worker is compressing it: compress a later chunk meanwhile rather than idle.
            for (size_t k = 1; j.state.load(std::memory_order_acquire) != 2;) {
                if (k < jobs_.size())
                    jobs_[k++]->run_if_unclaimed();
                else
                    std::this_thread::yield();
            }
            if (j.error) std::rethrow_exception(j.error);
            out_(j.index, j.compressed, j.rows_after);
            jobs_.pop_front();
        }
    }

    static constexpr size_t kInFlight = 16;  // chunks per column being compressed

    Options o_;
    ChunkOutput out_;
    tbb::task_group* tasks_;
    std::vector<T> pending_;
    std::deque<std::shared_ptr<detail::ChunkJob>> jobs_;
    uint64_t next_index_, rows_, skip_rows_ = 0;
    uint64_t reused_ = 0, compressed_ = 0;
};

}  // namespace photongate::sim
