#include <fmt/format.h>

#include <chrono>
#include <cstring>
#include <thread>
#include <type_traits>

#include "apps/command.h"
#include "apps/mpi_world.h"
#include "apps/scene_file.h"
#include "sim/core/error.h"
#include "sim/core/log.h"
#include "sim/core/progress.h"
#include "sim/pulse_spool.h"
#include "sim/sim_stage.h"

namespace photongate::app {

void log_simulate_cost(const char* stage, const sim::SimConfig& cfg, const sim::SimulateStats& st) {
    log::info(stage, "{} pulses, {} photons/pulse, {} triangles, {} spans, {} values", st.pulses,
              cfg.simulation.photons_per_pulse, st.triangles, st.spans, st.values);
    log::info(stage, "photons: {} stored of {} launched ({} escaped, {} absorbed, {} dropped after the gate)",
              st.forward.stored, st.forward.launched, st.forward.escaped, st.forward.absorbed, st.forward.dropped_late);
    log::info(stage, "total expected counts {:.6g} photons ({:.6g} per pulse)", st.total_counts,
              st.total_counts / std::max<uint64_t>(1, st.pulses));
    const double run_s = std::max(1e-9, st.wall_s - st.setup_s);
    const char* estimator = cfg.simulation.estimator == sim::Estimator::kPhotonMap ? "photon_map" : "direct_indirect";
    log::info(stage, "estimator {}: {} photon passes{}", estimator, st.photon_passes,
              st.photon_passes == 0 && cfg.simulation.estimator == sim::Estimator::kDirectIndirect
                  ? " (nothing can bounce twice: planar scene or max_bounces 1)"
                  : "");
    if (cfg.simulation.estimator == sim::Estimator::kDirectIndirect && st.photon_passes > 0)
        log::info(stage,
                  "indirect pass skipped on {} of {} pulses (pilot upper bound on the indirect share: largest {:.3g}, "
                  "mean {:.3g}; min_share {:g})",
                  st.indirect_skipped, st.pulses, st.indirect_skipped_bound_max,
                  st.indirect_skipped ? st.indirect_skipped_bound_sum / st.indirect_skipped : 0.0,
                  cfg.simulation.indirect.min_share);
    // Cost model: rays of every kind, per second of the run, and the thread-seconds per phase.
    const uint64_t rays = st.forward.rays + st.capture.samples + st.capture.shadow_rays;
    log::info(stage,
              "wall {:.2f} s (setup {:.2f} s, write {:.2f} s); {:.3g} pulses/s, {:.3g} photons/s, {:.3g} rays/s "
              "({} photon, {} pixel-sample, {} shadow), {:.3g} gathers/s, {:.3g} direct samples/s",
              st.wall_s, st.setup_s, st.write_s, st.pulses / run_s, st.forward.launched / run_s, rays / run_s,
              st.forward.rays, st.capture.samples, st.capture.shadow_rays,
              double(st.capture.gathers) / run_s,
              st.capture.direct_contributions / run_s);
    log::info(stage,
              "thread-seconds: shoot {:.2f}, build {:.2f}, capture {:.2f} (of which binning {:.2f}), write {:.2f}; "
              "per pulse {:.2f} us; peak memory {:.0f} MiB",
              st.shoot_s, st.build_s, st.capture.gather_s, st.capture.binning_s, st.write_s,
              1e6 * run_s / std::max<uint64_t>(1, st.pulses), peak_memory_bytes() / 1048576.0);
}

namespace {

struct SimulateArgs {
    std::string scene, output;
    std::optional<int64_t> photons;
};

// A CubeSink whose finish() waits: under MPI, rank 0 appends the other ranks' spools first.
class DeferredCube final : public sim::PulseSink {
public:
    explicit DeferredCube(sim::CubeSink& cube) : cube_(cube) {}
    void begin(const sim::CubeHeader& h, const std::vector<glm::dvec3>& los, size_t slots) override {
        cube_.begin(h, los, slots);
    }
    void consume(size_t slot, const sim::PulseOutput& o) override { cube_.consume(slot, o); }
    void finish() override {}

private:
    sim::CubeSink& cube_;
};

std::filesystem::path spool_path(const std::string& output, int rank, int ranks) {
    return fmt::format("{}.rank{}of{}.spool", output, rank, ranks);
}

// `mpirun -np N photongate simulate`: rank r simulates share r of the pulses (contiguous, by
// index); rank 0 writes its share straight into the cube and the others into spool files next
// to it (the output's directory must be shared by the ranks, as on any cluster file system),
// then rank 0 appends the spools in rank order. The cube is the bytes a one-rank run writes.
sim::SimulateStats simulate_distributed(const LoadedScene& s, const SimulateArgs& a, const GlobalOptions& g) {
    using mpi::World;
    const int rank = World::rank(), ranks = World::size();
    const sim::SimConfig& cfg = s.config;
    const sim::PulseRange share = sim::PulseRange::share(cfg.total_pulses(), rank, ranks);
    const int threads = g.threads > 0 ? int(g.threads) : std::max(1, int(std::thread::hardware_concurrency()) / World::local_size());
    std::unique_ptr<sim::CubeSink> cube;
    sim::SimulateStats st;
    World::collectively("simulate", [&] {
        Progress progress("simulate", "pulses", share.count, !g.quiet && rank == 0);
        if (rank == 0) {
            cube = std::make_unique<sim::CubeSink>(a.output);
            DeferredCube sink(*cube);
            st = sim::simulate_into(cfg, s.doc.dump(), threads, progress, sink, share);
        } else {
            sim::SpoolSink sink(spool_path(a.output, rank, ranks));
            st = sim::simulate_into(cfg, s.doc.dump(), threads, progress, sink, share);
        }
        progress.finish();
    });
    World::collectively("simulate (merge)", [&] {
        if (rank != 0) return;
        const auto t0 = std::chrono::steady_clock::now();
        for (int r = 1; r < ranks; ++r) {
            const std::filesystem::path part = spool_path(a.output, r, ranks);
            cube->append_spool(part);
            std::filesystem::remove(part);
        }
        cube->finish();
        const double merge_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        log::info("simulate", "merged {} ranks' pulses into the cube in {:.2f} s", ranks, merge_s);
        st.write_s += merge_s;
    });
    st.values = rank == 0 ? cube->values() : 0;
    // Every rank's figures to rank 0, which logs the run's.
    static_assert(std::is_trivially_copyable_v<sim::SimulateStats>);
    const std::vector<std::string> all = World::gather(std::string(reinterpret_cast<const char*>(&st), sizeof st));
    sim::SimulateStats total;
    for (size_t r = 0; r < all.size(); ++r) {
        sim::SimulateStats one;
        std::memcpy(&one, all[r].data(), sizeof one);
        if (r == 0) total = one;
        else total.merge(one);
    }
    return total;
}

int run_simulate_command(const SimulateArgs& a, const GlobalOptions& g) {
    std::optional<LoadedScene> s;
    mpi::World::collectively("simulate (setup)", [&] {
        check_output_path(a.output, g.overwrite);
        std::vector<std::string> extra;
        if (a.photons) {
            if (*a.photons < 1) throw UsageError(fmt::format("--photons {}: must be at least 1", *a.photons));
            extra.push_back("simulation.photons_per_pulse=" + std::to_string(*a.photons));
        }
        s = load_scene_file(a.scene, g, extra);
    });
    const sim::SimConfig& cfg = s->config;
    sim::SimulateStats st;
    if (mpi::World::distributed()) {
        st = simulate_distributed(*s, a, g);
        if (mpi::World::rank() != 0) return 0;
        log::info("simulate", "{} ranks, pulses split by index", mpi::World::size());
    } else {
        Progress progress("simulate", "pulses", cfg.total_pulses(), !g.quiet);
        sim::SimulateOptions opt;
        opt.output = a.output;
        opt.threads = int(g.threads);
        st = sim::run_simulate(cfg, s->doc.dump(), opt, progress);
        progress.finish();
    }
    log::info("simulate", "-> {}", a.output);
    log_simulate_cost("simulate", cfg, st);
    return 0;
}

}  // namespace

CommandSpec simulate_command(GlobalOptions& g) {
    static SimulateArgs a;
    CommandSpec c;
    c.name = "simulate";
    c.summary = "simulate a scene file pulse by pulse into a cube file (expected counts per pixel and bin)";
    c.options = {
        {"scene", "scene file (JSON with comments)", &a.scene, true},
        {"-o,--output", "cube file to write (HDF5)", &a.output, true},
        {"--photons", "photons traced per pulse (overrides simulation.photons_per_pulse)", &a.photons, false},
    };
    c.splits_over_mpi_ranks = true;
    c.run = [&g] { return run_simulate_command(a, g); };
    return c;
}

}  // namespace photongate::app
