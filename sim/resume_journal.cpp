#include "sim/resume_journal.h"

#include <fmt/format.h>

#include <cstddef>

#include "sim/core/error.h"
#include "sim/core/version.h"
#include "sim/pulse_spool.h"

namespace photongate::sim {

ResumeJournal open_pulse_journal(const std::filesystem::path& cube, const std::string& inputs,
                                 uint64_t pulses, ResumeMode mode) {
    static_assert(offsetof(PulseRecord, index) == 0, "a journal record begins with its index");
    return ResumeJournal(cube, {build_fingerprint(), inputs, pulses}, mode, kPulseFrame,
                         "simulate --resume, or photongate run again,");
}

void JournaledSink::begin(const CubeHeader& header, const std::vector<glm::dvec3>& los_rx,
                          size_t slots) {
    inner_.begin(header, los_rx, slots);
    frames_.resize(slots);
    PulseOutput o;
    journal_.replay([&](const std::vector<char>& payload, uint64_t index) {
        if (!decode_pulse(payload, o) || o.record.index != index)
            throw InputError(
                journal_.path().string(),
                fmt::format("the resume journal changed while it was read (pulse {})", index));
        inner_.process(0, o);
        inner_.consume(0, o);
        progress_.advance();
    });
}

void JournaledSink::process(size_t slot, const PulseOutput& out) {
    inner_.process(slot, out);
    frames_[slot].clear();
    append_pulse_frame(out, frames_[slot]);
}

void JournaledSink::consume(size_t slot, const PulseOutput& out) {
    inner_.consume(slot, out);
    journal_.append(frames_[slot]);
}

void JournaledSink::finish() {
    inner_.finish();
    journal_.complete();
}

}  // namespace photongate::sim
