// The time gate: bins relative to each pulse's emission. Bin k covers
// [start + k·delta, start + (k + 1)·delta). Fixed for now; a range-tracking gate sets `start`
// per pulse (the per-pulse start is stored in the cube either way).
#pragma once

#include <cstdint>

#include "sim/core/config.h"

namespace photongate::sim {

struct GateConfig {
    double start_s = 0.0, stop_s = 0.0, delta_s = 1e-10;
    uint32_t n_bins = 0;
    double stop_of(double start) const { return start + n_bins * delta_s; }
};

GateConfig read_gate(ConfigReader r);

}  // namespace photongate::sim
