#include <fmt/format.h>
#include <oneapi/tbb/global_control.h>

#include <chrono>
#include <cstring>
#include <thread>
#include <type_traits>

#include "apps/command.h"
#include "apps/pipeline/mpi_world.h"
#include "apps/scene_file.h"
#include "sim/core/error.h"
#include "sim/core/file_lock.h"
#include "sim/core/log.h"
#include "sim/core/progress.h"
#include "sim/cube_writer.h"
#include "sim/pulse_spool.h"
#include "sim/sim_stage.h"

namespace photongate::app {

void log_simulate_cost(const char* stage, const sim::SimConfig& cfg, const sim::SimulateStats& st) {
    log::info(stage, "{} pulses, {} photons/pulse, {} triangles, {} spans, {} values", st.pulses,
              cfg.simulation.photons_per_pulse, st.triangles, st.spans, st.values);
    log::info(
        stage,
        "photons: {} stored of {} launched ({} escaped, {} absorbed, {} dropped after the gate)",
        st.forward.stored, st.forward.launched, st.forward.escaped, st.forward.absorbed,
        st.forward.dropped_late);
    log::info(stage, "total expected counts {:.6g} photons ({:.6g} per pulse)", st.total_counts,
              st.total_counts / std::max<uint64_t>(1, st.pulses));
    const double run_s = std::max(1e-9, st.wall_s - st.setup_s);
    const char* estimator =
        cfg.simulation.estimator == sim::Estimator::kPhotonMap ? "photon_map" : "direct_indirect";
    log::info(stage, "estimator {}: {} photon passes{}", estimator, st.photon_passes,
              st.photon_passes == 0 && cfg.simulation.estimator == sim::Estimator::kDirectIndirect
                  ? " (nothing can bounce twice: planar scene or max_bounces 1)"
                  : "");
    if (cfg.simulation.estimator == sim::Estimator::kDirectIndirect && st.photon_passes > 0)
        log::info(stage,
                  "indirect pass skipped on {} of {} pulses (pilot upper bound on the indirect "
                  "share: largest {:.3g}, "
                  "mean {:.3g}; min_share {:g})",
                  st.indirect_skipped, st.pulses, st.indirect_skipped_bound_max,
                  st.indirect_skipped ? st.indirect_skipped_bound_sum / st.indirect_skipped : 0.0,
                  cfg.simulation.indirect.min_share);
    // Cost model: rays of every kind, per second of the run, and the thread-seconds per phase.
    const uint64_t rays = st.forward.rays + st.capture.samples + st.capture.shadow_rays;
    log::info(stage,
              "wall {:.2f} s (setup {:.2f} s, write {:.2f} s); {:.3g} pulses/s, {:.3g} photons/s, "
              "{:.3g} rays/s "
              "({} photon, {} pixel-sample, {} shadow), {:.3g} gathers/s, {:.3g} direct samples/s",
              st.wall_s, st.setup_s, st.write_s, st.pulses / run_s, st.forward.launched / run_s,
              rays / run_s, st.forward.rays, st.capture.samples, st.capture.shadow_rays,
              double(st.capture.gathers) / run_s, st.capture.direct_contributions / run_s);
    if (st.capture.atmosphere_steps > 0)
        log::info(stage, "atmosphere (Measures equation): {} range steps, {:.3g} per pulse",
                  st.capture.atmosphere_steps,
                  double(st.capture.atmosphere_steps) / std::max<uint64_t>(1, st.pulses));
    if (st.capture.media_steps > 0 || st.capture.volume_gathers > 0 || st.forward.volume_stored > 0)
        log::info(stage,
                  "media: {} single-scattering steps ({:.3g} per pulse), {} volume photons stored, "
                  "{} volume gathers",
                  st.capture.media_steps,
                  double(st.capture.media_steps) / std::max<uint64_t>(1, st.pulses),
                  st.forward.volume_stored, st.capture.volume_gathers);
    log::info(stage,
              "thread-seconds: shoot {:.2f}, build {:.2f}, capture {:.2f} (of which binning "
              "{:.2f}), write {:.2f}; "
              "per pulse {:.2f} us; peak memory {:.0f} MiB",
              st.shoot_s, st.build_s, st.capture.gather_s, st.capture.binning_s, st.write_s,
              1e6 * run_s / std::max<uint64_t>(1, st.pulses), peak_memory_bytes() / 1048576.0);
}

namespace {

struct SimulateArgs {
    std::string scene, output;
    std::optional<int64_t> photons;
    ResumeFlags journal;
    std::vector<OptionSpec> options() {
        std::vector<OptionSpec> o = {
            {"scene", "scene file (JSON with comments)", &scene, true},
            {"-o,--output", "cube file to write (HDF5)", &output, true},
            {"--photons", "photons traced per pulse (overrides simulation.photons_per_pulse)",
             &photons, false},
        };
        for (OptionSpec& r : resume_options(&journal, "OUTPUT")) o.push_back(r);
        return o;
    }
};

std::filesystem::path part_path(const std::string& output, int rank, int ranks, const char* what) {
    return fmt::format("{}.rank{}of{}.{}", output, rank, ranks, what);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// `mpirun -np N photongate simulate`: rank r simulates share r of the pulses (contiguous, by
// index) into a spool file next to the output (the directory must be shared by the ranks, as
// on any cluster file system); once every rank knows where its spans and values start in the
// cube, each compresses the cube chunks that lie inside its share; rank 0 then writes the cube
// from the spools, taking those chunks instead of compressing them again (only the chunks
// across share edges are compressed there). The cube is the bytes a one-process run writes.
sim::SimulateStats simulate_distributed(const LoadedScene& s, const SimulateArgs& a,
                                        const GlobalOptions& g) {
    using mpi::World;
    const auto t_start = std::chrono::steady_clock::now();
    const int rank = World::rank(), ranks = World::size();
    const sim::SimConfig& cfg = s.config;
    const sim::PulseRange share = sim::PulseRange::share(cfg.total_pulses(), rank, ranks);
    const int threads =
        g.threads > 0 ? int(g.threads)
                      : std::max(1, int(std::thread::hardware_concurrency()) / World::local_size());
    const std::filesystem::path spool = part_path(a.output, rank, ranks, "spool");
    const std::filesystem::path chunks = part_path(a.output, rank, ranks, "chunks");
    // Every rank's scratch goes when the command ends, after rank 0 has merged (or failed).
    struct Scratch {
        std::filesystem::path spool, chunks;
        ~Scratch() {
            std::error_code ec;
            std::filesystem::remove(spool, ec), std::filesystem::remove(chunks, ec);
        }
    } scratch{spool, chunks};
    std::optional<sim::SpoolSink> sink;
    sim::SimulateStats st;
    // Each rank's time in each phase (simulate its share, compress its chunks), for the log.
    std::vector<double> phase_s(size_t(2 * ranks), 0.0);
    World::collectively("simulate", [&] {
        Progress progress("simulate", "pulses", share.count, !g.quiet && rank == 0);
        sink.emplace(spool);
        st = sim::simulate_into(cfg, s.doc.dump(), threads, progress, *sink, share);
        progress.finish();
        phase_s[size_t(2 * rank)] = seconds_since(t_start);
    });
    // Where each rank's rows start in the cube: after every earlier rank's spans and values.
    std::vector<int64_t> counts(size_t(2 * ranks), 0);
    counts[size_t(2 * rank)] = int64_t(sink->spans()),
                      counts[size_t(2 * rank + 1)] = int64_t(sink->values());
    World::sum(counts);
    uint64_t spans_before = 0, values_before = 0;
    for (int r = 0; r < rank; ++r)
        spans_before += uint64_t(counts[size_t(2 * r)]),
            values_before += uint64_t(counts[size_t(2 * r + 1)]);
    World::collectively("simulate (compress)", [&] {
        const auto t0 = std::chrono::steady_clock::now();
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
        sim::compress_spool_chunks(spool, sink->header(), spans_before, values_before, chunks);
        st.write_s += seconds_since(t0);
        phase_s[size_t(2 * rank + 1)] = seconds_since(t0);
    });
    World::sum(phase_s);
    if (rank == 0) {
        double sim_max = 0, sim_min = 1e300, zip_max = 0;
        for (int r = 0; r < ranks; ++r) {
            sim_max = std::max(sim_max, phase_s[size_t(2 * r)]),
            sim_min = std::min(sim_min, phase_s[size_t(2 * r)]);
            zip_max = std::max(zip_max, phase_s[size_t(2 * r + 1)]);
        }
        log::info("simulate",
                  "{} ranks of {} threads: shares simulated in {:.2f}-{:.2f} s (with set-up), "
                  "their chunks "
                  "compressed in up to {:.2f} s",
                  ranks, threads, sim_min, sim_max, zip_max);
    }
    World::collectively("simulate (merge)", [&] {
        if (rank != 0) return;
        const auto t0 = std::chrono::steady_clock::now();
        sim::PrecompressedChunks pre;
        for (int r = 0; r < ranks; ++r) pre.add_file(part_path(a.output, r, ranks, "chunks"));
        sim::CubeSink cube(a.output, &pre);
        cube.begin(sink->header(), sink->los_rx(), 1);
        for (int r = 0; r < ranks; ++r) cube.append_spool(part_path(a.output, r, ranks, "spool"));
        cube.finish();
        const double merge_s = seconds_since(t0);
        log::info("simulate",
                  "merged {} ranks' shares into the cube in {:.2f} s ({} chunks compressed by the "
                  "ranks, {} "
                  "across their edges here)",
                  ranks, merge_s, cube.writer()->chunks_reused(),
                  cube.writer()->chunks_compressed());
        st.write_s += merge_s;
        st.values = cube.values();
        st.wall_s = seconds_since(t_start);  // the run's, to the merged cube
    });
    // Every rank's figures to rank 0, which logs the run's.
    static_assert(std::is_trivially_copyable_v<sim::SimulateStats>);
    const std::vector<std::string> all =
        World::gather(std::string(reinterpret_cast<const char*>(&st), sizeof st));
    sim::SimulateStats total;
    for (size_t r = 0; r < all.size(); ++r) {
        sim::SimulateStats one;
        std::memcpy(&one, all[r].data(), sizeof one);
        if (r == 0)
            total = one;
        else
            total.merge(one);
    }
    return total;
}

int run_simulate_command(const SimulateArgs& a, const GlobalOptions& g) {
    std::optional<LoadedScene> s;
    std::optional<FileLock> lock;  // one writer per output (under MPI, rank 0 writes it)
    mpi::World::collectively("simulate (setup)", [&] {
        check_output_path(a.output, g.overwrite, {a.scene});
        if (mpi::World::rank() == 0)
            a.journal.mode(a.output, g.overwrite);  // a usage error before any work
        if (a.journal.resume && mpi::World::distributed())
            throw UsageError("--resume continues a run of one process; under MPI start over");
        if (mpi::World::rank() == 0) lock.emplace(a.output + ".lock", a.output, true);
        std::vector<std::string> extra;
        if (a.photons) {
            if (*a.photons < 1)
                throw UsageError(fmt::format("--photons {}: must be at least 1", *a.photons));
            extra.push_back("simulation.photons_per_pulse=" + std::to_string(*a.photons));
        }
        s = load_scene_file(a.scene, g, extra);
        check_output_not_an_input(a.output, s->doc.paths_read());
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
        opt.resume = a.journal.resume ? ResumeMode::kContinue : ResumeMode::kStartOver;
        opt.journal = !a.journal.no_journal;
        opt.input_files = files_identity(s->doc.paths_read());
        st = sim::run_simulate(cfg, s->doc.dump(), opt, progress);
        progress.finish();
    }
    log::info("simulate", "-> {}", a.output);
    if (st.resumed > 0)
        log::info("simulate",
                  "{} pulses from the resume journal, {} simulated now (the figures "
                  "below are this run's)",
                  st.resumed, st.pulses);
    log_simulate_cost("simulate", cfg, st);
    return 0;
}

}  // namespace

CommandSpec simulate_command(GlobalOptions& g) {
    CommandSpec c = command_spec<SimulateArgs>(
        "simulate",
        "simulate a scene file pulse by pulse into a cube file (expected counts per pixel and bin)",
        g, run_simulate_command);
    c.splits_over_mpi_ranks = true;
    return c;
}

}  // namespace photongate::app
