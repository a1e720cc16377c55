// The error budget against a measured flat-terrain RMSEz, and photongate replicate on the shared
// real LAS files (tests/data/real, and ../shared/data/real for the files the project cannot carry;
// skipped, saying which, when absent).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>

#include "products/las_io.h"
#include "tests/support/cli_support.h"
#include "tests/support/test_support.h"

namespace {

namespace fs = std::filesystem;
const photongate::test::CliSession cli("budget");
using photongate::test::read_json;
using json = nlohmann::json;

using photongate::test::slurp;
using RunResult = photongate::test::CliResult;

const std::string kSource = PHOTONGATE_SOURCE_DIR;

// Flat terrain, white navigation errors: the measured RMSEz must fall in the budget's band,
// widened by 3 standard errors of the difference of two RMSEs each estimated from N
// independent errors (N = pulses, the smallest independent unit: navigation errors are shared
// by a pulse's pixels), se(RMSE) ≈ RMSE / √(2N): the measured one, and the prediction, which
// grids its error fields on one random realisation of which pixel-pulses give a point (drawn
// with their detection probabilities), so it carries a sampling error of the same size.
void expect_in_band(const std::string& detector, const std::string& sets) {
    const std::string out =
        (cli.dir() / ("flat_" + std::to_string(std::hash<std::string>()(detector + sets))))
            .string();
    const RunResult r =
        cli.run("run " + kSource + "/examples/study/pipeline.json -o " + out + " -q " + sets +
                " --set detector=" + kSource + "/examples/detectors/" + detector);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json m = read_json(fs::path(out) / "manifest.json");
    const json rep = read_json(fs::path(out) / "report" / "report.json");
    const json& b = m["error_budget"];
    const double rmse = rep["rmse_m"].get<double>();
    const double lo = b["band_m"][0].get<double>(), hi = b["band_m"][1].get<double>();
    const double n = b["pulses_used"].get<double>();
    const double se = std::sqrt(2.0) * rmse / std::sqrt(2 * n);  // of measured − predicted
    EXPECT_GE(rmse, lo - 3 * se) << r.out;
    EXPECT_LE(rmse, hi + 3 * se) << r.out;
    std::printf("%s: measured RMSEz %.4f m, budget band [%.4f, %.4f] m, 3 se %.4f m\n",
                detector.c_str(), rmse, lo, hi, 3 * se);
}

TEST(ErrorBudget, LinearModeFlatTerrainRmseIsInTheBand) {
    expect_in_band("linear_waveform.json", "--set scene.simulation.photons_per_pulse=2000");
}

TEST(ErrorBudget, GeigerModeFlatTerrainRmseIsInTheBand) {
    // A weak return (m ~ 1 photoelectron per pixel): first-photon bias and narrowing both matter,
    // and which pixels fire decides how the TIN weights them. The budget leaves out noise points
    // and what a noise filter does to the signal's error distribution, so this run has no dark
    // counts, no crosstalk and no filter.
    expect_in_band("gmapd_32x32.json",
                   "--set scene.simulation.photons_per_pulse=2000 --set "
                   "scene.instrument.source.pulse_energy_uj=0.02 "
                   "--set points.denoise=null --set detector.dark_count_rate_hz=0 --set "
                   "detector.crosstalk_probability=0");
}

// replicate on a real file, then compare run separately on its outputs: the same numbers.
void replicate_and_check(const std::string& file, const std::string& extra) {
    PG_REQUIRE_REAL_DATA(file.c_str());
    const fs::path out = cli.dir() / ("rep_" + file);
    const RunResult r = cli.run("replicate " + photongate::test::real_data(file).string() + " -o " +
                                out.string() + " --density-scale 0.04 --photons 200 -q " + extra);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json rep = read_json(out / "replicate_report.json");
    const double real_d = rep["density_pts_m2"]["real"].get<double>();
    const double sim_d = rep["density_pts_m2"]["simulated"].get<double>();
    EXPECT_GT(real_d, 0.0);
    // The pulse rate is rescaled from a pilot run to give 0.04 x the real first-return density
    // over the tile. At that density the tile holds a few thousand first returns (Topography
    // ~5 200, Autzen ~3 700) and the pilot measured at least 4 000 (or its whole run), so the
    // counting error of pilot and survey together is below 3 %; the target band 0.9-1.1
    // is more than 3 of those standard errors wide on either side.
    const double target = rep["density_pts_m2"]["target"].get<double>();
    EXPECT_NEAR(target, 0.04 * real_d, 1e-9 * real_d);
    EXPECT_GT(sim_d, 0.9 * target) << "simulated " << sim_d << " for " << target;
    EXPECT_LT(sim_d, 1.1 * target) << "simulated " << sim_d << " for " << target;
    // The pilot's rate was the stated fraction of the first guess, and the final one its rescale.
    const json& pilot = rep["inferred_survey"]["pilot"];
    EXPECT_NEAR(
        rep["inferred_survey"]["prf_hz"].get<double>(),
        pilot["prf_hz"].get<double>() * target / pilot["first_return_density_pts_m2"].get<double>(),
        1e-6);
    // Per class, per cover and multiple returns are reported, and the point counts add up.
    ASSERT_EQ(rep["per_class"].size(), 4u);
    size_t n_real = 0;
    for (const auto& c : rep["per_class"]) n_real += c["real"]["points"].get<size_t>();
    size_t n_tile = 0;
    for (const auto& c : rep["per_cover"]) n_tile += c["real"]["points"].get<size_t>();
    EXPECT_EQ(n_real, n_tile);
    EXPECT_TRUE(rep["multiple_returns"].contains("share_of_difference_over_tall_cells"));
    EXPECT_GT(rep["dem_difference_open_ground"]["open_cells"].get<int>(), 100);
    double sr = 0, ss = 0;
    for (const auto& f : rep["return_number_fractions"])
        sr += f["real"].get<double>(), ss += f["simulated"].get<double>();
    EXPECT_NEAR(sr, 1.0, 1e-9);
    EXPECT_NEAR(ss, 1.0, 1e-9);
    EXPECT_GT(rep["cloud_to_cloud"]["real_to_simulated"]["n"].get<int>(), 100);
    // photongate compare on the replicate's own files gives the report's DEM difference.
    const RunResult c = cli.run("compare " + (out / "sim" / "dem.tif").string() + " --truth " +
                                (out / "real_dtm.tif").string() + " -o " +
                                (out / "compare_again").string() + " -q");
    ASSERT_EQ(c.exit_code, 0) << c.err;
    const json again = read_json(out / "compare_again" / "report.json");
    for (const char* k :
         {"rmse_m", "bias_m", "nmad_m", "std_m", "mae_m", "p95_abs_m", "coverage", "n_cells"})
        EXPECT_EQ(rep["dem_difference"][k], again[k]) << k;
    for (const char* png : {"return_numbers.png", "c2c_distance_cdf.png"})
        EXPECT_TRUE(fs::exists(out / png)) << png;
}

TEST(Replicate, TopographyWithItsDtm) {
    replicate_and_check("Topography_lidR2016.las",
                        "--assume-crs EPSG:26917 --truth-dtm " +
                            photongate::test::real_data("Topography_lidR2016_dtm.tif").string());
    const fs::path out = cli.dir() / "rep_Topography_lidR2016.las";
    if (!fs::exists(out / "replicate_report.json")) return;
    const json rep = read_json(out / "replicate_report.json");
    ASSERT_TRUE(rep.contains("real_dtm_vs_given_dtm"));
    // The DTM we build from the 5 252 ground points against the DTM that came with them: the
    // data README's fit of class-2 points to that DTM is RMSE 0.072 m; between the points a TIN
    // over gaps of tens of metres under forest adds interpolation error, so only a loose bound
    // (a metre) is meaningful here; the bias must be small.
    EXPECT_LT(rep["real_dtm_vs_given_dtm"]["rmse_m"].get<double>(), 1.0);
    EXPECT_LT(std::abs(rep["real_dtm_vs_given_dtm"]["bias_m"].get<double>()), 0.1);
    // Its return numbers are not a survey's (data README: number_of_returns 1 for every point,
    // return numbers to 4; ground holds the later returns): reported as not comparable.
    EXPECT_FALSE(rep["return_numbering"]["comparable"].get<bool>());
    EXPECT_GT(rep["return_numbering"]["real_points_above_their_number_of_returns"].get<double>(),
              0.01);
}

TEST(Replicate, AutzenInFeet) {
    replicate_and_check("autzen_trim.las", "");
    const fs::path out = cli.dir() / "rep_autzen_trim.las";
    if (!fs::exists(out / "replicate_report.json")) return;
    const json rep = read_json(out / "replicate_report.json");
    EXPECT_EQ(rep["real"]["working_crs"].get<std::string>().rfind("EPSG:326", 0), 0u)
        << rep["real"]["working_crs"];
    // Issue 12, item 5: with the voxel canopy the simulated return-number fractions are within 5
    // percentage points of the real ones for every return number (measured at full density:
    // 90.2/90.5, 8.2/6.2, 1.5/2.4, 0.09/0.91 %). At 0.04 of the density the survey holds ~3 700
    // first returns, so each fraction's counting error is below 0.5 point.
    ASSERT_TRUE(rep["inferred_survey"]["canopy"]["voxel_columns"].get<int>() > 0);
    EXPECT_TRUE(rep["return_numbering"]["comparable"].get<bool>());
    for (const auto& f : rep["return_number_fractions"])
        EXPECT_NEAR(f["simulated"].get<double>(), f["real"].get<double>(), 0.05)
            << "return " << f["return"];
}

TEST(Replicate, SmallTileSeenFromTheSide) {
    // wontcompress3.las: a 56 m x 34 m tile (1 000 points) seen at 31-32 deg from one line. The
    // simulated line must fly where the scan angles put it (far off the tile), not over it.
    PG_REQUIRE_REAL_DATA("wontcompress3.las");
    const fs::path out = cli.dir() / "rep_wontcompress3";
    const RunResult r =
        cli.run("replicate " + photongate::test::real_data("wontcompress3.las").string() + " -o " +
                out.string() + " --max-pulses 600000 -q");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json rep = read_json(out / "replicate_report.json");
    const json& line = rep["inferred_survey"]["lines"][0];
    ASSERT_TRUE(line.contains("nadir_across_track_m")) << rep["inferred_survey"]["geometry_basis"];
    // The tile's centre seen from the fitted nadir track: the file's angles are whole degrees
    // (31 and 32), so within a degree of 31.9 (their mean).
    const double seen_deg = std::atan2(std::abs(line["nadir_across_track_m"].get<double>()),
                                       line["altitude_above_points_m"].get<double>()) *
                            180 / M_PI;
    EXPECT_NEAR(seen_deg, 31.9, 1.0);
    // ~1 000 first returns in the pilot (its whole run) and as many in the survey: the ratio's
    // counting error is about 4.5 %, so 4 of those either side.
    const double ratio = rep["density_pts_m2"]["simulated_over_real"].get<double>();
    EXPECT_GT(ratio, 0.82);
    EXPECT_LT(ratio, 1.18);
}

// A tile longer than one affine grid allows (2.6 km at 1 m voxels; docs/scene.md): a synthetic
// strip, ground at 1 point/m² sloping 1 %, a row of crowns every 15 m (first returns 8–16 m up,
// 30 % of them with a second return from the ground). replicate writes the leaf area density in
// tiles of 1 km, the simulation loads the three side by side, and the canopy gives multiple
// returns over the crowns.
TEST(Replicate, AStripLongerThanOneGridIsCanopiedInTiles) {
    const fs::path las = cli.dir() / "strip.las", out = cli.dir() / "rep_strip";
    {
        photongate::products::LasWriteOptions w;
        w.version_minor = 4, w.point_format = 6, w.crs = "EPSG:32617",
        w.offset = {500000, 4760000, 0};
        w.scale = glm::dvec3(0.01);
        photongate::products::LasWriter writer(las, w);
        std::mt19937_64 gen(3);
        std::uniform_real_distribution<double> u(0.0, 1.0);
        const double length = 2600.0, width = 30.0;
        for (int i = 0; i < int(length * width); ++i) {
            const double x = length * u(gen), y = width * u(gen), ground = 100.0 + 0.01 * x;
            const double cx = 7.5 + 15.0 * std::floor(x / 15.0),
                         d2 = (x - cx) * (x - cx) + (y - 15.0) * (y - 15.0);
            photongate::products::LasPoint p;
            p.x = 500000 + x, p.y = 4760000 + y, p.gps_time_s = i * 1e-4;
            if (d2 < 36.0) {
                const bool through = u(gen) < 0.3;
                p.z = ground + 8.0 + 8.0 * u(gen), p.return_number = 1,
                p.number_of_returns = through ? 2 : 1, p.classification = 1;
                writer.write(p);
                if (!through) continue;
                p.z = ground, p.return_number = 2, p.classification = 2;
            } else {
                p.z = ground, p.return_number = 1, p.number_of_returns = 1, p.classification = 2;
            }
            writer.write(p);
        }
        writer.finish();
    }
    const RunResult r = cli.run("replicate " + las.string() + " -o " + out.string() +
                                " --density-scale 0.1 --photons 100 -q");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (const char* tile :
         {"real_canopy_lad_0_0.tif", "real_canopy_lad_1_0.tif", "real_canopy_lad_2_0.tif"})
        EXPECT_TRUE(fs::exists(out / tile)) << tile;
    EXPECT_FALSE(fs::exists(out / "real_canopy_lad_3_0.tif"));
    const json scene =
        json::parse(slurp(out / "sim_scene.json"), nullptr, true, /*ignore_comments=*/true);
    EXPECT_EQ(scene["scene"]["media"].size(), 3u);
    const json rep = read_json(out / "replicate_report.json");
    EXPECT_GT(rep["multiple_returns"]["over_tall_cells"]["simulated_points"].get<double>(), 0.0);
}

TEST(Replicate, NoCrsWithoutAssumeCrsIsAUsageError) {
    PG_REQUIRE_REAL_DATA("Topography_lidR2016.las");
    const RunResult r =
        cli.run("replicate " + photongate::test::real_data("Topography_lidR2016.las").string() +
                " -o " + (cli.dir() / "nocrs").string() + " -q");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("--assume-crs"), std::string::npos) << r.err;
}

}  // namespace
