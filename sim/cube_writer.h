// Writes a cube file (DESIGN §5, schema in sim_records.h) pulse by pulse, in pulse order.
// The file is written as PATH.partial and renamed to PATH by finish(); a writer destroyed
// without finish() (an error, a cancelled run) deletes the partial file, so a file at PATH is
// always complete. Not thread-safe: one writer, fed by the pipeline's in-order stage.
//
// The cube's 1-D columns (/cube/span_*, /cube/values) are written chunk by chunk: each chunk is
// deflated on a TBB worker and written with a direct chunk write, in an order that depends only
// on the data, so the bytes are the same for any thread count. Under MPI the ranks compress the
// chunks of their own share beforehand (compress_spool_chunks) and the merging writer takes
// those instead of compressing again (PrecompressedChunks): the same bytes, the work spread.
#pragma once

#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "sim/capture/capture.h"
#include "sim/chunked_column.h"
#include "sim/core/interrupt.h"
#include "sim/sim_records.h"

namespace photongate::sim {

class CubeWriter {
  public:
    // `pre` (optional, outliving the writer): chunks already compressed by the ranks.
    CubeWriter(const std::filesystem::path& path, const CubeHeader& header,
               const std::vector<glm::dvec3>& los_rx, const PrecompressedChunks* pre = nullptr);
    ~CubeWriter();
    CubeWriter(const CubeWriter&) = delete;
    CubeWriter& operator=(const CubeWriter&) = delete;

    // `record.index` must be the next pulse; its span fields and total are filled in here.
    void write_pulse(PulseRecord record, const SpanBuffer& spans,
                     std::span<const float> background_rate_hz);
    void finish();
    uint64_t pulses_written() const { return pulses_; }
    uint64_t values_written() const { return values_; }
    // Chunks taken from PrecompressedChunks and chunks compressed here (after finish()).
    uint64_t chunks_reused() const { return chunks_reused_; }
    uint64_t chunks_compressed() const { return chunks_compressed_; }

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    std::filesystem::path final_path_, partial_path_;
    PartialFile partial_guard_{partial_path_};  // removed if the process is interrupted
    CubeHeader header_;
    uint64_t pulses_ = 0, spans_ = 0, values_ = 0;
    uint64_t chunks_reused_ = 0, chunks_compressed_ = 0;
    bool finished_ = false;
};

// Compresses every chunk of the cube's columns (spans, values, pulse table) that lies wholly
// inside a spool's rows, the
// spool's pulses being preceded in the cube by `spans_before` spans and `values_before`
// values; writes them to `chunks` (a scratch file for PrecompressedChunks). Chunks across the
// spool's edges are left to the merging writer. Uses the TBB workers. Returns the chunk count.
uint64_t compress_spool_chunks(const std::filesystem::path& spool, const CubeHeader& header,
                               uint64_t spans_before, uint64_t values_before,
                               const std::filesystem::path& chunks);

}  // namespace photongate::sim
