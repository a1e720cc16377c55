// A spool file: simulated pulses in a plain binary form, written by one MPI rank for its share
// of the run and read once by rank 0, which appends them to the cube (CubeSink::append_spool).
// It is scratch, not a format other tools read: native byte order, no compression, deleted
// after the merge. Layout: "PGSPOOL1", then per pulse the PulseRecord bytes, the span and
// value counts, the span arrays, the values and the background rates, then "PGSPEND1" and the
// pulse count, so a truncated spool is an error, never a short cube.
#pragma once

#include <cstdio>
#include <filesystem>

#include "sim/core/interrupt.h"
#include "sim/sim_stage.h"

namespace photongate::sim {

// Writes PATH.partial, renamed to PATH by finish(); destroyed unfinished, it removes the partial.
class SpoolSink final : public PulseSink {
  public:
    explicit SpoolSink(std::filesystem::path path);
    ~SpoolSink() override;
    SpoolSink(const SpoolSink&) = delete;
    SpoolSink& operator=(const SpoolSink&) = delete;
    void begin(const CubeHeader& header, const std::vector<glm::dvec3>& los_rx,
               size_t slots) override;
    void consume(size_t slot, const PulseOutput& out) override;
    void finish() override;
    // The run's header and pixel directions (from begin()), for the writer that merges.
    const CubeHeader& header() const { return header_; }
    const std::vector<glm::dvec3>& los_rx() const { return los_rx_; }
    uint64_t pulses() const { return pulses_; }
    uint64_t spans() const { return spans_; }
    uint64_t values() const { return values_; }

  private:
    void put(const void* data, size_t bytes);
    std::filesystem::path path_, partial_;
    PartialFile partial_guard_{partial_};  // removed if the process is interrupted
    std::FILE* file_ = nullptr;
    CubeHeader header_;
    std::vector<glm::dvec3> los_rx_;
    uint64_t pulses_ = 0, spans_ = 0, values_ = 0;
};

// Reads a spool pulse by pulse; every inconsistency is an InputError naming the file.
class SpoolReader {
  public:
    explicit SpoolReader(const std::filesystem::path& path);
    ~SpoolReader();
    SpoolReader(const SpoolReader&) = delete;
    SpoolReader& operator=(const SpoolReader&) = delete;
    // The next pulse into `out` (record, spans, background); false after the last.
    bool next(PulseOutput& out);

  private:
    void get(void* data, size_t bytes);
    std::filesystem::path path_;
    std::FILE* file_ = nullptr;
    uint64_t read_ = 0;
    bool done_ = false;
};

}  // namespace photongate::sim
