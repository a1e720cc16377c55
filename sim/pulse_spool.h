// Simulated pulses in a plain binary form, for two scratch files:
//  - a spool, written by one MPI rank for its share of the run and read once by rank 0, which
//    appends it to the cube (CubeSink::append_spool);
//  - a resume journal (resume_journal.h), the finished pulses of a simulate run, kept when the
//    run is interrupted so that --resume can continue it.
// Neither is a format other tools read: native byte order, no compression, deleted after use.
// Each pulse is one frame (sim/core/journal.h) tagged "PGPULSE2", whose payload is the
// PulseRecord bytes, the span, value and background counts (u64), the total counts and
// weighted time (f64), the span arrays (u32), the values and the background rates (f32). A
// spool is "PGSPOOL2", its frames, then a frame "PGSPEND2" of the pulse count, so a truncated
// spool is an error, never a short cube; a journal's frames end where its writer stopped.
#pragma once

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "sim/core/interrupt.h"
#include "sim/core/journal.h"
#include "sim/sim_stage.h"

namespace photongate::sim {

inline constexpr char kPulseFrame[9] = "PGPULSE2";

// Appends one pulse's frame (sim/core/journal.h) to `out`.
void append_pulse_frame(const PulseOutput& o, std::vector<char>& out);
// Decodes a pulse frame's payload into `o`; false when its counts do not add up.
bool decode_pulse(const std::vector<char>& payload, PulseOutput& o);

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
    std::vector<char> frame_;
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
    std::filesystem::path path_;
    std::FILE* file_ = nullptr;
    std::vector<char> payload_;
    uint64_t read_ = 0;
    bool done_ = false;
};

}  // namespace photongate::sim
