// Writes a cube file (DESIGN §5, schema in sim_records.h) pulse by pulse, in pulse order.
// The file is written as PATH.partial and renamed to PATH by finish(); a writer destroyed
// without finish() (an error, a cancelled run) deletes the partial file, so a file at PATH is
// always complete. Not thread-safe: one writer, fed by the pipeline's in-order stage.
#pragma once

#include <filesystem>
#include <memory>
#include <span>

#include "sim/capture/capture.h"
#include "sim/sim_records.h"

namespace photongate::sim {

class CubeWriter {
public:
    CubeWriter(const std::filesystem::path& path, const CubeHeader& header, const std::vector<glm::dvec3>& los_rx);
    ~CubeWriter();
    CubeWriter(const CubeWriter&) = delete;
    CubeWriter& operator=(const CubeWriter&) = delete;

    // `record.index` must be the next pulse; its span fields and total are filled in here.
    void write_pulse(PulseRecord record, const SpanBuffer& spans, std::span<const float> background_rate_hz);
    void finish();
    uint64_t pulses_written() const { return pulses_; }
    uint64_t values_written() const { return values_; }

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    std::filesystem::path final_path_, partial_path_;
    CubeHeader header_;
    uint64_t pulses_ = 0, spans_ = 0, values_ = 0;
    bool finished_ = false;
};

}  // namespace photongate::sim
