// The pipeline library (apps/pipeline) linked directly, without the command line: the stage keys
// of Pipeline::load (an edited section changes its stage's key and every key downstream, and
// nothing upstream), and the study's Pareto front.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "apps/pipeline/pipeline.h"
#include "apps/pipeline/study.h"
#include "sim/core/error.h"

namespace photongate::app {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr StageId kStages[] = {StageId::kSimulate, StageId::kDetect, StageId::kPoints,
                               StageId::kDem, StageId::kCompare};

std::vector<std::string> keys_with(const std::vector<std::string>& sets,
                                   std::optional<int64_t> seed = std::nullopt) {
    const std::filesystem::path file =
        std::filesystem::path(PHOTONGATE_SOURCE_DIR) / "examples" / "study" / "pipeline.json";
    const Pipeline p = Pipeline::load(file, sets, seed);
    std::vector<std::string> k;
    for (StageId s : kStages) k.push_back(p.key(s));
    return k;
}

// The first stage whose key differs from the base's; every later key must differ too.
void expect_changes_from(const std::vector<std::string>& base,
                         const std::vector<std::string>& edited, size_t first,
                         const std::string& what) {
    for (size_t i = 0; i < base.size(); ++i) {
        if (i < first)
            EXPECT_EQ(edited[i], base[i]) << what << ": " << stage_name(kStages[i]) << " changed";
        else
            EXPECT_NE(edited[i], base[i])
                << what << ": " << stage_name(kStages[i]) << " kept its key";
    }
}

TEST(PipelineKeys, AnEditedSectionChangesItsStageAndEveryStageDownstreamOnly) {
    const auto base = keys_with({});
    EXPECT_EQ(keys_with({}), base) << "the same file gives the same keys";
    for (const auto& k : base) EXPECT_EQ(k.size(), 64u);  // SHA-256 hex
    expect_changes_from(base, keys_with({"scene.simulation.photons_per_pulse=2000"}), 0, "scene");
    expect_changes_from(base, keys_with({"detector.thermal_noise_electrons=30"}), 1, "detector");
    expect_changes_from(base, keys_with({"points.signal_only=true"}), 2, "points");
    expect_changes_from(base, keys_with({"dem.resolution_m=1.0"}), 3, "dem");
    expect_changes_from(base, keys_with({"compare.figures=svg"}), 4, "compare.figures");
    expect_changes_from(base, keys_with({}, 7), 0, "seed");
}

TEST(PipelineKeys, BadSectionValuesAreConfigErrorsNamingTheKey) {
    try {
        keys_with({"compare.figures=svgz"});
        FAIL() << "expected a ConfigError";
    } catch (const ConfigError& e) {
        EXPECT_NE(std::string(e.what()).find("compare.figures"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("svgz"), std::string::npos) << e.what();
    }
}

TEST(ParetoFront, KeepsOnlyNonDominatedPointsSortedByX) {
    //                       0    1    2    3    4    5
    const std::vector<double> x{3.0, 1.0, 2.0, 4.0, 2.5, 5.0};
    const std::vector<double> y{1.0, 5.0, 2.0, 0.5, 3.0, 0.5};
    // 4 is dominated by 2; 5 by 3 (equal y, larger x).
    EXPECT_EQ(pareto_front(x, y), (std::vector<size_t>{1, 2, 0, 3}));
}

TEST(ParetoFront, TiesInOneCoordinateKeepTheBetterOther) {
    const std::vector<double> x{1.0, 1.0, 2.0, 0.5};
    const std::vector<double> y{3.0, 2.0, 2.0, 4.0};
    // Same x: the lower y (1) wins over 0; same y: the lower x (1) wins over 2.
    EXPECT_EQ(pareto_front(x, y), (std::vector<size_t>{3, 1}));
}

TEST(ParetoFront, ExactDuplicatesOnTheFrontAreAllKept) {
    const std::vector<double> x{2.0, 1.0, 2.0, 1.0, 3.0};
    const std::vector<double> y{1.0, 2.0, 1.0, 2.0, 1.0};
    EXPECT_EQ(pareto_front(x, y), (std::vector<size_t>{1, 3, 0, 2}));
}

TEST(ParetoFront, SingleEmptyAndNanInputs) {
    const std::vector<double> one{7.0};
    EXPECT_EQ(pareto_front(one, one), (std::vector<size_t>{0}));
    EXPECT_TRUE(pareto_front({}, {}).empty());
    const std::vector<double> x{kNan, 2.0, 1.0}, y{0.0, 1.0, kNan};
    EXPECT_EQ(pareto_front(x, y), (std::vector<size_t>{1}));
}

TEST(ParetoFront, OneDominatingPointLeavesOnlyItself) {
    const std::vector<double> x{1.0, 2.0, 3.0, 0.0}, y{1.0, 2.0, 3.0, 0.0};
    EXPECT_EQ(pareto_front(x, y), (std::vector<size_t>{3}));
}

}  // namespace
}  // namespace photongate::app
