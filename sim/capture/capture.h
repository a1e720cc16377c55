// The backward pass: for each pixel, n×n stratified sample rays leave the receiver along the
// pixel's line of sight; every radiometry solver adds its share at each sample's first hit; the
// pixel's arrivals are then integrated over the gate bins. Pixels are processed in chunks of
// consecutive pixel indices (row-major), each chunk's rays traced together.
#pragma once

#include <vector>

#include "sim/capture/focal_plane.h"
#include "sim/capture/radiometry_solver.h"
#include "sim/core/frames.h"

namespace photongate::sim {

// Sparse per-pixel spans of one pulse (or a chunk of it), pixel-major.
struct SpanBuffer {
    std::vector<uint32_t> row, col, first_bin, length;
    std::vector<float> values;
    double total_counts = 0.0;    // Σ values, in double
    double weighted_time_s = 0.0; // Σ values · bin-centre time (after the gate start)
    void clear();
    void append(const SpanBuffer& o);
};

struct CaptureParams {
    const EmbreeScene* tracer = nullptr;
    const std::vector<RadiometrySolver>* solvers = nullptr;
    const ReceiverConfig* receiver = nullptr;
    const SimulationConfig* simulation = nullptr;
    RigidTransform enu_from_rx;
    double gate_start_s = 0.0;
    double gate_delta_s = 0.0;
    uint64_t seed = 0, pulse = 0;
};

// Per-worker state, reused chunk after chunk.
struct CaptureWorkspace {
    std::vector<Ray> rays;
    std::vector<Hit> hits;
    std::vector<double> solid_angle;
    ImpulseHistogram histogram;
    GatherScratch scratch;
    std::vector<float> values;
};

// Captures pixels [first, first + count) (row-major index) and appends their spans to `out`.
void capture_pixels(const CaptureParams& p, uint32_t first, uint32_t count, CaptureWorkspace& ws,
                    SpanBuffer& out, CaptureStats& stats);

}  // namespace photongate::sim
