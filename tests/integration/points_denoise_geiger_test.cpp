// photongate points --denoise-auto end to end on a small Geiger simulation: the flat plane at
// 1000 m seen by the 32×32 GmAPD preset for 40 static pulses, with the dark count rate raised
// so that thousands of noise points fill the 150 ns gate. The model's expected noise count and
// its predicted survival of isolated uncorrelated noise are checked against the truth labels.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tests/support/cli_support.h"

namespace {

namespace fs = std::filesystem;
const photongate::test::CliSession cli("denoise");

using photongate::test::slurp;
using Result = photongate::test::CliResult;

const std::string kSrc = PHOTONGATE_SOURCE_DIR;

struct Case {
    double dark_hz, crosstalk, target;
};

class PointsDenoiseGeiger : public ::testing::TestWithParam<Case> {};

TEST_P(PointsDenoiseGeiger, MeasuredNoiseSurvivalAgreesWithThePrediction) {
    const Case c = GetParam();
    const std::string tag =
        std::to_string(int(c.dark_hz / 1e5)) + "_" + std::to_string(int(c.crosstalk * 100));
    const fs::path det = cli.dir() / ("det_" + tag + ".h5"),
                   las = cli.dir() / ("p_" + tag + ".las");
    ASSERT_EQ(cli.run("detect " + cli.flat_plane_cube(40).string() + " --detector " + kSrc +
                      "/examples/detectors/gmapd_32x32.json --set dark_count_rate_hz=" +
                      std::to_string(c.dark_hz) + " --set crosstalk_probability=" +
                      std::to_string(c.crosstalk) + " -q --overwrite -o " + det.string())
                  .exit_code,
              0);
    const Result r =
        cli.run("points " + det.string() + " --denoise-auto --denoise-target-survival " +
                std::to_string(c.target) + " -q --overwrite -o " + las.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json side = nlohmann::json::parse(slurp(las.string() + ".json"));
    ASSERT_EQ(side["filters"].size(), 1u);
    const nlohmann::json& f = side["filters"][0];
    EXPECT_EQ(f["type"], "density_noise_auto");
    const nlohmann::json& u = f["uncorrelated_noise"];
    // 1. Expected uncorrelated noise detections (Σ ν · armed time) vs the dark + background
    //    labels: the difference is a martingale of variance ≈ the expectation (Poisson).
    const double expected = f["predicted_noise_detections"], counted = u["count"];
    ASSERT_GT(counted, 3000);
    EXPECT_NEAR(counted, expected, 4 * std::sqrt(expected));
    // 2. Isolated uncorrelated noise (no signal point within r): survivors vs Σ S_i. A survivor
    //    has ≥ K noise neighbours that then survive with it, so survivors come in groups of up to
    //    K_max + 1: σ² = (K_max + 1) · Σ S_i(1 − S_i).
    const double n_iso = u["isolated_count"], measured = u["isolated_survival_measured"],
                 predicted = u["isolated_survival_predicted"];
    const double sigma_bin = u["isolated_survivors_predicted_sigma_binomial"];
    const int k_max = f["min_neighbors"]["max"];
    const double sigma = std::sqrt(k_max + 1.0) * sigma_bin;
    ASSERT_GT(predicted * n_iso, 20);
    EXPECT_NEAR(measured * n_iso, predicted * n_iso, 4 * sigma)
        << "measured " << measured << " predicted " << predicted << " of " << n_iso << ", K max "
        << k_max;
    // The design target holds per point, so the predicted survival is at most the target.
    EXPECT_LE(predicted, c.target);
    // 3. The label-free prediction (noise drawn from the model) describes the same points.
    const double free_space = f["predicted_noise_survival"];
    const double n_sample = f["predicted_noise_survival_sample"];
    EXPECT_NEAR(free_space, predicted,
                4 * std::sqrt(k_max + 1.0) * std::sqrt(predicted * (1 - predicted) / n_sample) +
                    4 * sigma / n_iso);
    // 4. Precision and recall are reported for all noise and for dark + background; the file's
    //    own processing record carries the same filter.
    for (const char* key : {"precision_vs_truth", "recall_vs_truth"}) {
        EXPECT_GE(double(f[key]), 0.0);
        EXPECT_LE(double(f[key]), 1.0);
        EXPECT_GE(double(u[key]), 0.0);
        EXPECT_LE(double(u[key]), 1.0);
    }
    EXPECT_GT(double(u["recall_vs_truth"]),
              1 - c.target - 0.05);  // a few % lie next to the surface
    EXPECT_NE(slurp(las).find("density_noise_auto"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(Rates, PointsDenoiseGeiger,
                         ::testing::Values(Case{5e6, 0.01, 0.05}, Case{2e6, 0.05, 0.01}),
                         [](const ::testing::TestParamInfo<Case>& i) {
                             return "dark" + std::to_string(int(i.param.dark_hz / 1e6)) +
                                    "MHz_crosstalk" + std::to_string(int(i.param.crosstalk * 100)) +
                                    "pct";
                         });

TEST(PointsDenoiseCli, AutoExcludesAManualRadiusAndNeedsGeigerData) {
    const fs::path det = cli.dir() / "det_cli.h5", lin = cli.dir() / "lin.h5",
                   las = cli.dir() / "cli.las";
    ASSERT_EQ(cli.run("detect " + cli.flat_plane_cube(40).string() + " --detector " + kSrc +
                      "/examples/detectors/gmapd_32x32.json -q --overwrite -o " + det.string())
                  .exit_code,
              0);
    Result r = cli.run("points " + det.string() +
                       " --denoise-auto --denoise-radius 1 -q --overwrite -o " + las.string());
    EXPECT_EQ(r.exit_code, 1);
    // The flag is the points section's key (--denoise-radius-m = denoise.radius_m): the message
    // names the key and why.
    EXPECT_NE(r.err.find("denoise.radius_m"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("is not used with \"auto\": true"), std::string::npos) << r.err;
    r = cli.run("points " + det.string() +
                " --denoise-auto --denoise-target-survival 0.7 -q --overwrite -o " + las.string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("(0, 0.5]"), std::string::npos) << r.err;
    ASSERT_EQ(cli.run("detect " + cli.flat_plane_cube(40).string() + " --detector " + kSrc +
                      "/examples/detectors/linear_waveform.json -q --overwrite -o " + lin.string())
                  .exit_code,
              0);
    r = cli.run("points " + lin.string() + " --denoise-auto -q --overwrite -o " + las.string());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("Geiger"), std::string::npos) << r.err;
}

}  // namespace

namespace {

// The points flags are the pipeline's points keys, read by the same reader: the flag, its older
// alias and --set of the key give the same file, and a bad value is refused naming the key.
TEST(PointsFlags, AreThePointsSectionsKeys) {
    const fs::path det = cli.dir() / "det_flags.h5";
    ASSERT_EQ(cli.run("detect " + cli.flat_plane_cube(40).string() + " --detector " + kSrc +
                      "/examples/detectors/gmapd_32x32.json -q --overwrite -o " + det.string())
                  .exit_code,
              0);
    const std::string base = "points " + det.string() + " -q --overwrite ";
    const fs::path a = cli.dir() / "flags_a.las", b = cli.dir() / "flags_b.las",
                   c = cli.dir() / "flags_c.las";
    Result r = cli.run(base +
                       "--ground-cell-m 2 --ground-slope 0.5 --denoise-radius-m 1.5 "
                       "--denoise-min-neighbors 3 -o " +
                       a.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = cli.run(base +
                "--ground-cell 2 --ground-slope 0.5 --denoise-radius 1.5 "
                "--denoise-min-neighbors 3 -o " +
                b.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = cli.run(base +
                "--set points.ground.cell_m=2 --set ground.slope=0.5 --set denoise.radius_m=1.5 "
                "--set denoise.min_neighbors=3 -o " +
                c.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string las_a = slurp(a);
    EXPECT_GT(las_a.size(), 1000u);
    EXPECT_EQ(slurp(b), las_a);
    EXPECT_EQ(slurp(c), las_a);
    EXPECT_NE(las_a.find("approximate_progressive_morphological"), std::string::npos)
        << "a --ground-* flag turns the ground filter on";
    // The pipeline reader's ranges and messages.
    r = cli.run(base + "--ground-slope 0 -o " + (cli.dir() / "flags_bad.las").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("ground.slope = 0"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("(0, 100]"), std::string::npos) << r.err;
    r = cli.run(base + "--set ground.cel_m=2 -o " + (cli.dir() / "flags_bad.las").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("unknown key"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("cell_m"), std::string::npos) << r.err;
}

}  // namespace
