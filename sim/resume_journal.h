// The resume journal of a simulate run: PATH.resume beside the cube PATH holds every pulse the
// run has finished, appended with one write(2) per pulse as the in-order writer takes it, so a
// run stopped by SIGINT/SIGTERM, or killed (-9), keeps every pulse that reached the writer.
// `simulate --resume` (and `run`, for its simulate stage) replays the journal into a new cube
// and simulates the rest: a pulse depends only on the seed and its index, and the cube writer
// only on the pulses in order, so the cube is byte-identical to one written in one go. The
// journal is removed when the cube is complete, and by a run that fails with an error.
//
// Layout (pulse frames as in pulse_spool.h): "PGJRNL01", a frame "PGJHEAD1" (u64 payload bytes,
// u32 CRC-32; payload: the run's pulse count, then the software version and the resolved
// scene config, each a u64 length and its bytes), then one pulse frame per finished pulse,
// pulse 0 first. A reader keeps the frames up to the first torn or damaged one (what a killed
// writer leaves) and cuts the file there.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "sim/core/interrupt.h"
#include "sim/core/progress.h"
#include "sim/sim_stage.h"

namespace photongate::sim {

// What a journal must match to be resumed: the same program and the same resolved scene give
// the same pulses.
struct JournalKey {
    std::string software_version, resolved_config;
    uint64_t pulses = 0;
};

class ResumeJournal {
  public:
    // The journal of the cube at `cube`: an existing one is continued (its torn tail cut) or
    // replaced as `mode` says; with none there, a new one is started.
    ResumeJournal(const std::filesystem::path& cube, JournalKey key, ResumeMode mode);
    // Closes the journal and, unless complete() removed it already, removes it: a run that
    // ends by an error keeps nothing (a signal or kill -9 ends the process without this).
    ~ResumeJournal();
    ResumeJournal(const ResumeJournal&) = delete;
    ResumeJournal& operator=(const ResumeJournal&) = delete;

    const std::filesystem::path& path() const { return path_; }
    // Pulses the journal held when opened (0 for a new one): the run continues at this index.
    uint64_t resumed() const { return resumed_; }
    // What was found, for the log ("continuing from pulse N", "replaced a journal of ...").
    const std::string& opened_note() const { return note_; }
    // Feeds the journal's pulses to `sink` (after its begin()), in order.
    void replay(PulseSink& sink, Progress& progress);
    // Appends a finished pulse (the next index).
    void append(const PulseOutput& out);
    // The run is complete (its cube renamed into place): removes the journal.
    void complete();

  private:
    void write_all(const char* data, size_t bytes);
    std::filesystem::path path_;
    int fd_ = -1;
    uint64_t resumed_ = 0, appended_ = 0;
    uint64_t header_end_ = 0;  // file offset of the first pulse frame
    std::string note_;
    std::vector<char> frame_;
    std::optional<InterruptNote> interrupt_note_;
};

// A sink that journals every pulse it passes to `inner`, after replaying the journal's pulses
// into `inner` at begin().
class JournaledSink final : public PulseSink {
  public:
    JournaledSink(PulseSink& inner, ResumeJournal& journal, Progress& progress)
        : inner_(inner), journal_(journal), progress_(progress) {}
    void begin(const CubeHeader& header, const std::vector<glm::dvec3>& los_rx,
               size_t slots) override;
    void process(size_t slot, const PulseOutput& out) override { inner_.process(slot, out); }
    void consume(size_t slot, const PulseOutput& out) override;
    void finish() override;

  private:
    PulseSink& inner_;
    ResumeJournal& journal_;
    Progress& progress_;
};

}  // namespace photongate::sim
