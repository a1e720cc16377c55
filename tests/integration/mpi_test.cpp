// photongate under mpirun (Open MPI, DESIGN §9): simulate splits pulses over ranks and the cube
// is the bytes a single process writes, for an even and an uneven split; study splits its points
// and gives the same results; a failure on one rank stops every rank with an error and leaves no
// output; commands that do not split refuse to run on several ranks.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/support/cli_support.h"

namespace {

namespace fs = std::filesystem;
const photongate::test::CliSession cli("mpi");
using photongate::test::CliResult;
using photongate::test::slurp;

// `mpirun -np N photongate ARGS`, bounded in time so a hang is a failure, not a stuck suite.
CliResult mpirun(int ranks, const std::string& args) {
    static int counter = 0;
    const fs::path out = cli.dir() / ("mpi_out" + std::to_string(counter) + ".txt");
    const fs::path err = cli.dir() / ("mpi_err" + std::to_string(counter++) + ".txt");
#ifdef PHOTONGATE_LEAK_CHECK
    // Sanitizer builds: Open MPI unloads its plugins at MPI_Finalize, so what they keep cannot
    // be attributed or suppressed; the ranks run without the leak check (ASan and UBSan stay on;
    // the same code paths are leak-checked in one process by the other tests).
    const std::string env = "ASAN_OPTIONS=alloc_dealloc_mismatch=0:detect_leaks=0 ";
#else
    const std::string env;
#endif
    const std::string cmd = env + "timeout 300 " + std::string(PHOTONGATE_MPIEXEC) +
                            " --allow-run-as-root --oversubscribe -np " + std::to_string(ranks) +
                            " " + PHOTONGATE_BINARY + " " + args + " >" + out.string() + " 2>" +
                            err.string();
    const int status = std::system(cmd.c_str());
    return {WEXITSTATUS(status), slurp(out), slurp(err)};
}

const std::string kSource = PHOTONGATE_SOURCE_DIR;
const std::string kExample = kSource + "/examples/flat_plane/scene.json";

bool any_spool_left(const fs::path& dir) {
    for (const auto& e : fs::directory_iterator(dir))
        if (e.path().string().find(".spool") != std::string::npos) return true;
    return false;
}

TEST(Mpi, SimulateOnTwoAndThreeRanksIsTheOneProcessCube) {
    const fs::path d = cli.dir() / "simulate";
    fs::create_directories(d);
    // 7 pulses: 4 + 3 on two ranks, 3 + 2 + 2 on three.
    const std::string common = kExample + " --photons 20000 --set tasks[0].pulses=7 -q --overwrite";
    ASSERT_EQ(cli.run("simulate " + common + " -o " + (d / "one.h5").string()).exit_code, 0);
    const CliResult two =
        mpirun(2, "simulate " + common + " --threads 1 -o " + (d / "two.h5").string());
    ASSERT_EQ(two.exit_code, 0) << two.err;
    const CliResult three =
        mpirun(3, "simulate " + common + " --threads 1 -o " + (d / "three.h5").string());
    ASSERT_EQ(three.exit_code, 0) << three.err;
    const std::string one = slurp(d / "one.h5");
    ASSERT_GT(one.size(), 10000u);
    EXPECT_TRUE(one == slurp(d / "two.h5")) << "2-rank cube differs from the 1-process cube";
    EXPECT_TRUE(one == slurp(d / "three.h5")) << "3-rank cube differs from the 1-process cube";
    EXPECT_FALSE(any_spool_left(d));
}

TEST(Mpi, OneFailingRankStopsEveryRankAndLeavesNoCube) {
    const fs::path d = cli.dir() / "failing";
    fs::create_directories(d);
    // Rank 1 cannot create its spool (a directory is in the way); rank 0 simulates its share
    // and must then stop too, without renaming its partial cube into place.
    fs::create_directories(d / "cube.h5.rank1of2.spool.partial");
    const CliResult r =
        mpirun(2, "simulate " + kExample + " --photons 2000 --set tasks[0].pulses=4 -q -o " +
                      (d / "cube.h5").string());
    EXPECT_NE(r.exit_code, 0);
    EXPECT_NE(r.err.find("rank 1 of 2: input error"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("another rank failed"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(d / "cube.h5"));
    EXPECT_FALSE(fs::exists(d / "cube.h5.partial"));
}

TEST(Mpi, ConfigErrorIsReportedAndEveryRankExits) {
    const CliResult r =
        mpirun(2, "simulate " + kExample + " --set simulation.photons_per_pulse=-3 -q -o " +
                      (cli.dir() / "bad.h5").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("simulation.photons_per_pulse = -3"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(cli.dir() / "bad.h5"));
}

TEST(Mpi, CommandsThatDoNotSplitRefuseSeveralRanks) {
    const CliResult r = mpirun(2, "info " + kExample);
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("photongate info runs on one process, not on 2 MPI ranks"),
              std::string::npos)
        << r.err;
}

// The pipeline test's small flat survey, two seeds by two detector thresholds.
fs::path write_study(const fs::path& dir) {
    fs::create_directories(dir);
    std::ofstream(dir / "scene.json") << photongate::test::small_flat_survey_scene(kSource);
    std::ofstream(dir / "pipeline.json") << R"({"scene": "scene.json",
  "detector": ")" << kSource << R"(/examples/detectors/linear_waveform.json",
  "dem": {"resolution_m": 2.0, "method": "tin", "all_points": true}})";
    std::ofstream(dir / "study.json") << R"({"pipeline": "pipeline.json",
  "parameters": {"scene.simulation.seed": [3, 4], "detector.threshold_sigma": [5, 7]}})";
    return dir / "study.json";
}

// results.csv up to its photons_per_pulse column: the parameters, status and accuracy figures,
// not the times.
std::string results_without_times(const fs::path& csv) {
    std::istringstream in(slurp(csv));
    std::string line, out;
    size_t keep = 0;
    while (std::getline(in, line)) {
        if (out.empty()) {
            std::istringstream header(line);
            std::string cell;
            while (std::getline(header, cell, ',') && cell != "photons_per_pulse") ++keep;
        }
        std::istringstream row(line);
        std::string cell;
        for (size_t k = 0; k < keep && std::getline(row, cell, ','); ++k) out += cell + ",";
        out += "\n";
    }
    return out;
}

TEST(Mpi, StudyOnTwoRanksGivesTheOneProcessResults) {
    const fs::path d = cli.dir() / "study";
    const fs::path study = write_study(d);
    ASSERT_EQ(cli.run("study " + study.string() + " -o " + (d / "one").string() + " -q").exit_code,
              0);
    const CliResult r =
        mpirun(2, "study " + study.string() + " -o " + (d / "two").string() + " -q");
    ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
    EXPECT_EQ(results_without_times(d / "two" / "results.csv"),
              results_without_times(d / "one" / "results.csv"));
    int computed = 0, cached = 0;
    for (const char* run_dir : {"000", "001", "002", "003"}) {
        EXPECT_TRUE(slurp(d / "one" / "runs" / run_dir / "points.las") ==
                    slurp(d / "two" / "runs" / run_dir / "points.las"))
            << run_dir;
        const auto m = nlohmann::json::parse(slurp(d / "two" / "runs" / run_dir / "manifest.json"));
        const std::string st = m["stages"]["simulate"]["status"];
        computed += st == "computed", cached += st == "cached";
    }
    // Each of the two simulations is computed once, on one rank; the other points link it.
    EXPECT_EQ(computed, 2);
    EXPECT_EQ(cached, 2);
}

}  // namespace
