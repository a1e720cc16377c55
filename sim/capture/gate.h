// The time gate: bins relative to each pulse's emission. Bin k covers
// [start + k·delta, start + (k + 1)·delta). Two modes:
//   fixed           start_ns, stop_ns, delta_ns: the same for every pulse
//   range_tracking  window_ns, delta_ns: per pulse, the window is centred on the expected
//                   return along the receiver's optical axis (traced in the scene; bi-static
//                   path |x − s| + |x − rx|) plus offset_ns; where the axis misses the scene
//                   the window starts at start_ns (default: centred on the platform height
//                   above the scene origin).
// Every pulse's start is stored in the cube (/pulses/gate_start_s).
#pragma once

#include <cstdint>
#include <optional>

#include "sim/core/config.h"

namespace photongate::sim {

struct GateConfig {
    enum class Mode { kFixed, kRangeTracking } mode = Mode::kFixed;
    double start_s = 0.0, stop_s = 0.0, delta_s = 1e-10;
    uint32_t n_bins = 0;
    double window_s = 0.0, offset_s = 0.0;   // range tracking
    std::optional<double> fallback_start_s;  // range tracking, axis misses the scene
    double duration_s() const { return n_bins * delta_s; }
};

GateConfig read_gate(ConfigReader r);

}  // namespace photongate::sim
