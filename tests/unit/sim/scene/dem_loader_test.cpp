#include "sim/scene/dem_loader.h"

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogr_spatialref.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "sim/core/error.h"
#include "sim/core/units.h"
#include "tests/support/frame_support.h"
#include "tests/support/test_support.h"

namespace photongate::sim {
namespace {

namespace fs = std::filesystem;

constexpr double kOriginLatDeg = 40.0;
constexpr double kOriginLonDeg = -79.5;  // UTM zone 17N, 1.5 deg east of its central meridian
constexpr double kOriginHeightM = 300.0;

LocalFrame test_frame() {
    return test::frame_at_deg(kOriginLatDeg, kOriginLonDeg, kOriginHeightM);
}

using photongate::test::TempDir;

OGRSpatialReference srs_from(const char* user_input) {
    OGRSpatialReference srs;
    EXPECT_EQ(srs.SetFromUserInput(user_input), OGRERR_NONE) << user_input;
    srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    return srs;
}

// Transforms one point between two CRSs given as user input ("EPSG:32617"), x/y in
// easting/northing or lon/lat order.
glm::dvec3 transform(const char* from, const char* to, glm::dvec3 p) {
    const OGRSpatialReference a = srs_from(from), b = srs_from(to);
    OGRCoordinateTransformation* ct = OGRCreateCoordinateTransformation(&a, &b);
    EXPECT_NE(ct, nullptr);
    EXPECT_TRUE(ct->Transform(1, &p.x, &p.y, &p.z));
    OGRCoordinateTransformation::DestroyCT(ct);
    return p;
}

struct RasterSpec {
    int width = 20, height = 20;
    double gt[6] = {0, 1, 0, 0, 0, -1};
    const char* srs = "EPSG:32617";  // nullptr: no CRS
    std::optional<double> nodata;
    double band_scale = 1.0, band_offset = 0.0;
    const char* unit = "";
    std::function<double(int col, int row)> value = [](int, int) { return 0.0; };
};

void write_geotiff(const fs::path& path, const RasterSpec& spec) {
    GDALAllRegister();
    GDALDriver* drv = GetGDALDriverManager()->GetDriverByName("GTiff");
    ASSERT_NE(drv, nullptr);
    GDALDataset* ds =
        drv->Create(path.string().c_str(), spec.width, spec.height, 1, GDT_Float64, nullptr);
    ASSERT_NE(ds, nullptr);
    double gt[6];
    std::copy(spec.gt, spec.gt + 6, gt);
    ASSERT_EQ(ds->SetGeoTransform(gt), CE_None);
    if (spec.srs) {
        const OGRSpatialReference srs = srs_from(spec.srs);
        ASSERT_EQ(ds->SetSpatialRef(&srs), CE_None);
    }
    GDALRasterBand* band = ds->GetRasterBand(1);
    if (spec.nodata) {
        ASSERT_EQ(band->SetNoDataValue(*spec.nodata), CE_None);
    }
    if (spec.band_scale != 1.0) {
        ASSERT_EQ(band->SetScale(spec.band_scale), CE_None);
    }
    if (spec.band_offset != 0.0) {
        ASSERT_EQ(band->SetOffset(spec.band_offset), CE_None);
    }
    if (*spec.unit) {
        ASSERT_EQ(band->SetUnitType(spec.unit), CE_None);
    }
    std::vector<double> values(size_t(spec.width) * spec.height);
    for (int row = 0; row < spec.height; ++row)
        for (int col = 0; col < spec.width; ++col)
            values[size_t(row) * spec.width + col] = spec.value(col, row);
    ASSERT_EQ(band->RasterIO(GF_Write, 0, 0, spec.width, spec.height, values.data(), spec.width,
                             spec.height, GDT_Float64, 0, 0, nullptr),
              CE_None);
    GDALClose(ds);
}

// A UTM 17N raster of 1 m cells whose centre is the UTM point nearest the scene origin.
RasterSpec utm_raster_around_origin(int width, int height) {
    const glm::dvec3 origin_utm =
        transform("EPSG:4326", "EPSG:32617", {kOriginLonDeg, kOriginLatDeg, 0.0});
    RasterSpec spec;
    spec.width = width;
    spec.height = height;
    const double gt[6] = {std::round(origin_utm.x) - width / 2.0,  1.0, 0.0,
                          std::round(origin_utm.y) + height / 2.0, 0.0, -1.0};
    std::copy(gt, gt + 6, spec.gt);
    return spec;
}

glm::dvec2 pixel_centre(const RasterSpec& s, int col, int row) {
    return {s.gt[0] + (col + 0.5) * s.gt[1] + (row + 0.5) * s.gt[2],
            s.gt[3] + (col + 0.5) * s.gt[4] + (row + 0.5) * s.gt[5]};
}

double nearest_distance(const std::vector<glm::dvec3>& points, const glm::dvec3& q) {
    double best = std::numeric_limits<double>::infinity();
    for (const glm::dvec3& p : points) best = std::min(best, glm::length(p - q));
    return best;
}

DemLoadOptions options(const fs::path& path, std::optional<EnuRect> region = std::nullopt) {
    DemLoadOptions opt;
    opt.path = path;
    opt.region = region;
    return opt;
}

TEST(DemLoader, UtmVerticesLandAtPixelCentresInEnu) {
    TempDir dir;
    RasterSpec spec = utm_raster_around_origin(20, 20);
    const double x_c = spec.gt[0] + 10.0, y_c = spec.gt[3] - 10.0;
    spec.value = [&](int col, int row) {
        const glm::dvec2 p = pixel_centre(spec, col, row);
        return 310.0 + 0.05 * (p.x - x_c) - 0.02 * (p.y - y_c);
    };
    write_geotiff(dir / "plane.tif", spec);

    const LocalFrame frame = test_frame();
    DemLoadOptions plane_options = options(dir / "plane.tif");
    plane_options.material = 3;
    DemLoadStats stats;
    const TriangleMesh mesh = load_dem(plane_options, frame, &stats);

    EXPECT_EQ(mesh.name, "plane.tif");
    ASSERT_EQ(mesh.vertices_enu.size(), 400u);
    ASSERT_EQ(mesh.triangles.size(), 19u * 19u * 2u);
    EXPECT_EQ(mesh.material, std::vector<uint16_t>(mesh.triangles.size(), 3));
    EXPECT_EQ(stats.cells_read, 400u);
    EXPECT_EQ(stats.triangles, mesh.triangles.size());
    EXPECT_EQ(stats.nodata_cells, 0u);
    EXPECT_EQ(stats.window_x0, 0);
    EXPECT_EQ(stats.window_y0, 0);
    EXPECT_EQ(stats.window_cols, 20);
    EXPECT_EQ(stats.window_rows, 20);
    EXPECT_NE(stats.crs_wkt.find("UTM zone 17N"), std::string::npos);

    // Each pixel centre, converted UTM -> WGS84 -> ENU on its own, is a vertex.
    for (int row = 0; row < spec.height; row += 3) {
        for (int col = 0; col < spec.width; col += 3) {
            const glm::dvec2 p = pixel_centre(spec, col, row);
            const glm::dvec3 geo =
                transform("EPSG:32617", "EPSG:4979", {p.x, p.y, spec.value(col, row)});
            const glm::dvec3 expected_enu =
                frame.enu_from_geodetic({geo.y * kDegToRad, geo.x * kDegToRad, geo.z});
            EXPECT_LT(nearest_distance(mesh.vertices_enu, expected_enu), 1e-6)
                << "cell " << col << ", " << row;
        }
    }

    // A plane in UTM stays a plane in ENU over 20 m (curvature and scale change are < 0.1 mm).
    const glm::dvec3 a = mesh.vertices_enu.front(), b = mesh.vertices_enu[19],
                     c = mesh.vertices_enu.back();
    const glm::dvec3 normal = glm::normalize(glm::cross(b - a, c - a));
    for (const glm::dvec3& v : mesh.vertices_enu)
        EXPECT_LT(std::abs(glm::dot(v - a, normal)), 1e-3);

    // Counter-clockwise seen from above, and every triangle is a half cell (0.5 m^2 horizontally).
    for (const glm::u32vec3& t : mesh.triangles) {
        const glm::dvec3 n = glm::cross(mesh.vertices_enu[t.y] - mesh.vertices_enu[t.x],
                                        mesh.vertices_enu[t.z] - mesh.vertices_enu[t.x]);
        EXPECT_NEAR(n.z, 1.0, 1e-3);
    }
}

TEST(DemLoader, BandScaleOffsetAndHeightOffsetApply) {
    TempDir dir;
    RasterSpec spec = utm_raster_around_origin(4, 4);
    spec.band_scale = 0.1;
    spec.band_offset = 5.0;
    spec.value = [](int, int) { return 3000.0; };  // 305 m
    write_geotiff(dir / "scaled.tif", spec);

    DemLoadOptions opt = options(dir / "scaled.tif");
    opt.height_offset_m = 2.5;
    const TriangleMesh mesh = load_dem(opt, test_frame());
    // 307.5 m ellipsoidal, 7.5 m above the origin; the tangent plane drops < 1 mm within 3 m.
    for (const glm::dvec3& v : mesh.vertices_enu) EXPECT_NEAR(v.z, 7.5, 1e-3);
}

TEST(DemLoader, NodataCellsLeaveHoles) {
    TempDir dir;
    RasterSpec spec = utm_raster_around_origin(20, 20);
    spec.nodata = -9999.0;
    spec.value = [](int col, int row) {
        if (col == 5 && row == 5) return -9999.0;
        if (col == 12 && row == 14) return std::numeric_limits<double>::quiet_NaN();
        if (col == 19 && row == 0) return -9999.0;
        return 300.0;
    };
    write_geotiff(dir / "holes.tif", spec);

    DemLoadStats stats;
    const TriangleMesh mesh = load_dem(options(dir / "holes.tif"), test_frame(), &stats);
    // An interior cell touches 6 triangles of the a-d split; the top-right corner touches 1.
    EXPECT_EQ(mesh.triangles.size(), 19u * 19u * 2u - 6u - 6u - 1u);
    EXPECT_EQ(stats.nodata_cells, 3u);
    EXPECT_EQ(mesh.vertices_enu.size(), 400u - 3u);
    for (const glm::dvec3& v : mesh.vertices_enu) EXPECT_NEAR(v.z, 0.0, 1e-3);
}

TEST(DemLoader, RegionReadsOnlyTheCoveringWindow) {
    TempDir dir;
    RasterSpec spec = utm_raster_around_origin(100, 100);
    spec.value = [](int col, int row) { return 300.0 + 0.01 * col; };
    write_geotiff(dir / "big.tif", spec);

    const EnuRect region{-5.0, -3.0, 7.0, 4.0};
    DemLoadStats stats;
    const TriangleMesh mesh = load_dem(options(dir / "big.tif", region), test_frame(), &stats);
    EXPECT_LT(stats.window_cols, 20);
    EXPECT_LT(stats.window_rows, 20);
    EXPECT_GE(stats.window_cols, 13);
    EXPECT_GE(stats.window_rows, 8);
    EXPECT_EQ(stats.cells_read, uint64_t(stats.window_cols) * stats.window_rows);
    EXPECT_EQ(stats.triangles, uint64_t(stats.window_cols - 1) * (stats.window_rows - 1) * 2);

    const EnuRect grown{region.min_e - 2.0, region.min_n - 2.0, region.max_e + 2.0,
                        region.max_n + 2.0};
    double min_e = INFINITY, max_e = -INFINITY, min_n = INFINITY, max_n = -INFINITY;
    for (const glm::dvec3& v : mesh.vertices_enu) {
        EXPECT_TRUE(grown.contains(v.x, v.y)) << v.x << ", " << v.y;
        min_e = std::min(min_e, v.x), max_e = std::max(max_e, v.x);
        min_n = std::min(min_n, v.y), max_n = std::max(max_n, v.y);
    }
    // The mesh covers the whole region.
    EXPECT_LE(min_e, region.min_e);
    EXPECT_GE(max_e, region.max_e);
    EXPECT_LE(min_n, region.min_n);
    EXPECT_GE(max_n, region.max_n);
}

TEST(DemLoader, RegionOutsideTheRasterIsInputError) {
    TempDir dir;
    write_geotiff(dir / "small.tif", utm_raster_around_origin(10, 10));
    try {
        load_dem(options(dir / "small.tif", EnuRect{5000.0, 5000.0, 5100.0, 5100.0}), test_frame());
        FAIL() << "expected InputError";
    } catch (const InputError& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find("small.tif"), std::string::npos) << msg;
        EXPECT_NE(msg.find("does not cover the region E [5000, 5100] m"), std::string::npos) << msg;
        EXPECT_NE(msg.find("10 x 10 cells"), std::string::npos) << msg;
    }
}

TEST(DemLoader, GeographicDemMatchesLocalFrameDirectly) {
    TempDir dir;
    RasterSpec spec;
    spec.srs = "EPSG:4326";
    constexpr double kCellDeg = 1e-5;  // about 1.1 m north, 0.85 m east
    const double gt[6] = {kOriginLonDeg - 10 * kCellDeg, kCellDeg, 0.0,
                          kOriginLatDeg + 10 * kCellDeg, 0.0,      -kCellDeg};
    std::copy(gt, gt + 6, spec.gt);
    spec.value = [](int col, int row) { return 350.0 + 0.1 * row; };
    write_geotiff(dir / "geo.tif", spec);

    const LocalFrame frame = test_frame();
    const TriangleMesh mesh = load_dem(options(dir / "geo.tif"), frame);
    ASSERT_EQ(mesh.vertices_enu.size(), 400u);
    EXPECT_EQ(mesh.triangles.size(), 722u);
    for (int row = 0; row < 20; row += 4) {
        for (int col = 0; col < 20; col += 4) {
            const glm::dvec2 lonlat = pixel_centre(spec, col, row);
            const glm::dvec3 expected = frame.enu_from_geodetic(
                {lonlat.y * kDegToRad, lonlat.x * kDegToRad, spec.value(col, row)});
            EXPECT_LT(nearest_distance(mesh.vertices_enu, expected), 1e-6);
        }
    }
}

TEST(DemLoader, FeetCrsAndFeetElevationsBecomeMetres) {
    TempDir dir;
    // NAD83 / Pennsylvania South (ftUS) covers the scene origin.
    const glm::dvec3 origin_ft =
        transform("EPSG:4326", "EPSG:2272", {kOriginLonDeg, kOriginLatDeg, 0.0});
    RasterSpec spec;
    spec.srs = "EPSG:2272";
    spec.width = spec.height = 5;
    const double gt[6] = {std::round(origin_ft.x) - 25.0, 10.0, 0.0,
                          std::round(origin_ft.y) + 25.0, 0.0,  -10.0};
    std::copy(gt, gt + 6, spec.gt);
    spec.unit = "ft";
    spec.value = [](int, int) { return 1000.0; };
    write_geotiff(dir / "feet.tif", spec);

    const TriangleMesh mesh = load_dem(options(dir / "feet.tif"), test_frame());
    ASSERT_EQ(mesh.vertices_enu.size(), 25u);
    // Vertices 0 and 1 are neighbours along a row: 10 US ft apart (Lambert scale ~1 +- 1e-4).
    EXPECT_NEAR(glm::length(mesh.vertices_enu[1] - mesh.vertices_enu[0]), 10 * 1200.0 / 3937.0,
                1e-3);
    // 1000 ft = 304.8 m ellipsoidal; NAD83 -> WGS84 may move it by a few metres at most.
    EXPECT_NEAR(mesh.vertices_enu[12].z, 304.8 - kOriginHeightM, 3.0);
}

TEST(DemLoader, MissingFileIsInputError) {
    TempDir dir;
    try {
        load_dem(options(dir / "absent.tif"), test_frame());
        FAIL() << "expected InputError";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("absent.tif"), std::string::npos) << e.what();
    }
}

TEST(DemLoader, NonRasterFileIsInputError) {
    TempDir dir;
    std::ofstream(dir / "junk.tif", std::ios::binary) << "this is not a raster\n";
    EXPECT_THROW(load_dem(options(dir / "junk.tif"), test_frame()), InputError);
}

TEST(DemLoader, RasterWithoutCrsIsInputError) {
    TempDir dir;
    RasterSpec spec = utm_raster_around_origin(4, 4);
    spec.srs = nullptr;
    write_geotiff(dir / "nocrs.tif", spec);
    try {
        load_dem(options(dir / "nocrs.tif"), test_frame());
        FAIL() << "expected InputError";
    } catch (const InputError& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find("nocrs.tif"), std::string::npos) << msg;
        EXPECT_NE(msg.find("DEM has no CRS"), std::string::npos) << msg;
    }
}

TEST(DemLoader, AllNodataIsInputError) {
    TempDir dir;
    RasterSpec spec = utm_raster_around_origin(4, 4);
    spec.nodata = -1.0;
    spec.value = [](int, int) { return -1.0; };
    write_geotiff(dir / "empty.tif", spec);
    EXPECT_THROW(load_dem(options(dir / "empty.tif"), test_frame()), InputError);
}

}  // namespace
}  // namespace photongate::sim
