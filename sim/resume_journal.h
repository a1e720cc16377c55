// The simulate stage's resume journal (sim/core/journal.h): OUTPUT.resume beside the cube holds
// every pulse the run has finished, as pulse frames (pulse_spool.h). `simulate --resume` (and
// `run`, for its simulate stage) replays it into a new cube and simulates the rest: a pulse
// depends only on the seed and its index, and the cube writer only on the pulses in order, so
// the cube is byte-identical to one written in one go.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "sim/core/journal.h"
#include "sim/core/progress.h"
#include "sim/sim_stage.h"

namespace photongate::sim {

// The journal of the cube at `cube`, for a run of `inputs` (the resolved config and the identity
// of the files it reads; resumable by this build only: its fingerprint is part of the key).
ResumeJournal open_pulse_journal(const std::filesystem::path& cube, const std::string& inputs,
                                 uint64_t pulses, ResumeMode mode);

// A sink that journals every pulse it passes to `inner`, after replaying the journal's pulses
// into `inner` at begin(). A pulse's frame is made (copied, CRC'd) in process(), on the
// worker that simulated it; consume(), the serial step, only writes it. process() may run
// concurrently for distinct slots, as PulseSink says; the rest is serial.
class JournaledSink final : public PulseSink {
  public:
    JournaledSink(PulseSink& inner, ResumeJournal& journal, Progress& progress)
        : inner_(inner), journal_(journal), progress_(progress) {}
    void begin(const CubeHeader& header, const std::vector<glm::dvec3>& los_rx,
               size_t slots) override;
    void process(size_t slot, const PulseOutput& out) override;
    void consume(size_t slot, const PulseOutput& out) override;
    void finish() override;

  private:
    PulseSink& inner_;
    ResumeJournal& journal_;
    Progress& progress_;
    std::vector<std::vector<char>> frames_;  // one per in-flight slot
};

}  // namespace photongate::sim
