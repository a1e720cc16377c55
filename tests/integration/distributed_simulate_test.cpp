// The simulate stage's MPI path (apps/pipeline/distributed_simulate.h), linked directly: on one
// process it is the spool, the chunks compressed from it and rank 0's merge, with one share.
// The cube it writes must be the bytes run_simulate writes for the same scene, and the scratch
// files beside the output must be gone afterwards.
#include "apps/pipeline/distributed_simulate.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "sim/core/config.h"
#include "sim/core/log.h"
#include "sim/core/progress.h"
#include "tests/support/cli_support.h"

namespace photongate::app {
namespace {

namespace fs = std::filesystem;

TEST(DistributedSimulate, OneProcessWritesTheCubeRunSimulateWrites) {
    const fs::path dir = test::cli_scratch_dir("distributed_simulate");
    ConfigDocument doc = ConfigDocument::load(std::string(PHOTONGATE_SOURCE_DIR) +
                                              "/examples/flat_plane/scene.json");
    // Enough pulses for several cube chunks, so the merge has precompressed chunks to take.
    doc.apply_override("tasks[0].pulses=24");
    doc.apply_override("simulation.photons_per_pulse=4000");
    const sim::SimConfig cfg = sim::read_sim_config(doc.root());
    doc.finish();

    sim::SimulateOptions plain;
    plain.output = dir / "plain.h5";
    plain.threads = 2;
    plain.journal = false;
    Progress quiet;
    sim::run_simulate(cfg, doc.dump(), plain, quiet);

    const fs::path output = dir / "distributed.h5";
    log::configure(log::Level::kInfo);
    testing::internal::CaptureStderr();
    const sim::SimulateStats st = simulate_distributed(cfg, doc.dump(), {output, 2, false});
    const std::string log_text = testing::internal::GetCapturedStderr();
    log::configure(log::Level::kWarn);
    // "merged 1 ranks' shares into the cube in 0.01 s (N chunks compressed by the ranks, M
    // across their edges here)": the merge took the share's own chunks.
    const size_t at = log_text.find("s (", log_text.find("merged"));
    ASSERT_NE(at, std::string::npos) << log_text;
    EXPECT_GT(std::stoi(log_text.substr(at + 3)), 0) << log_text;
    EXPECT_EQ(st.pulses, 24u);
    EXPECT_GT(st.values, 0u);
    EXPECT_EQ(test::slurp(output), test::slurp(plain.output));
    for (const char* scratch : {".rank0of1.spool", ".rank0of1.chunks"})
        EXPECT_FALSE(fs::exists(output.string() + scratch)) << scratch;
}

}  // namespace
}  // namespace photongate::app
