// DEM gridding: TIN reproduces an analytic surface within its interpolation bound, the binning
// methods do what they say, and the DEM of the real Topography_lidR2016 ground points matches
// the DTM shipped with it.
#include "products/dem.h"

#include <gdal_priv.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "products/las_io.h"
#include "products/raster_io_raster.h"
#include "sim/core/error.h"
#include "sim/core/rng.h"
#include "tests/support/test_support.h"

namespace photongate::products {
namespace {

using photongate::test::TempDir;

struct Grid {
    std::vector<float> z;
    int cols = 0, rows = 0;
    double gt[6] = {};
    double x(int c) const { return gt[0] + (c + 0.5) * gt[1]; }
    double y(int r) const { return gt[3] + (r + 0.5) * gt[5]; }
    float at(int r, int c) const { return z[size_t(r) * cols + c]; }
};

Grid read_grid(const std::filesystem::path& p) {
    GDALAllRegister();
    std::unique_ptr<GDALDataset> ds(
        static_cast<GDALDataset*>(GDALOpen(p.string().c_str(), GA_ReadOnly)));
    EXPECT_TRUE(ds) << p;
    Grid g;
    g.cols = ds->GetRasterXSize(), g.rows = ds->GetRasterYSize();
    ds->GetGeoTransform(g.gt);
    g.z.resize(size_t(g.cols) * g.rows);
    EXPECT_EQ(ds->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, g.cols, g.rows, g.z.data(), g.cols,
                                             g.rows, GDT_Float32, 0, 0, nullptr),
              CE_None);
    return g;
}

// Random ground points (class 2) on z = f(x, y), plus some class-1 points 5 m above.
template <class F>
std::filesystem::path write_points(const TempDir& dir, F f, int n, double size,
                                   const std::string& history_json = "") {
    LasWriteOptions o;
    o.crs = "EPSG:32617";
    if (!history_json.empty()) {  // the processing-history VLR photongate points writes
        LasVlr vlr;
        vlr.user_id = "photongate", vlr.record_id = 1,
        vlr.description = "processing history (JSON)";
        vlr.data.assign(history_json.begin(), history_json.end());
        o.extra_vlrs.push_back(vlr);
    }
    o.offset = {500000, 4700000, 0};
    const auto path = dir / "pts.las";
    LasWriter w(path, o);
    Rng rng(5, 0, RngStream::kDetector, 1);
    for (int i = 0; i < n; ++i) {
        LasPoint p;
        p.x = 500000 + size * rng.uniform(), p.y = 4700000 + size * rng.uniform();
        p.z = f(p.x - 500000, p.y - 4700000);
        p.classification = 2, p.return_number = p.number_of_returns = 1;
        if (i % 10 == 0) p.classification = 1, p.z += 5;
        w.write(p);
    }
    w.finish();
    return path;
}

TEST(Dem, TinReproducesAPlaneExactly) {
    TempDir dir("photongate_dem");
    auto plane = [](double x, double y) { return 100.0 + 0.3 * x - 0.15 * y; };
    DemOptions opt;
    opt.input = write_points(dir, plane, 4000, 100.0);
    opt.output = dir / "dem.tif";
    opt.resolution = 1.0;
    const DemStats st = run_dem(opt);
    EXPECT_EQ(st.selection, "class 2 (ground)");
    EXPECT_EQ(st.points_used, 3600u);
    const Grid g = read_grid(opt.output);
    int checked = 0;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            if (g.at(r, c) == float(kDemNoData)) continue;
            // Linear interpolation of a plane is exact: what is left is the 1 mm LAS quantisation
            // of the points (±0.5 mm in z, and in x, y times the slopes 0.3 and 0.15) and
            // float32 storage of ~100 m values (≤ 4e-6 m).
            EXPECT_NEAR(g.at(r, c), plane(g.x(c) - 500000, g.y(r) - 4700000),
                        0.5e-3 * (1 + 0.3 + 0.15) + 1e-5);
            ++checked;
        }
    EXPECT_GT(checked, 9000);
    // Cell centres on multiples of the resolution.
    EXPECT_DOUBLE_EQ(std::fmod(g.x(0), 1.0), 0.0);
}

// DEMs and error maps are Cloud-Optimized GeoTIFFs (GIS conventions, issue 14 item 5): GDAL reads
// LAYOUT=COG back, with DEFLATE, 512 × 512 tiles and overviews once the grid exceeds a tile, and
// the nodata value; the full-resolution band is the grid (the plane test above reads it).
TEST(Dem, DemsAndMapsAreCloudOptimizedGeoTiffs) {
    TempDir dir("photongate_dem_cog");
    DemOptions opt;
    opt.input = write_points(
        dir, [](double x, double y) { return 100.0 + 0.01 * x; }, 30000, 700.0);
    opt.output = dir / "dem.tif";
    opt.resolution = 1.0;
    run_dem(opt);
    Raster r;
    r.width = 600, r.height = 520;
    r.geotransform = {500000, 1, 0, 4700000, 0, -1};
    r.values.assign(size_t(r.width) * r.height, 1.5);
    r.values[7] = std::nan("");
    write_geotiff_f32(r, (dir / "map.tif").string());
    GDALAllRegister();
    for (const auto& p : {opt.output, dir / "map.tif"}) {
        std::unique_ptr<GDALDataset> ds(
            static_cast<GDALDataset*>(GDALOpen(p.string().c_str(), GA_ReadOnly)));
        ASSERT_TRUE(ds) << p;
        const char* layout = ds->GetMetadataItem("LAYOUT", "IMAGE_STRUCTURE");
        EXPECT_STREQ(layout ? layout : "", "COG") << p;
        const char* compression = ds->GetMetadataItem("COMPRESSION", "IMAGE_STRUCTURE");
        EXPECT_STREQ(compression ? compression : "", "DEFLATE") << p;
        int bx = 0, by = 0;
        ds->GetRasterBand(1)->GetBlockSize(&bx, &by);
        EXPECT_EQ(bx, 512) << p;
        EXPECT_EQ(by, 512) << p;
        EXPECT_GE(ds->GetRasterBand(1)->GetOverviewCount(), 1) << p;
        int has = 0;
        ds->GetRasterBand(1)->GetNoDataValue(&has);
        EXPECT_TRUE(has) << p;
    }
    EXPECT_TRUE(std::isnan(read_raster((dir / "map.tif").string()).values[7]));
}

// A DEM from photongate's own points says its heights are WGS 84 ellipsoidal, in the file (the
// band's unit and VERTICAL_CRS), not in a .aux.xml sidecar; one from a LAS file from elsewhere
// with a 2-D CRS claims nothing about its heights.
TEST(Dem, OwnPointsGiveADemThatNamesItsHeightReference) {
    for (const bool own : {true, false}) {
        TempDir dir("photongate_dem_vertical");
        DemOptions opt;
        opt.input = write_points(
            dir, [](double, double) { return 100.0; }, 2000, 50.0,
            own ? R"({"software":"photongate points","input":"det.h5"})" : "");
        opt.output = dir / "dem.tif";
        opt.resolution = 1.0;
        run_dem(opt);
        EXPECT_FALSE(std::filesystem::exists(dir / "dem.tif.aux.xml"));
        EXPECT_FALSE(std::filesystem::exists(dir / "dem.tif.partial.aux.xml"));
        GDALAllRegister();
        std::unique_ptr<GDALDataset> ds(
            static_cast<GDALDataset*>(GDALOpen(opt.output.string().c_str(), GA_ReadOnly)));
        ASSERT_TRUE(ds);
        const char* vertical = ds->GetMetadataItem("VERTICAL_CRS");
        ASSERT_TRUE(ds->GetSpatialRef()) << "the horizontal CRS is in the GeoTIFF keys";
        if (own) {
            EXPECT_STREQ(vertical ? vertical : "",
                         "WGS 84 ellipsoidal height (EPSG:4979 height axis)");
            EXPECT_STREQ(ds->GetRasterBand(1)->GetUnitType(), "metre");
        } else {
            EXPECT_EQ(vertical, nullptr);
        }
    }
}

TEST(Dem, TinErrorOnACurvedSurfaceStaysWithinTheInterpolationBound) {
    TempDir dir("photongate_dem");
    // f = 5 sin(x/15) cos(y/20): |f''| ≤ 5/15² = 0.022 /m. Linear interpolation over a triangle
    // of longest edge h errs by at most h²·max|f''|/8·(1 + cross terms) ≤ h²·max|∇²f|/4 (a
    // loose, safe form); with 5.4 ground points/m² the Delaunay triangles inside the hull have h
    // < 1.5 m but the hull's sliver edges can be longer, so interior cells (5 m in) are checked.
    auto f = [](double x, double y) { return 5.0 * std::sin(x / 15.0) * std::cos(y / 20.0); };
    DemOptions opt;
    opt.input = write_points(dir, f, 60000, 100.0);
    opt.output = dir / "dem.tif";
    opt.resolution = 0.5;
    run_dem(opt);
    const Grid g = read_grid(opt.output);
    const double bound =
        1.5 * 1.5 * (5.0 / 225.0 + 5.0 / 400.0) / 4 + 0.5e-3 * (1 + 5.0 / 15 + 5.0 / 20) + 1e-5;
    double worst = 0;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            const double x = g.x(c) - 500000, y = g.y(r) - 4700000;
            if (x < 5 || x > 95 || y < 5 || y > 95) continue;
            ASSERT_NE(g.at(r, c), float(kDemNoData));
            worst = std::max(worst, std::abs(g.at(r, c) - f(x, y)));
        }
    EXPECT_LT(worst, bound) << "worst " << worst << " bound " << bound;
    EXPECT_GT(worst, 1e-3) << "a curved surface must show interpolation error";
}

TEST(Dem, MeanAndMinBinning) {
    TempDir dir("photongate_dem");
    LasWriteOptions o;
    o.crs = "EPSG:32617";
    const auto path = dir / "few.las";
    {
        LasWriter w(path, o);
        // Cell centred on (10, 20) at 1 m: three points; one point in the cell east of it.
        for (auto [x, y, z] : {std::tuple{9.7, 19.8, 1.0},
                               {10.2, 20.4, 2.0},
                               {10.4, 19.6, 6.0},
                               {11.1, 20.0, 4.0}}) {
            LasPoint p;
            p.x = x, p.y = y, p.z = z, p.classification = 2,
            p.return_number = p.number_of_returns = 1;
            w.write(p);
        }
        w.finish();
    }
    for (auto [method, expect] :
         {std::pair{DemMethod::kMean, 3.0}, std::pair{DemMethod::kMin, 1.0}}) {
        DemOptions opt;
        opt.input = path;
        opt.output = dir / "bin.tif";
        opt.method = method;
        std::filesystem::remove(opt.output);
        const DemStats st = run_dem(opt);
        EXPECT_EQ(st.cols, 2u);
        EXPECT_EQ(st.rows, 1u);
        const Grid g = read_grid(opt.output);
        EXPECT_DOUBLE_EQ(g.x(0), 10.0);
        EXPECT_DOUBLE_EQ(g.y(0), 20.0);
        EXPECT_FLOAT_EQ(g.at(0, 0), float(expect));
        EXPECT_FLOAT_EQ(g.at(0, 1), 4.0f);
    }
}

TEST(Dem, TooFewPointsIsAnInputError) {
    TempDir dir("photongate_dem");
    LasWriteOptions o;
    const auto path = dir / "two.las";
    {
        LasWriter w(path, o);
        LasPoint p;
        p.classification = 2, p.return_number = p.number_of_returns = 1;
        w.write(p);
        w.write(p);
        w.finish();
    }
    DemOptions opt;
    opt.input = path;
    opt.output = dir / "x.tif";
    try {
        run_dem(opt);
        ADD_FAILURE() << "expected an InputError";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("two.las"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(opt.output));
}

TEST(Dem, TopographyGroundPointsMatchTheirDtm) {
    const std::filesystem::path las_path = test::real_data("Topography_lidR2016.las");
    if (!std::filesystem::exists(las_path))
        GTEST_SKIP() << "no " << las_path
                     << " (not carried by the project: tests/data/real/README.md)";
    TempDir dir("photongate_dem");
    DemOptions opt;
    opt.input = las_path;
    opt.output = dir / "dem.tif";
    const DemStats st = run_dem(opt);
    EXPECT_EQ(st.points_used, 5252u);  // class 2, data README
    const Grid ours = read_grid(opt.output),
               dtm = read_grid(test::real_data("Topography_lidR2016_dtm.tif"));
    // Same 1 m grid, cell centres on whole metres (both).
    ASSERT_DOUBLE_EQ(ours.gt[0], dtm.gt[0]);
    ASSERT_DOUBLE_EQ(ours.gt[3], dtm.gt[3]);
    // Compare where the DEM is supported by a ground point in the cell: there the data README's
    // spread applies (class-2 points vs the DTM: 5–95 % within ±0.07 m, so p90 of |e| ≈ 0.07 m);
    // our cell value sits ≤ 0.71 m from its point on slopes of a few percent (≤ 0.01 m more).
    LasReader las(opt.input);
    std::vector<uint8_t> has_point(ours.z.size(), 0);
    LasPoint p;
    while (las.read(p)) {
        if (p.classification != 2) continue;
        const int c = int(std::floor((p.x - ours.gt[0]) / ours.gt[1])),
                  r = int(std::floor((p.y - ours.gt[3]) / ours.gt[5]));
        if (c >= 0 && c < ours.cols && r >= 0 && r < ours.rows)
            has_point[size_t(r) * ours.cols + c] = 1;
    }
    std::vector<double> err;
    for (int r = 0; r < std::min(ours.rows, dtm.rows); ++r)
        for (int c = 0; c < std::min(ours.cols, dtm.cols); ++c) {
            const float a = ours.at(r, c), b = dtm.at(r, c);
            if (!has_point[size_t(r) * ours.cols + c] || a == float(kDemNoData) || !(b > -1e30f))
                continue;
            err.push_back(double(a) - b);
        }
    ASSERT_GT(err.size(), 5000u);
    std::vector<double> abs_err;
    for (double e : err) abs_err.push_back(std::abs(e));
    std::sort(abs_err.begin(), abs_err.end());
    std::sort(err.begin(), err.end());
    EXPECT_LT(std::abs(err[err.size() / 2]), 0.01);          // median
    EXPECT_LT(abs_err[size_t(0.9 * abs_err.size())], 0.08);  // p90 |e|
}

}  // namespace
}  // namespace photongate::products
