#include <fmt/format.h>

#include "apps/command.h"
#include "apps/pipeline/distributed_simulate.h"
#include "apps/pipeline/mpi_world.h"
#include "apps/scene_file.h"
#include "sim/core/error.h"
#include "sim/core/file_lock.h"
#include "sim/core/log.h"
#include "sim/core/progress.h"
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
        st = simulate_distributed(cfg, s->doc.dump(), {a.output, int(g.threads), !g.quiet});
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
