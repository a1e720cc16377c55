// The demo (hills and buildings, examples/demo) with the calibrated receiver (issue 10): what is
// left in the DEM bias is the navigation error the run realised (the manifest's reported − true
// body height), plus, in Geiger mode, the first-photon term the error budget computes, or
// nothing more with the first-photon correction on; and the budget's prediction for this run on
// its own terrain is within 15 % of the measured RMSEz. The tolerances are the targets:
// what they leave room for (noise points, the ground filter's misclassification, the spread
// estimate of μ in saturated pixels) is not modelled, so no tighter statistical bound exists.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "products/las_io.h"
#include "products/raster_io_raster.h"
#include "tests/support/cli_support.h"

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

const std::string kSource = PHOTONGATE_SOURCE_DIR;

struct DemoRun {
    double bias_m, rmse_m, nav_up_m, budget_area_bias_m, this_run_rmse_m;
};

DemoRun run_demo(const std::string& pipeline, const std::string& tag, const std::string& sets) {
    const fs::path dir = photongate::test::cli_scratch_dir("demo_calibration");
    const fs::path out = dir / tag;
    const auto r = photongate::test::run_cli(
        "run " + kSource + "/examples/demo/" + pipeline + " -o " + out.string() + " --cache " +
            (dir / "cache").string() + " -q --threads 2 " + sets,
        dir);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const json m = json::parse(photongate::test::slurp(out / "manifest.json"));
    const json rep = json::parse(photongate::test::slurp(out / "report" / "report.json"));
    DemoRun d;
    d.bias_m = rep["bias_m"].get<double>();
    d.rmse_m = rep["rmse_m"].get<double>();
    d.nav_up_m = m["navigation_error_realised"]["mean_enu_m"][2].get<double>();
    d.budget_area_bias_m = m["error_budget"]["area_weighted_bias_m"].get<double>();
    d.this_run_rmse_m = m["error_budget"]["this_run"]["predicted_rmse_m"].get<double>();
    EXPECT_EQ(m["range_calibration"]["method"],
              pipeline == "pipeline_linear.json" ? "t0_walk" : "t0");
    std::printf(
        "%s: DEM bias %+.4f m, navigation up %+.4f m, budget area-weighted ranging bias %+.4f m; "
        "RMSEz %.4f m "
        "measured, %.4f m predicted for this run\n",
        tag.c_str(), d.bias_m, d.nav_up_m, d.budget_area_bias_m, d.rmse_m, d.this_run_rmse_m);
    return d;
}

// Mean height error of the ground points (class 2) against the truth DEM, sampled bilinearly.
double ground_point_bias_m(const fs::path& las, const fs::path& truth_tif) {
    photongate::products::LasReader r(las);
    const photongate::products::Raster t = photongate::products::read_raster(truth_tif.string());
    const auto& gt = t.geotransform;
    double sum = 0;
    uint64_t n = 0;
    photongate::products::LasPoint p;
    while (r.read(p)) {
        if (p.classification != 2) continue;
        const double c = (p.x - gt[0]) / gt[1] - 0.5, rr = (p.y - gt[3]) / gt[5] - 0.5;
        const int c0 = int(std::floor(c)), r0 = int(std::floor(rr));
        if (c0 < 0 || r0 < 0 || c0 + 1 >= t.width || r0 + 1 >= t.height) continue;
        const double a = c - c0, b = rr - r0;
        auto v = [&](int cc, int rw) {
            return t.values[size_t(rw) * size_t(t.width) + size_t(cc)];
        };
        const double z = (1 - b) * ((1 - a) * v(c0, r0) + a * v(c0 + 1, r0)) +
                         b * ((1 - a) * v(c0, r0 + 1) + a * v(c0 + 1, r0 + 1));
        if (!std::isfinite(z)) continue;
        sum += p.z - z, ++n;
    }
    return n ? sum / double(n) : std::nan("");
}

TEST(DemoCalibration, LinearBiasIsTheNavigationErrorAndTheBudgetPredictsTheRun) {
    const DemoRun d = run_demo("pipeline_linear.json", "linear", "");
    // The calibrated points: their mean height error is the navigation error (the budget puts
    // the footprint-widening walk at +0.5 cm here).
    const fs::path out = photongate::test::cli_scratch_dir("demo_calibration") / "linear";
    const double points =
        ground_point_bias_m(out / "points.las", kSource + "/examples/hills/hills_dem.tif");
    std::printf("linear: ground points' mean error %+.4f m\n", points);
    EXPECT_NEAR(points, d.nav_up_m, 0.01);
    // The DEM: issue 10's target is |bias − navigation| ≤ 2 cm. With the amplitude-only table it
    // was −2.2 cm: the TIN weights the array's edge pixels more (they lie at the clusters'
    // borders), and their near-threshold and slope-widened returns keep a walk a table indexed
    // by amplitude alone cannot remove. The width term takes most of it: −1.4 cm.
    EXPECT_NEAR(d.bias_m, d.nav_up_m, 0.02);
    // And the budget's prediction for this run.
    EXPECT_NEAR(d.this_run_rmse_m, d.rmse_m, 0.15 * d.rmse_m);
}

TEST(DemoCalibration, GeigerBiasIsNavigationPlusFirstPhotonAndTheCorrectionRemovesIt) {
    const DemoRun raw = run_demo("pipeline_geiger.json", "geiger", "");
    // The first-photon term is positive and large at this flux (~70 photoelectrons a pixel).
    EXPECT_GT(raw.budget_area_bias_m, 0.1);
    EXPECT_NEAR(raw.bias_m, raw.nav_up_m + raw.budget_area_bias_m, 0.01);
    EXPECT_NEAR(raw.this_run_rmse_m, raw.rmse_m, 0.15 * raw.rmse_m);
    const DemoRun fixed = run_demo("pipeline_geiger.json", "geiger_corrected",
                                   "--set points.first_photon_correction=true");
    EXPECT_NEAR(fixed.bias_m, fixed.nav_up_m, 0.02);
    EXPECT_NEAR(fixed.this_run_rmse_m, fixed.rmse_m, 0.15 * fixed.rmse_m);
}

}  // namespace
