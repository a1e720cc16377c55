// Voxel media (sim/scene/voxel_grid.h, the `voxels` medium of sim/scene/medium.h): the grid
// traversal against fine sampling of the cell lookup, a grid of one value against the box, a
// GeoTIFF grid placed where its CRS says (checked through OSR independently of the loader), and
// the bad files and keys.
#include <fmt/format.h>
#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogr_spatialref.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <random>
#include <vector>

#include "sim/core/config.h"
#include "sim/core/error.h"
#include "sim/core/h5.h"
#include "sim/core/units.h"
#include "sim/scene/medium.h"
#include "tests/support/test_support.h"

namespace photongate::sim {
namespace {

namespace fs = std::filesystem;

fs::path dir() {
    static const fs::path d = [] {
        fs::path p = fs::temp_directory_path() / fmt::format("pg_voxel_test_{}", ::getpid());
        fs::create_directories(p);
        return p;
    }();
    return d;
}

// A sheared, rotated, anisotropic grid with some empty cells.
VoxelGrid random_grid(std::mt19937_64& gen) {
    const int nx = 7, ny = 5, nz = 4;
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<float> v(size_t(nx) * ny * nz);
    for (float& x : v) x = u(gen) < 0.3 ? 0.0f : float(0.05 + u(gen));
    glm::dmat3 m(1.3, 0.4, 0.0,    // i step
                 -0.5, 2.1, 0.1,   // j step
                 0.05, 0.0, 0.7);  // k step
    return VoxelGrid(nx, ny, nz, {-3.0, 2.0, 1.0}, m, std::move(v));
}

TEST(VoxelGrid, TraversalIntegralIsTheLineIntegralOfTheCellValues) {
    std::mt19937_64 gen(7);
    const VoxelGrid g = random_grid(gen);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const glm::dvec3 lo = g.lo_enu(), hi = g.hi_enu(), centre = 0.5 * (lo + hi);
    for (int r = 0; r < 300; ++r) {
        // From outside the bounds through a random point inside them.
        const glm::dvec3 through = lo + glm::dvec3(u(gen), u(gen), u(gen)) * (hi - lo);
        const glm::dvec3 d = glm::normalize(glm::dvec3(u(gen) - 0.5, u(gen) - 0.5, u(gen) - 0.5));
        const glm::dvec3 o = through - 30.0 * d;
        const double t1 = 60.0;
        double traversed = 0.0, last_t1 = -1.0, last_v = -1.0;
        g.traverse(o, d, 0.0, t1, [&](double ta, double tb, double v) {
            EXPECT_GT(tb, ta);
            EXPECT_GE(ta, last_t1 - 1e-12);
            EXPECT_GT(v, 0.0);
            if (std::abs(ta - last_t1) < 1e-12)
                EXPECT_NE(v, last_v) << "equal neighbours are one run";
            traversed += (tb - ta) * v;
            last_t1 = tb, last_v = v;
        });
        // Midpoint sampling: wrong by at most one step's worth at each cell face crossed.
        const int n = 200000;
        const double dt = t1 / n;
        double sampled = 0.0;
        for (int k = 0; k < n; ++k) sampled += g.at(o + (k + 0.5) * dt * d) * dt;
        const double crossings = 2.0 * (7 + 5 + 4) + 2.0;
        EXPECT_NEAR(traversed, sampled, crossings * dt * g.max_value()) << "ray " << r;
    }
    (void)centre;
}

TEST(VoxelGrid, AxisRaysSumTheirColumnAndRaysOnFacesOrOutsideAreFinite) {
    std::vector<float> v(3 * 2 * 4);
    for (size_t k = 0; k < v.size(); ++k) v[k] = float(0.1 * (k + 1));
    const VoxelGrid g(3, 2, 4, {0, 0, 0}, glm::dmat3(2.0, 0, 0, 0, 3.0, 0, 0, 0, 0.5), v);
    EXPECT_DOUBLE_EQ(g.cell_volume_m3(), 3.0);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 2; ++j) {
            double column = 0.0, expect = 0.0;
            g.traverse({2.0 * i + 1.0, 3.0 * j + 1.5, 10.0}, {0, 0, -1}, 0.0, 100.0,
                       [&](double a, double b, double x) { column += (b - a) * x; });
            for (int k = 0; k < 4; ++k) expect += 0.5 * g.value(i, j, k);
            EXPECT_NEAR(column, expect, 1e-12) << i << "," << j;
        }
    // Along a face between two columns: one of the two columns, nothing else, and no hang.
    double face = 0.0;
    g.traverse({2.0, 1.5, 10.0}, {0, 0, -1}, 0.0, 100.0,
               [&](double a, double b, double x) { face += (b - a) * x; });
    double c0 = 0.0, c1 = 0.0;
    for (int k = 0; k < 4; ++k) c0 += 0.5 * g.value(0, 0, k), c1 += 0.5 * g.value(1, 0, k);
    EXPECT_TRUE(std::abs(face - c0) < 1e-12 || std::abs(face - c1) < 1e-12) << face;
    int calls = 0;
    g.traverse({-5, -5, -5}, {0, 0, 1}, 0.0, 100.0,
               [&](double, double, double) { ++calls; });  // misses
    g.traverse({1, 1, 1}, {1, 0, 0}, 0.0, 0.0,
               [&](double, double, double) { ++calls; });  // empty range
    EXPECT_EQ(calls, 0);
}

void write_h5(const fs::path& p, const std::string& name, const std::vector<float>& v,
              std::vector<uint64_t> dims) {
    h5::File f = h5::File::create(p);
    f.write<float>(name, std::span<const float>(v), dims);
    f.close();
}

Media read(const std::string& media_json) {
    ConfigDocument doc = ConfigDocument::from_text(R"({"media": )" + media_json + "}",
                                                   dir() / "scene.json", dir().string());
    ConfigReader r = doc.root();
    Media m = read_media(r, LocalFrame(Geodetic{43.0 * kDegToRad, -75.0 * kDegToRad, 100.0}));
    doc.finish();
    return m;
}

// 0.375 is exact in float32 (the grid's storage), so the grid is the box to rounding.
TEST(VoxelMedia, AGridOfOneValueIsTheBox) {
    write_h5(dir() / "uniform.h5", "leaf_area_density", std::vector<float>(4 * 3 * 5, 0.375f),
             {3, 4, 5});
    const std::string leaves =
        R"("leaf_angle_distribution": "planophile", "leaf_reflectance": 0.45, "leaf_transmittance": 0.4)";
    const Media grid = read(
        R"([{"type": "voxels", "leaf_area_density_m2_m3": "uniform.h5", "voxel_m": 2, "cell_m": 4,
                                 "min_enu_m": [-10, -8, 5], )" +
        leaves + "}]");
    const Media box = read(
        R"([{"type": "box", "min_enu_m": [-10, -8, 5], "max_enu_m": [10, 8, 11], "leaf_area_density_m2_m3": 0.375, )" +
        leaves + "}]");
    ASSERT_EQ(grid.size(), 1u);
    EXPECT_EQ(grid[0].box.lo, box[0].box.lo);
    EXPECT_EQ(grid[0].box.hi, box[0].box.hi);
    EXPECT_NEAR(grid[0].grid->integral(), 0.375 * 20 * 16 * 6, 1e-9);
    std::mt19937_64 gen(3);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<MediumInterval> iv;
    for (int r = 0; r < 200; ++r) {
        const glm::dvec3 o(40 * u(gen) - 20, 40 * u(gen) - 20, 30.0);
        const glm::dvec3 d = glm::normalize(glm::dvec3(u(gen) - 0.5, u(gen) - 0.5, -1.0));
        const double a = grid.optical_depth_ray(o, d, 100.0),
                     b = box.optical_depth_ray(o, d, 100.0);
        EXPECT_NEAR(a, b, 1e-12 * (1 + b));
        grid.intervals(o, d, 100.0, iv);
        EXPECT_LE(iv.size(), 1u) << "one value: one run";
        const double uu = 0.05 + 0.9 * u(gen);
        const auto x = grid.sample_interaction(o, d, 100.0, uu),
                   y = box.sample_interaction(o, d, 100.0, uu);
        ASSERT_EQ(x.has_value(), y.has_value());
        if (x) EXPECT_NEAR(x->t, y->t, 1e-9);
    }
}

TEST(VoxelMedia, DensityScalesTheMattersCoefficientsCellByCell) {
    // Two layers of 1 m: density 2 below, 0.5 above.
    write_h5(dir() / "smoke.h5", "density", {2.0f, 0.5f}, {2, 1, 1});
    const Media m = read(
        R"([{"type": "voxels", "density": "smoke.h5", "voxel_m": 1, "cell_m": 10, "min_enu_m": [0, 0, 0],
                              "scattering_per_m": 0.03, "absorption_per_m": 0.01}])");
    // Straight down through both layers: (2 + 0.5) · 0.04 · 1 m.
    EXPECT_NEAR(m.optical_depth_ray({5, 5, 3}, {0, 0, -1}, 10.0), 0.1, 1e-12);
    // At 60° off vertical: twice the path.
    const glm::dvec3 d(std::sin(kPi / 3), 0.0, -std::cos(kPi / 3));
    EXPECT_NEAR(m.optical_depth_ray(glm::dvec3(2, 5, 2) - d * 0.0, d, 100.0), 0.2, 1e-12);
    std::vector<MediumInterval> iv;
    m.intervals({5, 5, 3}, {0, 0, -1}, 10.0, iv);
    ASSERT_EQ(iv.size(), 2u);
    EXPECT_DOUBLE_EQ(iv[0].density, 0.5);
    EXPECT_DOUBLE_EQ(iv[1].density, 2.0);
    EXPECT_NEAR(iv[0].t0, 1.0, 1e-12);
    EXPECT_NEAR(iv[1].t1, 3.0, 1e-12);
}

// A CRS from its EPSG code, in longitude/easting-first order.
OGRSpatialReference srs(int epsg) {
    OGRSpatialReference r;
    EXPECT_EQ(r.importFromEPSG(epsg), OGRERR_NONE) << "EPSG:" << epsg;
    r.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    return r;
}

// A GeoTIFF in UTM 18N around the scene origin: a point at a cell's centre, taken CRS →
// geodetic by OSR here and to ENU by the scene's frame, holds that cell's value.
TEST(VoxelMedia, AGeoTiffGridLandsWhereItsCrsSays) {
    GDALAllRegister();
    const OGRSpatialReference utm = srs(32618), geo = srs(4979);
    OGRCoordinateTransformation* to_utm = OGRCreateCoordinateTransformation(&geo, &utm);
    OGRCoordinateTransformation* to_geo = OGRCreateCoordinateTransformation(&utm, &geo);
    double x = -75.0, y = 43.0, z = 100.0;
    ASSERT_TRUE(to_utm->Transform(1, &x, &y, &z));
    const int nx = 40, ny = 30, nz = 3;
    const double cell = 5.0, x0 = std::floor(x) - 100.0,
                 y0 = std::floor(y) + 75.0;  // the origin inside
    const fs::path tif = dir() / "lad.tif";
    {
        GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create(
            tif.c_str(), nx, ny, nz, GDT_Float32, nullptr);
        double gt[6] = {x0, cell, 0.0, y0, 0.0, -cell};
        ds->SetGeoTransform(gt);
        ds->SetSpatialRef(&utm);
        std::vector<float> band(size_t(nx) * ny);
        for (int k = 0; k < nz; ++k) {
            for (int r = 0; r < ny; ++r)
                for (int c = 0; c < nx; ++c)
                    band[size_t(r) * nx + c] = float(1 + k + 0.01 * r + 0.0001 * c);
            (void)ds->GetRasterBand(k + 1)->RasterIO(GF_Write, 0, 0, nx, ny, band.data(), nx, ny,
                                                     GDT_Float32, 0, 0, nullptr);
        }
        GDALClose(ds);
    }
    const Media m = read(
        R"([{"type": "voxels", "leaf_area_density_m2_m3": "lad.tif", "voxel_m": 2, "bottom_m": 110,
                              "leaf_reflectance": 0.4, "leaf_transmittance": 0.4}])");
    const LocalFrame frame(Geodetic{43.0 * kDegToRad, -75.0 * kDegToRad, 100.0});
    const VoxelGrid& g = *m[0].grid;
    ASSERT_EQ(g.nx(), nx);
    ASSERT_EQ(g.nz(), nz);
    for (const auto& [c, r, k] :
         {std::tuple{0, 0, 0}, {39, 29, 2}, {20, 15, 1}, {3, 27, 0}, {38, 1, 2}}) {
        double px = x0 + (c + 0.5) * cell, py = y0 - (r + 0.5) * cell, h = 110.0 + (k + 0.5) * 2.0;
        ASSERT_TRUE(to_geo->Transform(1, &px, &py, &h));
        const glm::dvec3 p = frame.enu_from_geodetic({py * kDegToRad, px * kDegToRad, h});
        EXPECT_FLOAT_EQ(float(g.at(p)), float(1 + k + 0.01 * r + 0.0001 * c))
            << c << "," << r << "," << k;
        // 40 cm off the centre still inside (the fit is good to millimetres at this size).
        EXPECT_FLOAT_EQ(float(g.at(p + glm::dvec3(0.4 * cell, -0.4 * cell, 0.8))),
                        float(1 + k + 0.01 * r + 0.0001 * c));
    }
    OGRCoordinateTransformation::DestroyCT(to_utm);
    OGRCoordinateTransformation::DestroyCT(to_geo);
}

// A closed OBJ as a medium: a cube of 4 m on a 1 m grid is the box exactly; a UV sphere's voxel
// volume is the polyhedron's (divergence theorem) within half a voxel times its surface; an open
// mesh (a face missing) is refused.
std::string uv_sphere_obj(double r, int n_lat, int n_lon) {
    std::string s;
    s += fmt::format("v 0 0 {}\n", r);
    for (int i = 1; i < n_lat; ++i)
        for (int j = 0; j < n_lon; ++j) {
            const double th = kPi * i / n_lat, ph = 2 * kPi * j / n_lon;
            s += fmt::format("v {} {} {}\n", r * std::sin(th) * std::cos(ph),
                             r * std::sin(th) * std::sin(ph), r * std::cos(th));
        }
    s += fmt::format("v 0 0 {}\n", -r);
    auto ring = [&](int i, int j) { return 2 + (i - 1) * n_lon + (j % n_lon); };
    for (int j = 0; j < n_lon; ++j) s += fmt::format("f 1 {} {}\n", ring(1, j), ring(1, j + 1));
    for (int i = 1; i + 1 < n_lat; ++i)
        for (int j = 0; j < n_lon; ++j)
            s += fmt::format("f {} {} {} {}\n", ring(i, j), ring(i + 1, j), ring(i + 1, j + 1),
                             ring(i, j + 1));
    const int south = 2 + (n_lat - 1) * n_lon;
    for (int j = 0; j < n_lon; ++j)
        s += fmt::format("f {} {} {}\n", south, ring(n_lat - 1, j + 1), ring(n_lat - 1, j));
    return s;
}

TEST(VoxelMedia, AClosedObjIsVoxelisedByItsInside) {
    const std::string cube =
        "v 0 0 0\nv 4 0 0\nv 4 4 0\nv 0 4 0\nv 0 0 4\nv 4 0 4\nv 4 4 4\nv 0 4 4\n"
        "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
    std::ofstream(dir() / "cube.obj") << cube;
    const std::string fog = R"("scattering_per_m": 0.02, "absorption_per_m": 0.01})";
    const Media obj =
        read(R"([{"type": "obj", "path": "cube.obj", "offset_enu_m": [10, 20, 5], "voxel_m": 1, )" +
             fog + "]");
    const Media box = read(
        R"([{"type": "box", "min_enu_m": [10, 20, 5], "max_enu_m": [14, 24, 9], )" + fog + "]");
    ASSERT_EQ(obj[0].grid->nonzero_cells(), 64u);
    EXPECT_EQ(obj[0].box.lo, box[0].box.lo);
    EXPECT_EQ(obj[0].box.hi, box[0].box.hi);
    std::mt19937_64 gen(5);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int r = 0; r < 100; ++r) {
        const glm::dvec3 o(12 + 20 * (u(gen) - 0.5), 22 + 20 * (u(gen) - 0.5), 30);
        const glm::dvec3 d = glm::normalize(glm::dvec3(12, 22, 7) +
                                            glm::dvec3(3 * u(gen), 3 * u(gen), 3 * u(gen)) - o);
        EXPECT_NEAR(obj.optical_depth_ray(o, d, 100.0), box.optical_depth_ray(o, d, 100.0), 1e-12);
    }

    const double r = 5.0;
    const int n_lat = 24, n_lon = 48;
    std::ofstream(dir() / "sphere.obj") << uv_sphere_obj(r, n_lat, n_lon);
    const Media sphere = read(
        R"([{"type": "obj", "path": "sphere.obj", "voxel_m": 0.25, "leaf_area_density_m2_m3": 0.5,
                                   "leaf_reflectance": 0.4, "leaf_transmittance": 0.4}])");
    // The polyhedron's volume and area from its triangles (the OBJ's quads fan-split as the loader
    // does).
    double volume = 0.0, area = 0.0;
    {
        std::vector<glm::dvec3> v = {{0, 0, r}};
        for (int i = 1; i < n_lat; ++i)
            for (int j = 0; j < n_lon; ++j) {
                const double th = kPi * i / n_lat, ph = 2 * kPi * j / n_lon;
                v.push_back({r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph),
                             r * std::cos(th)});
            }
        v.push_back({0, 0, -r});
        auto ring = [&](int i, int j) { return size_t(1 + (i - 1) * n_lon + (j % n_lon)); };
        auto tri = [&](size_t a, size_t b, size_t c) {
            volume += glm::dot(v[a], glm::cross(v[b], v[c])) / 6.0;
            area += 0.5 * glm::length(glm::cross(v[b] - v[a], v[c] - v[a]));
        };
        for (int j = 0; j < n_lon; ++j) tri(0, ring(1, j), ring(1, j + 1));
        for (int i = 1; i + 1 < n_lat; ++i)
            for (int j = 0; j < n_lon; ++j)
                tri(ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)),
                    tri(ring(i, j), ring(i + 1, j + 1), ring(i, j + 1));
        for (int j = 0; j < n_lon; ++j)
            tri(v.size() - 1, ring(n_lat - 1, j + 1), ring(n_lat - 1, j));
    }
    const VoxelGrid& g = *sphere[0].grid;
    const double voxel_volume = double(g.nonzero_cells()) * g.cell_volume_m3();
    EXPECT_NEAR(voxel_volume, volume, 0.5 * 0.25 * area) << "polyhedron " << volume;
    EXPECT_NEAR(g.integral(), voxel_volume, 1e-9);
    EXPECT_DOUBLE_EQ(sphere[0].leaf_area_density, 0.5);
    // Through the centre along a nudged axis: 2r of LAD 0.5 within a voxel at each end.
    const double column = sphere.optical_depth_ray({0.01, 0.02, 20}, {0, 0, -1}, 100.0) /
                          sphere[0].extinction({0, 0, -1});
    EXPECT_NEAR(column, 2 * r, 0.25);

    // Open: the top face missing.
    std::ofstream(dir() / "open.obj")
        << "v 0 0 0\nv 4 0 0\nv 4 4 0\nv 0 4 0\nv 0 0 4\nv 4 0 4\nv 4 4 4\nv 0 4 4\n"
           "f 1 4 3 2\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
    test::expect_names_all(
        test::config_error_of(
            [&] { read(R"([{"type": "obj", "path": "open.obj", "voxel_m": 1, )" + fog + "]"); }),
        {"media[0].path", "open.obj", "not closed"});
}

// Two adjacent tiles of one UTM raster 2.6° west of the zone's central meridian: grid convergence
// (1.8° here) turns both against ENU, so their bounding boxes overlap by metres while the tiles
// only touch; they load, and a tile shifted 10 m into its neighbour is refused.
TEST(VoxelMedia, AdjacentTilesOfOneRasterTouchWithoutOverlapping) {
    GDALAllRegister();
    const OGRSpatialReference utm = srs(32618), geo = srs(4979);
    OGRCoordinateTransformation* to_utm = OGRCreateCoordinateTransformation(&geo, &utm);
    double x = -77.6, y = 43.0, z = 100.0;
    ASSERT_TRUE(to_utm->Transform(1, &x, &y, &z));
    OGRCoordinateTransformation::DestroyCT(to_utm);
    auto tile = [&](const std::string& name, double x0) {
        GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create(
            (dir() / name).c_str(), 100, 100, 2, GDT_Float32, nullptr);
        double gt[6] = {x0, 2.0, 0.0, std::floor(y) + 100.0, 0.0, -2.0};
        ds->SetGeoTransform(gt);
        ds->SetSpatialRef(&utm);
        std::vector<float> band(100 * 100, 0.2f);
        for (int k = 1; k <= 2; ++k)
            (void)ds->GetRasterBand(k)->RasterIO(GF_Write, 0, 0, 100, 100, band.data(), 100, 100,
                                                 GDT_Float32, 0, 0, nullptr);
        GDALClose(ds);
    };
    const double x0 = std::floor(x) - 200.0;
    tile("west.tif", x0);
    tile("east.tif", x0 + 200.0);
    tile("east_shifted.tif", x0 + 190.0);
    auto media = [](const std::string& a, const std::string& b) {
        const std::string leaves =
            R"(, "voxel_m": 1, "bottom_m": 100, "leaf_reflectance": 0.4, "leaf_transmittance": 0.4})";
        return R"([{"type": "voxels", "leaf_area_density_m2_m3": ")" + a + "\"" + leaves +
               R"(, {"type": "voxels", "leaf_area_density_m2_m3": ")" + b + "\"" + leaves + "]";
    };
    ConfigDocument doc =
        ConfigDocument::from_text(R"({"media": )" + media("west.tif", "east.tif") + "}",
                                  dir() / "scene.json", dir().string());
    ConfigReader r = doc.root();
    const Media m = read_media(r, LocalFrame(Geodetic{43.0 * kDegToRad, -77.6 * kDegToRad, 100.0}));
    ASSERT_EQ(m.size(), 2u);
    double overlap_x = m[0].box.hi.x - m[1].box.lo.x;
    EXPECT_GT(overlap_x, 0.5) << "the bounding boxes overlap (the case this test is for)";
    test::expect_names_all(
        test::config_error_of([&] {
            ConfigDocument d2 = ConfigDocument::from_text(
                R"({"media": )" + media("west.tif", "east_shifted.tif") + "}", dir() / "scene.json",
                dir().string());
            ConfigReader r2 = d2.root();
            read_media(r2, LocalFrame(Geodetic{43.0 * kDegToRad, -77.6 * kDegToRad, 100.0}));
        }),
        {"media[1].leaf_area_density_m2_m3", "overlaps"});
}

TEST(VoxelMedia, BadGridsAndKeysAreClearErrors) {
    const std::string tail =
        R"(, "voxel_m": 1, "min_enu_m": [0, 0, 0], "leaf_reflectance": 0.4, "leaf_transmittance": 0.4}])";
    auto voxels = [&](const std::string& file) {
        return R"([{"type": "voxels", "leaf_area_density_m2_m3": ")" + file + "\"" + tail;
    };
    write_h5(dir() / "negative.h5", "leaf_area_density", {0.1f, -0.2f, 0.3f, 0.0f}, {1, 2, 2});
    test::expect_names_all(test::config_error_of([&] { read(voxels("negative.h5")); }),
                           {"negative.h5", "leaf_area_density[0][0][1]", "-0.2", "[0, 100]"});
    write_h5(dir() / "flat.h5", "leaf_area_density", {0.1f, 0.2f}, {1, 2});
    test::expect_names_all(test::config_error_of([&] { read(voxels("flat.h5")); }),
                           {"flat.h5", "3 ("});
    write_h5(dir() / "other.h5", "lad", {0.1f}, {1, 1, 1});
    test::expect_names_all(test::config_error_of([&] { read(voxels("other.h5")); }),
                           {"other.h5", "no dataset 'leaf_area_density'"});
    test::expect_names_all(test::config_error_of([&] { read(voxels("missing.h5")); }),
                           {"media[0].leaf_area_density_m2_m3", "no such file"});
    test::expect_names_all(test::config_error_of([&] {
                               read(R"([{"type": "voxels", "leaf_area_density_m2_m3": 0.3)" + tail);
                           }),
                           {"media[0].leaf_area_density_m2_m3", "takes a file"});
    // Two grids whose bounds overlap.
    write_h5(dir() / "one.h5", "leaf_area_density", {0.1f}, {1, 1, 1});
    test::expect_names_all(
        test::config_error_of([&] {
            read(
                R"([{"type": "voxels", "leaf_area_density_m2_m3": "one.h5", "voxel_m": 2, "min_enu_m": [0, 0, 0],
                                         "leaf_reflectance": 0.4, "leaf_transmittance": 0.4},
                                        {"type": "box", "min_enu_m": [1, 1, 1], "max_enu_m": [3, 3, 3], "scattering_per_m": 0.1}])");
        }),
        {"media[1].min_enu_m", "overlaps", "media[0] (voxels one.h5)"});
    // A GeoTIFF without a CRS, and one far too large for one affine grid.
    GDALAllRegister();
    auto make_tif = [](const fs::path& p, int n, double cell, bool crs) {
        GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create(
            p.c_str(), n, n, 1, GDT_Float32, nullptr);
        double gt[6] = {500000.0 - 0.5 * n * cell,  cell, 0.0,
                        4760000.0 + 0.5 * n * cell, 0.0,  -cell};
        ds->SetGeoTransform(gt);
        if (crs) {
            OGRSpatialReference utm;
            utm.importFromEPSG(32618);
            ds->SetSpatialRef(&utm);
        }
        GDALClose(ds);
    };
    make_tif(dir() / "nocrs.tif", 4, 5.0, false);
    test::expect_names_all(
        test::config_error_of([&] {
            read(
                R"([{"type": "voxels", "leaf_area_density_m2_m3": "nocrs.tif", "voxel_m": 1, "bottom_m": 0,
                                         "leaf_reflectance": 0.4, "leaf_transmittance": 0.4}])");
        }),
        {"nocrs.tif", "no CRS"});
    make_tif(dir() / "huge.tif", 100, 2000.0, true);
    test::expect_names_all(
        test::config_error_of([&] {
            read(
                R"([{"type": "voxels", "leaf_area_density_m2_m3": "huge.tif", "voxel_m": 1, "bottom_m": 0,
                                         "leaf_reflectance": 0.4, "leaf_transmittance": 0.4}])");
        }),
        {"huge.tif", "too large to be one affine grid", "split it"});
}

}  // namespace
}  // namespace photongate::sim
