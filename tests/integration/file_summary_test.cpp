// The summaries behind `photongate info` (apps/pipeline/file_summary.h), linked directly (an
// integration test: the cube cases simulate with the binary first):
// a pulse's arrival moments against their closed form (also far from the emission, where a
// one-pass formula loses the spread), a LAS file's counts and bounds against the points
// written, and a cube's summary against the per-pulse figures it streams.
#include "apps/pipeline/file_summary.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <vector>

#include "products/las_io.h"
#include "tests/support/cli_support.h"

namespace photongate::app {
namespace {

// Two spans of one pulse: bins [first, first + length) with the given values.
sim::PulseSpans two_spans(uint32_t first_a, std::vector<float> a, uint32_t first_b,
                          std::vector<float> b) {
    sim::PulseSpans s;
    s.row = {0, 1}, s.col = {0, 0};
    s.first_bin = {first_a, first_b};
    s.length = {uint32_t(a.size()), uint32_t(b.size())};
    s.offset = {0, a.size()};
    s.values = a;
    s.values.insert(s.values.end(), b.begin(), b.end());
    return s;
}

TEST(ArrivalStats, MomentsOfTheBinCentresWeightedByCount) {
    // Bin centres (k + 1/2)·Δ after the gate start: closed form by hand.
    const double delta = 0.1e-9, start = 6.6e-6;
    const sim::PulseSpans s = two_spans(10, {1.0f, 3.0f}, 40, {2.0f});
    double w = 0, wt = 0, wt2 = 0;
    for (auto [k, v] : {std::pair{10, 1.0}, {11, 3.0}, {40, 2.0}}) {
        const double t = start + (k + 0.5) * delta;
        w += v, wt += v * t, wt2 += v * t * t;
    }
    const ArrivalStats a = arrival_stats(s, start, delta);
    EXPECT_DOUBLE_EQ(a.total, 6.0);
    EXPECT_NEAR(a.mean_s, wt / w, 1e-20);  // a dozen ulps of 6.6 µs: both sums round a few times
    // The hand formula loses ~1e-16 · t² / var of relative precision here: 1e-6 is ample.
    EXPECT_NEAR(a.std_s, std::sqrt(wt2 / w - (wt / w) * (wt / w)), 1e-6 * a.std_s);
}

TEST(ArrivalStats, NarrowReturnFarFromTheEmissionKeepsItsSpread) {
    // 500 km: 3.34 ms after emission, 1 ps bins, values 1, 2, 1 → spread √(1/2) ps exactly.
    const double delta = 1e-12, start = 3.34e-3;
    const sim::PulseSpans s = two_spans(1000000, {1.0f, 2.0f, 1.0f}, 0, {});
    const ArrivalStats a = arrival_stats(s, start, delta);
    EXPECT_NEAR(a.std_s, std::sqrt(0.5) * delta, 1e-9 * delta);
    EXPECT_NEAR(a.mean_s, start + 1000001.5 * delta, 1e-18);
}

TEST(ArrivalStats, NoCountsGiveZeros) {
    const ArrivalStats a = arrival_stats(two_spans(3, {0.0f, 0.0f}, 9, {}), 1e-6, 1e-9);
    EXPECT_EQ(a.total, 0.0);
    EXPECT_EQ(a.std_s, 0.0);
}

TEST(LasSummary, CountsClassesReturnsAndBoundsOfThePointsWritten) {
    const std::filesystem::path dir = test::cli_scratch_dir("file_summary_las");
    const std::filesystem::path path = dir / "p.las";
    products::LasWriteOptions o;
    o.crs = "EPSG:32617";
    o.offset = {500000.0, 4760000.0, 0.0};
    {
        products::LasWriter w(path, o);
        for (int i = 0; i < 10; ++i) {
            products::LasPoint p;
            p.x = 500000.0 + i, p.y = 4760000.0 - 2.0 * i, p.z = 300.0 + 0.5 * i;
            p.classification = i < 3 ? 2 : 1;
            p.return_number = i % 2 ? 2 : 1, p.number_of_returns = 2;
            w.write(p);
        }
        w.finish();
    }
    const LasSummary s = summarize_las(path.string());
    EXPECT_EQ(s.points_read, 10u);
    EXPECT_EQ(s.header.point_count, 10u);
    EXPECT_EQ(s.classes.at(2), 3u);
    EXPECT_EQ(s.classes.at(1), 7u);
    EXPECT_EQ(s.returns.at(1), 5u);
    EXPECT_EQ(s.returns.at(2), 5u);
    EXPECT_NEAR(s.min.x, 500000.0, 1e-9);
    EXPECT_NEAR(s.max.x, 500009.0, 1e-9);
    EXPECT_NEAR(s.min.y, 4759982.0, 1e-9);
    EXPECT_NEAR(s.max.z, 304.5, 1e-9);
    const nlohmann::json j = to_json(s);
    EXPECT_EQ(j["crs_epsg"], 32617);
    EXPECT_EQ(j["class_counts"]["2"], 3);
    EXPECT_EQ(j["return_counts"]["2"], 5);
    const std::string t = to_text(s);
    EXPECT_NE(t.find("10 points"), std::string::npos) << t;
    EXPECT_NE(t.find("EPSG:32617"), std::string::npos) << t;
}

TEST(CubeSummary, PoolsThePulsesItStreams) {
    const test::CliSession cli("file_summary_cube");
    const std::filesystem::path cube = cli.flat_plane_cube(3);
    std::vector<CubePulse> seen;
    const CubeSummary s =
        summarize_cube(cube.string(), [&](const CubePulse& p) { seen.push_back(p); });
    ASSERT_EQ(seen.size(), 3u);
    EXPECT_EQ(s.pulses, 3u);
    // The pooled moments are the per-pulse ones merged (law of total variance), by hand.
    double w = 0, wm = 0, wm2 = 0;
    for (size_t i = 0; i < seen.size(); ++i) {
        EXPECT_EQ(seen[i].index, i);
        const ArrivalStats& a = seen[i].arrival;
        ASSERT_GT(a.total, 0.0);
        w += a.total, wm += a.total * a.mean_s;
        wm2 += a.total * (a.std_s * a.std_s + a.mean_s * a.mean_s);
    }
    EXPECT_NEAR(s.arrival.weight(), w, 1e-9 * w);
    EXPECT_NEAR(s.arrival.mean(), wm / w, 1e-15);
    // The hand sum cancels t² ≈ 4.5e-11 s² to get σ² ≈ 2e-19 s²: ~1e-16 · 2e8 = 2e-8 relative.
    EXPECT_NEAR(s.arrival.variance(), wm2 / w - (wm / w) * (wm / w), 1e-6 * s.arrival.variance());
    ASSERT_TRUE(s.footprint_enu.has_value());
    // Flat plane 1000 m below a static platform: the return's range is 1000 m, the footprint
    // at the ground, within the binning (0.1 ns bins: 1.5 cm).
    EXPECT_NEAR(s.footprint_enu->first.z, 0.0, 0.05);
    const nlohmann::json j = to_json(s);
    EXPECT_EQ(j["n_pulses"], 3);
    EXPECT_FALSE(j.contains("pulses"));
    EXPECT_NE(to_text(s, seen).find("3 pulses x 32 x 32 pixels"), std::string::npos);
}

// Bins wider than the return (20 ns bins, a 1 ns pulse at normal incidence): all of a pixel's
// counts fall in one or two bins, so the bin-centre spread is no estimate of the return's; the
// summary says so instead of printing a spread of 0 (the issue found "spread 0.0000 ns").
TEST(CubeSummary, ASpreadNarrowerThanABinIsReportedAsNotResolved) {
    const test::CliSession cli("file_summary_wide_bins");
    const test::CliResult r = cli.run(std::string("simulate ") + PHOTONGATE_SOURCE_DIR +
                                      "/examples/flat_plane/scene.json --photons 2000 --set "
                                      "tasks[0].pulses=2 --set instrument.gate.delta_ns=20 --set "
                                      "instrument.gate.stop_ns=6760 -q --overwrite -o " +
                                      (cli.dir() / "wide.h5").string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::vector<CubePulse> listed;
    const CubeSummary wide = summarize_cube((cli.dir() / "wide.h5").string(),
                                            [&](const CubePulse& p) { listed.push_back(p); });
    ASSERT_GT(wide.arrival.weight(), 0.0);
    EXPECT_LT(wide.arrival.std_dev(), 20e-9 / std::sqrt(12.0));
    EXPECT_FALSE(wide.arrival_spread_resolved());
    EXPECT_EQ(to_json(wide)["arrival_std_resolved"], false);
    const std::string text = to_text(wide, listed);
    EXPECT_NE(text.find("spread not resolved"), std::string::npos) << text;
    EXPECT_NE(text.find("< bin"), std::string::npos) << text;        // each pulse's row too
    EXPECT_EQ(text.find("more pulses"), std::string::npos) << text;  // both listed
    EXPECT_NE(to_text(wide, {listed[0]}).find("... 1 more pulses"), std::string::npos);
    // The example's own 0.1 ns bins resolve its 0.43 ns pulse.
    const CubeSummary fine = summarize_cube(cli.flat_plane_cube(1).string());
    EXPECT_TRUE(fine.arrival_spread_resolved());
    EXPECT_EQ(to_json(fine)["arrival_std_resolved"], true);
}

}  // namespace
}  // namespace photongate::app
