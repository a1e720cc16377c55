#include "apps/pipeline/distributed_simulate.h"

#include <fmt/format.h>
#include <oneapi/tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <optional>
#include <thread>
#include <type_traits>
#include <vector>

#include "apps/pipeline/mpi_world.h"
#include "sim/core/log.h"
#include "sim/core/progress.h"
#include "sim/cube_writer.h"
#include "sim/pulse_spool.h"

namespace photongate::app {

namespace {

std::filesystem::path part_path(const std::filesystem::path& output, int rank, int ranks,
                                const char* what) {
    return fmt::format("{}.rank{}of{}.{}", output.string(), rank, ranks, what);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

sim::SimulateStats simulate_distributed(const sim::SimConfig& cfg, const std::string& config_json,
                                        const DistributedSimulateOptions& opt) {
    using mpi::World;
    const auto t_start = std::chrono::steady_clock::now();
    const int rank = World::rank(), ranks = World::size();
    const sim::PulseRange share = sim::PulseRange::share(cfg.total_pulses(), rank, ranks);
    const int threads =
        opt.threads > 0
            ? opt.threads
            : std::max(1, int(std::thread::hardware_concurrency()) / World::local_size());
    const std::filesystem::path spool = part_path(opt.output, rank, ranks, "spool");
    const std::filesystem::path chunks = part_path(opt.output, rank, ranks, "chunks");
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
        Progress progress("simulate", "pulses", share.count, opt.progress && rank == 0);
        sink.emplace(spool);
        st = sim::simulate_into(cfg, config_json, threads, progress, *sink, share);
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
        for (int r = 0; r < ranks; ++r) pre.add_file(part_path(opt.output, r, ranks, "chunks"));
        sim::CubeSink cube(opt.output, &pre);
        cube.begin(sink->header(), sink->los_rx(), 1);
        for (int r = 0; r < ranks; ++r) cube.append_spool(part_path(opt.output, r, ranks, "spool"));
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

}  // namespace photongate::app
