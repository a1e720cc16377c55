// DEM accuracy: metrics against hand-computed values, percentiles and NMAD on small samples, the
// USGS quality-level bounds, the GDAL warp of an analytic plane across CRSs and resolutions, and
// the real Topography DTM compared with itself through the photongate binary.
#include "products/accuracy.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>

#include "products/error_plots.h"
#include "products/raster_io_raster.h"
#include "products/raster_io_transform.h"
#include "tests/support/test_support.h"

namespace photongate::products {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kDeg = std::numbers::pi / 180.0;

std::filesystem::path temp_dir(const std::string& name) {
    const auto d = std::filesystem::temp_directory_path() / ("photongate_accuracy_" + name);
    std::filesystem::remove_all(d);
    std::filesystem::create_directories(d);
    return d;
}

TEST(Accuracy, PercentileInterpolatesBetweenOrderStatistics) {
    const std::vector<double> x{1, 2, 3, 4, 10};
    EXPECT_DOUBLE_EQ(percentile_sorted(x, 0.5), 3.0);
    EXPECT_DOUBLE_EQ(percentile_sorted(x, 0.9), 4.0 + 0.6 * 6.0);   // h = 3.6
    EXPECT_DOUBLE_EQ(percentile_sorted(x, 0.95), 4.0 + 0.8 * 6.0);  // h = 3.8
    EXPECT_DOUBLE_EQ(percentile_sorted(x, 0.0), 1.0);
    EXPECT_DOUBLE_EQ(percentile_sorted(x, 1.0), 10.0);
    const std::vector<double> even{1, 2, 3, 4};
    EXPECT_DOUBLE_EQ(percentile_sorted(even, 0.5), 2.5);
    EXPECT_TRUE(std::isnan(percentile_sorted({}, 0.5)));
}

TEST(Accuracy, ErrorStatsMatchHandComputedValues) {
    // e = {-1, 0, 1, 2, 8}: mean 2, sample var (9+4+1+0+36)/4 = 12.5, rms √(70/5), mae 12/5.
    // median 1; |e − 1| = {2, 1, 0, 1, 7} → median 1 → NMAD 1.4826.
    // |e| sorted {0, 1, 1, 2, 8}: p90 h = 3.6 → 2 + 0.6·6 = 5.6; p95 h = 3.8 → 6.8.
    const ErrorStats s = error_stats({2, -1, 8, 0, 1});
    EXPECT_EQ(s.n_cells, 5);
    EXPECT_DOUBLE_EQ(s.bias_m, 2.0);
    EXPECT_DOUBLE_EQ(s.std_m, std::sqrt(12.5));
    EXPECT_DOUBLE_EQ(s.rmse_m, std::sqrt(14.0));
    EXPECT_DOUBLE_EQ(s.mae_m, 2.4);
    EXPECT_DOUBLE_EQ(s.median_m, 1.0);
    EXPECT_DOUBLE_EQ(s.nmad_m, 1.4826);
    EXPECT_DOUBLE_EQ(s.p90_abs_m, 5.6);
    EXPECT_DOUBLE_EQ(s.p95_abs_m, 6.8);
    EXPECT_TRUE(std::isnan(error_stats({0.5}).std_m));
    EXPECT_TRUE(std::isnan(error_stats({}).rmse_m));
}

TEST(Accuracy, GridMetricsCoverageAndSlopeClasses) {
    // 4 × 4 truth: a plane rising 0.1 m per 1 m cell eastward → Horn slope atan(0.1) = 5.71°,
    // defined on the 2 × 2 interior only. Errors: +0.1 everywhere except two cells; one truth
    // cell no-data, one DEM cell no-data.
    const int w = 4, h = 4;
    std::vector<double> truth(16), dem(16);
    for (int r = 0; r < h; ++r)
        for (int c = 0; c < w; ++c) {
            truth[size_t(r * w + c)] = 100 + 0.1 * c;
            dem[size_t(r * w + c)] = truth[size_t(r * w + c)] + 0.1;
        }
    dem[5] = truth[5] - 0.2;  // interior cell (1, 1): e = −0.2
    dem[0] = kNan;            // DEM hole at a corner
    truth[15] = kNan;         // truth hole at the opposite corner
    AccuracyOptions opt;
    const AccuracyReport rep = compare_grids(dem, truth, w, h, opt);
    // 15 truth cells, 14 valid in both: 13 × 0.1 and one −0.2.
    EXPECT_EQ(rep.n_truth_cells, 15);
    EXPECT_EQ(rep.overall.n_cells, 14);
    EXPECT_DOUBLE_EQ(rep.coverage, 14.0 / 15.0);
    EXPECT_NEAR(rep.overall.bias_m, (13 * 0.1 - 0.2) / 14, 1e-12);
    EXPECT_NEAR(rep.overall.rmse_m, std::sqrt((13 * 0.01 + 0.04) / 14), 1e-12);
    EXPECT_NEAR(rep.overall.mae_m, (13 * 0.1 + 0.2) / 14, 1e-12);
    EXPECT_NEAR(rep.overall.nmad_m, 0.0, 1e-12);  // more than half the errors are exactly 0.1
    EXPECT_NEAR(rep.overall.p95_abs_m, 0.1 + 0.35 * 0.1, 1e-12);  // h = 13·0.95 = 12.35
    // Slope: the interior cell (2, 2) touches the truth hole at (3, 3): 3 interior cells classed,
    // all in [5°, 10°); 11 compared cells have no slope.
    const std::vector<double> slope = horn_slope_rad(truth, w, h, 1, 1);
    EXPECT_NEAR(slope[5], std::atan(0.1), 1e-12);
    EXPECT_TRUE(std::isnan(slope[10]) && std::isnan(slope[0]));
    EXPECT_EQ(rep.n_cells_without_slope, 11);
    ASSERT_EQ(rep.slope_classes.size(), 5u);
    EXPECT_EQ(rep.slope_classes[0].stats.n_cells, 0);
    EXPECT_EQ(rep.slope_classes[1].stats.n_cells, 3);
    EXPECT_NEAR(rep.slope_classes[1].stats.bias_m, (0.1 + 0.1 - 0.2) / 3, 1e-12);
    EXPECT_DOUBLE_EQ(rep.slope_classes[1].coverage, 1.0);
    EXPECT_NEAR(rep.slope_classes[1].min_rad, 5 * kDeg, 1e-15);
    // The same plane with 2 m cells has half the gradient: atan(0.05) = 2.86° → class [0, 5).
    opt.cell_dx_m = 2;
    EXPECT_EQ(compare_grids(dem, truth, w, h, opt).slope_classes[0].stats.n_cells, 3);

    const nlohmann::json j = nlohmann::json::parse(rep.to_json());
    for (const char* key :
         {"bias_m", "std_m", "rmse_m", "mae_m", "nmad_m", "p90_abs_m", "p95_abs_m", "coverage",
          "n_cells", "quality_level", "quality_level_basis", "slope_classes"})
        EXPECT_TRUE(j.contains(key)) << key;
    EXPECT_EQ(j["n_cells"], 14);
    EXPECT_EQ(j["slope_classes"].size(), 5u);
    EXPECT_DOUBLE_EQ(j["slope_classes"][4]["max_deg"].get<double>(), 90.0);
    EXPECT_TRUE(j["slope_classes"][0]["bias_m"].is_null());
    EXPECT_THROW(compare_grids(dem, truth, 3, 4, opt), std::invalid_argument);
}

TEST(Accuracy, QualityLevelBoundsAreInclusive) {
    auto ql = [](double rmse, std::optional<double> d) {
        return judge_quality_level(rmse, d).level;
    };
    EXPECT_EQ(ql(0.05, 8.0), QualityLevel::kQL0);
    EXPECT_EQ(ql(0.0500001, 8.0), QualityLevel::kQL1);
    EXPECT_EQ(ql(0.05, 7.999), QualityLevel::kQL2);
    EXPECT_EQ(ql(0.10, 8.0), QualityLevel::kQL1);
    EXPECT_EQ(ql(0.10, 2.0), QualityLevel::kQL2);
    EXPECT_EQ(ql(0.10, 1.999), QualityLevel::kQL3);
    EXPECT_EQ(ql(0.1000001, 100.0), QualityLevel::kQL3);
    EXPECT_EQ(ql(0.20, 0.5), QualityLevel::kQL3);
    EXPECT_EQ(ql(0.20, 0.499), QualityLevel::kNone);
    EXPECT_EQ(ql(0.2000001, 100.0), QualityLevel::kNone);
    // Without a density: RMSEz alone, and the basis says so.
    EXPECT_EQ(ql(0.05, std::nullopt), QualityLevel::kQL0);
    EXPECT_EQ(ql(0.07, std::nullopt), QualityLevel::kQL1);
    EXPECT_EQ(ql(0.2, std::nullopt), QualityLevel::kQL3);
    EXPECT_NE(judge_quality_level(0.07, std::nullopt).basis.find("density unknown"),
              std::string::npos);
    EXPECT_EQ(ql(kNan, 10.0), QualityLevel::kNone);
    EXPECT_STREQ(quality_level_name(QualityLevel::kQL2), "QL2");
}

// z = 100 + 0.03·(E − E0) − 0.02·(N − N0): a plane in UTM 33N metres.
double plane(double e, double n) {
    return 100 + 0.03 * (e - 500000) - 0.02 * (n - 5000000);
}

struct PlanePair {
    Raster truth, dem;
};

// Truth: 80 × 60 cells of 2 m in UTM 33N (EPSG:32633). DEM: the same plane sampled at its own
// cell centres on a WGS84 lon/lat grid of ~0.7 m cells covering ~20 m more on every side (the
// grid convergence there is < 0.1°, so the margin holds), so
// every truth cell centre lies inside the DEM's cell centres and bilinear weights are complete.
PlanePair plane_pair(double offset_m) {
    PlanePair p;
    p.truth.width = 80;
    p.truth.height = 60;
    p.truth.geotransform = {500000, 2, 0, 5000120, 0, -2};
    p.truth.crs = crs_from_definition("EPSG:32633", "test", "crs");
    for (int r = 0; r < p.truth.height; ++r)
        for (int c = 0; c < p.truth.width; ++c)
            p.truth.values.push_back(plane(500000 + 2 * (c + 0.5), 5000120 - 2 * (r + 0.5)));
    const CrsInfo geo = crs_from_definition("EPSG:4326", "test", "crs");
    p.dem.crs = geo;
    const GeodeticToCrs to_utm(p.truth.crs, "UTM 33N");
    // Lon/lat (degrees) of the truth's north-west corner: Newton on the forward map.
    double lon_nw = 15.0, lat_nw = 45.0;
    for (int it = 0; it < 20; ++it) {
        const glm::dvec3 f = to_utm(Geodetic{lat_nw * kDeg, lon_nw * kDeg, 0});
        const glm::dvec3 fx = to_utm(Geodetic{lat_nw * kDeg, (lon_nw + 1e-4) * kDeg, 0});
        const glm::dvec3 fy = to_utm(Geodetic{(lat_nw + 1e-4) * kDeg, lon_nw * kDeg, 0});
        const double a = (fx.x - f.x) / 1e-4, b = (fy.x - f.x) / 1e-4;
        const double c = (fx.y - f.y) / 1e-4, d = (fy.y - f.y) / 1e-4;
        const double rx = 500000 - f.x, ry = 5000120 - f.y, det = a * d - b * c;
        lon_nw += (d * rx - b * ry) / det;
        lat_nw += (a * ry - c * rx) / det;
    }
    const double m_per_deg_lat = 111150, m_per_deg_lon = 111320 * std::cos(lat_nw * kDeg);
    const double dlon = 0.7 / m_per_deg_lon, dlat = 0.7 / m_per_deg_lat;
    const double lon0 = lon_nw - 20 / m_per_deg_lon, lat1 = lat_nw + 20 / m_per_deg_lat;
    p.dem.width = int((160 + 40) / 0.7) + 1;
    p.dem.height = int((120 + 40) / 0.7) + 1;
    p.dem.geotransform = {lon0, dlon, 0, lat1, 0, -dlat};
    // The plane at each DEM cell centre: lon/lat → UTM through OSR (GeodeticToCrs), not
    // through the warper under test.
    for (int r = 0; r < p.dem.height; ++r)
        for (int c = 0; c < p.dem.width; ++c) {
            const double lon = lon0 + dlon * (c + 0.5), lat = lat1 - dlat * (r + 0.5);
            const glm::dvec3 en = to_utm(Geodetic{lat * kDeg, lon * kDeg, 0.0});
            p.dem.values.push_back(plane(en.x, en.y) + offset_m);
        }
    return p;
}

// Bound for the warp of a plane. Bilinear interpolation reproduces a linear function exactly,
// and over a 0.7 m cell the lon/lat → UTM map departs from linear by ~h²/R ≈ 1e-7 m (times the
// 0.036 gradient: negligible). What remains is float32 storage: |z| ≤ 110 m has a half-ulp of
// 3.8e-6 m; the truth carries one rounding, the interpolated DEM a weighted mean of rounded
// values (weights sum to 1), so |e| ≤ 2 · 3.8e-6 = 7.6e-6 m; 1e-5 m leaves a margin.
constexpr double kPlaneBound_m = 1e-5;

TEST(Accuracy, WarpOfAPlaneAcrossCrsAndResolutionIsExact) {
    const auto dir = temp_dir("plane");
    for (double offset : {0.0, 0.3}) {
        PlanePair p = plane_pair(offset);
        const std::string truth_path = (dir / "truth.tif").string();
        const std::string dem_path = (dir / fmt::format("dem_{}.tif", offset)).string();
        write_geotiff_f32(p.truth, truth_path);
        write_geotiff_f32(p.dem, dem_path);
        const Raster truth = read_raster(truth_path);
        const Raster dem = read_raster(dem_path);
        ASSERT_FALSE(dem.crs.empty());
        EXPECT_EQ(truth.crs.epsg, 32633);
        const Raster warped = warp_to_grid(dem, truth);
        AccuracyOptions opt;
        const auto cell = cell_size_m(truth);
        EXPECT_DOUBLE_EQ(cell[0], 2.0);
        opt.cell_dx_m = cell[0];
        opt.cell_dy_m = cell[1];
        const AccuracyReport rep =
            compare_grids(warped.values, truth.values, truth.width, truth.height, opt);
        EXPECT_EQ(rep.overall.n_cells, 80 * 60);
        EXPECT_DOUBLE_EQ(rep.coverage, 1.0);
        EXPECT_NEAR(rep.overall.bias_m, offset, kPlaneBound_m);
        EXPECT_LT(rep.overall.std_m, kPlaneBound_m);
        EXPECT_LT(rep.overall.nmad_m, kPlaneBound_m);
        EXPECT_NEAR(rep.overall.p95_abs_m, offset, kPlaneBound_m);
        EXPECT_NEAR(rep.overall.rmse_m, offset, kPlaneBound_m);
        // atan(√(0.03² + 0.02²)) = 2.06°: every classed cell in [0, 5).
        EXPECT_EQ(rep.slope_classes[0].stats.n_cells, 78 * 58);
        RecordProperty(fmt::format("max_abs_dev_offset_{}", offset),
                       fmt::format("{:.3g}", std::max(std::abs(rep.overall.max_m - offset),
                                                      std::abs(rep.overall.min_m - offset))));
    }
    // The same through the binary: report.json and an error map in the truth's CRS.
    const std::string out = (dir / "report").string();
    const std::string cmd =
        fmt::format("'{}' compare '{}' --truth '{}' -o '{}' -q > /dev/null", PHOTONGATE_BINARY,
                    (dir / "dem_0.3.tif").string(), (dir / "truth.tif").string(), out);
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    std::ifstream f(out + "/report.json");
    const nlohmann::json j = nlohmann::json::parse(f);
    EXPECT_NEAR(j["bias_m"].get<double>(), 0.3, kPlaneBound_m);
    EXPECT_LT(j["std_m"].get<double>(), kPlaneBound_m);
    EXPECT_EQ(j["coverage"].get<double>(), 1.0);
    EXPECT_EQ(j["n_cells"], 80 * 60);
    EXPECT_EQ(j["quality_level"], nullptr);  // RMSEz 0.3 m > 0.2 m
    const Raster err = read_raster(out + "/error_map.tif");
    EXPECT_EQ(err.crs.epsg, 32633);
    EXPECT_NEAR(err.values[0], 0.3, kPlaneBound_m);
    // The geographic cell size of the DEM in metres: ~0.7 m each way.
    const Raster dem = read_raster((dir / "dem_0.tif").string());
    const auto c = cell_size_m(dem);
    EXPECT_NEAR(c[0], 0.7, 0.01);
    EXPECT_NEAR(c[1], 0.7, 0.01);
}

TEST(Accuracy, MissingCrsOnOneSideIsAnError) {
    PlanePair p = plane_pair(0);
    Raster local = p.dem;
    local.crs = CrsInfo{};
    local.source = "local.tif";
    try {
        warp_to_grid(local, p.truth);
        FAIL() << "expected an InputError";
    } catch (const std::exception& e) {
        EXPECT_NE(std::string(e.what()).find("has no CRS"), std::string::npos) << e.what();
    }
}

TEST(Accuracy, PicturesHaveTheExpectedShape) {
    std::vector<double> e{-0.1, 0, 0.1, kNan};
    const RgbaImage map = render_error_map(e, 2, 2, 0.1, "DEM − truth").rasterise();
    EXPECT_GT(map.width, 700);
    EXPECT_EQ(map.rgba.size(), size_t(4) * size_t(map.width) * size_t(map.height));
    // Each cell is a 350-unit block from (20, 50): −limit deep blue, 0 near white, +limit deep
    // red, no data grey (the ends of the reversed RdBu colour map).
    auto at = [&](int x, int y) {
        const uint8_t* p = &map.rgba[4 * (size_t(y) * size_t(map.width) + size_t(x))];
        return std::array<int, 3>{p[0], p[1], p[2]};
    };
    EXPECT_EQ(at(20 + 175, 50 + 175), (std::array<int, 3>{5, 48, 97}));
    EXPECT_EQ(at(20 + 525, 50 + 175), (std::array<int, 3>{247, 247, 247}));
    EXPECT_EQ(at(20 + 175, 50 + 525), (std::array<int, 3>{103, 0, 31}));
    EXPECT_EQ(at(20 + 525, 50 + 525), (std::array<int, 3>{160, 160, 160}));
    const RgbaImage hist = render_error_histogram(e, 0.1, "DEM − truth").rasterise();
    EXPECT_EQ(hist.width, 720);
    EXPECT_DOUBLE_EQ(error_colour_limit_m(0.0), 1e-3);
}

// The real DTM (no CRS) compared with itself through the binary: all metrics zero, coverage 1.
TEST(Accuracy, RealDtmComparedWithItselfThroughTheCli) {
    const std::string dtm = test::real_data("Topography_lidR2016_dtm.tif").string();
    if (!std::filesystem::exists(dtm)) GTEST_SKIP() << dtm << " absent";
    const auto dir = temp_dir("real");
    const std::string out = (dir / "report").string();
    const std::string cmd =
        fmt::format("'{}' compare '{}' --truth '{}' -o '{}' -q > '{}/stdout.txt'",
                    PHOTONGATE_BINARY, dtm, dtm, out, dir.string());
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    std::ifstream f(out + "/report.json");
    const nlohmann::json j = nlohmann::json::parse(f);
    for (const char* key :
         {"bias_m", "std_m", "rmse_m", "mae_m", "nmad_m", "p90_abs_m", "p95_abs_m"})
        EXPECT_EQ(j[key].get<double>(), 0.0) << key;
    EXPECT_EQ(j["coverage"].get<double>(), 1.0);
    EXPECT_GT(j["n_cells"].get<int64_t>(), 200000);
    EXPECT_EQ(j["quality_level"], "QL0");
    for (const char* file : {"error_map.tif", "error_map.png", "error_histogram.png"})
        EXPECT_TRUE(std::filesystem::exists(out + "/" + file)) << file;
    // A second run refuses to overwrite report.json without --overwrite (usage error, exit 1).
    const int rc = std::system((cmd + " 2>/dev/null").c_str());
    EXPECT_EQ(WEXITSTATUS(rc), 1);
}

}  // namespace
}  // namespace photongate::products
