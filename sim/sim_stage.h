// The simulate stage: scene file → cube file. For each pulse of each task: platform pose →
// fire (forward pass, photon map) → capture (backward pass, radiometry solvers, time binning)
// → write, pulses in parallel and the photons and pixels of a pulse in parallel. Output is
// byte-identical for any thread count (counter-based RNG, fixed batch boundaries, in-order
// writing).
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "sim/capture/capture.h"
#include "sim/core/journal.h"
#include "sim/core/progress.h"
#include "sim/photon/scatter.h"
#include "sim/sim_config.h"
#include "sim/sim_records.h"

namespace photongate::sim {

class CubeWriter;
class PrecompressedChunks;

struct SimulateStats {
    uint64_t pulses = 0, triangles = 0, values = 0, spans = 0;
    uint64_t resumed = 0;  // pulses taken from a resume journal (not counted in `pulses`)
    ForwardStats forward;
    CaptureStats capture;
    double total_counts = 0;
    double wall_s = 0, setup_s = 0;
    double shoot_s = 0, build_s = 0;  // summed over pulses (thread-seconds when pulses overlap)
    double write_s = 0;               // the serial cube writer's time
    uint64_t photon_passes = 0;       // pulses that shot photons
    // Pulses whose indirect pass the pilot skipped, and its upper bounds on their indirect share
    // (the error left): largest and sum.
    uint64_t indirect_skipped = 0;
    double indirect_skipped_bound_max = 0, indirect_skipped_bound_sum = 0;
    // Adds another share's counts and thread-seconds (an MPI rank's); wall and setup times
    // are the longest.
    void merge(const SimulateStats& o);
};

// One pulse's output.
struct PulseOutput {
    PulseRecord record;
    SpanBuffer spans;
    std::vector<float> background_rate_hz;  // rows·cols
    ForwardStats forward;
    CaptureStats capture;
    double shoot_s = 0, build_s = 0;
    bool indirect_skipped = false;      // the pilot found the indirect share negligible
    double indirect_share_bound = 0.0;  // its upper bound on that share (0: no pilot)
};

struct PulseWorkspace;
struct PulseWorkspaceDeleter {
    void operator()(PulseWorkspace* ws) const;
};
// Scratch memory of one in-flight pulse (photon map, batch buffers); reused pulse after pulse.
using PulseWorkspacePtr = std::unique_ptr<PulseWorkspace, PulseWorkspaceDeleter>;

// A built scene and instrument, ready to simulate any pulse. Thread-safe: simulate_pulse may be
// called concurrently with different workspaces.
class Simulator {
  public:
    explicit Simulator(const SimConfig& cfg);
    ~Simulator();
    PulseWorkspacePtr make_workspace() const;
    // Simulates pulse `index` (emitted at t_s, in task `task`) into `out`.
    void simulate_pulse(uint64_t index, uint32_t task, double t_s, PulseWorkspace& ws,
                        PulseOutput& out) const;
    const Scene& scene() const;
    const SimConfig& config() const { return cfg_; }
    CubeHeader cube_header(const std::string& resolved_config_json) const;
    std::vector<glm::dvec3> pixel_los_rx() const;
    uint64_t triangle_count() const;
    // This pulse's gate start after emission (fixed, or range-tracked along the optical axis).
    double gate_start(const glm::dvec3& source_enu, const RigidTransform& enu_from_rx) const;

  private:
    struct Impl;
    const SimConfig& cfg_;
    std::unique_ptr<Impl> impl_;
};

// Which pulses of the run to simulate: [first, first + count), indices over all tasks.
struct PulseRange {
    uint64_t first = 0;
    uint64_t count = UINT64_MAX;  // to the end of the run
    // Share `rank` of `ranks` contiguous shares, sizes differing by at most one pulse.
    static PulseRange share(uint64_t total, int rank, int ranks);
};

struct SimulateOptions {
    std::filesystem::path output;
    int threads = 0;  // 0 = all cores
    // Keep the finished pulses in OUTPUT.resume while the run lasts (resume_journal.h), so an
    // interrupted run can be resumed; `resume` says what to do with a journal already there.
    bool journal = true;
    ResumeMode resume = ResumeMode::kStartOver;
    // The files the scene reads (files_identity of its ConfigDocument::paths_read()): part of
    // the journal's key, so a DEM changed in place is not resumed into.
    std::string input_files;
};

// Where simulated pulses go. begin() gets the run's header before the first pulse; process()
// runs in parallel right after each pulse is simulated (slot: which of the `slots` in-flight
// outputs holds it, so a sink can keep per-slot state); consume() runs serially, in pulse
// order; finish() after the last. The cube file is one sink; the in-memory survey another.
class PulseSink {
  public:
    virtual ~PulseSink() = default;
    virtual void begin(const CubeHeader& header, const std::vector<glm::dvec3>& los_rx,
                       size_t slots) = 0;
    virtual void process(size_t /*slot*/, const PulseOutput& /*out*/) {}
    virtual void consume(size_t slot, const PulseOutput& out) = 0;
    virtual void finish() = 0;
};

// Runs the pulses of `range` (default: every pulse of every task) into `sink` (threads 0 =
// all cores). A pulse's output depends only on the seed and its index, so any split of the run
// into ranges gives the same pulses.
SimulateStats simulate_into(const SimConfig& cfg, const std::string& resolved_config_json,
                            int threads, Progress& progress, PulseSink& sink,
                            PulseRange range = {});

// The cube file as a sink: written as PATH.partial, renamed to PATH by finish(). Between the
// last simulated pulse and finish(), append_spool() adds the pulses of spool files (in pulse
// order, each continuing where the cube stops): the cube is then the same bytes as one written
// straight through, which is how MPI ranks' shares are merged.
class CubeSink final : public PulseSink {
  public:
    // `pre` (optional, outliving the sink): chunks the ranks compressed (cube_writer.h).
    explicit CubeSink(std::filesystem::path path, const PrecompressedChunks* pre = nullptr);
    ~CubeSink() override;
    void begin(const CubeHeader& header, const std::vector<glm::dvec3>& los_rx,
               size_t slots) override;
    void consume(size_t slot, const PulseOutput& out) override;
    void finish() override;
    // Appends every pulse of a spool file (pulse_spool.h); returns how many.
    uint64_t append_spool(const std::filesystem::path& spool);
    uint64_t pulses() const;
    uint64_t values() const;
    const CubeWriter* writer() const { return writer_.get(); }

  private:
    std::filesystem::path path_;
    const PrecompressedChunks* pre_ = nullptr;
    std::unique_ptr<CubeWriter> writer_;
};

// Runs every pulse of every task and writes the cube (continuing a resume journal with
// opt.resume). Throws on any error; the output then does not exist (no partial file or journal
// is left behind).
SimulateStats run_simulate(const SimConfig& cfg, const std::string& resolved_config_json,
                           const SimulateOptions& opt, Progress& progress);

// The ENU area the run can see (beam and field of view down to the terrain, plus a margin):
// DEMs are read only there. nullopt when a ray can reach the horizon.
std::optional<EnuRect> view_region(const SimConfig& cfg);

}  // namespace photongate::sim
