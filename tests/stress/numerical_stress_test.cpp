// The numerical stress suite (issue 13, item 1): the simulator at the edges of its range, each
// case against a closed form with a tolerance from the run's own statistics.
//
// Statistics as in tests/physics (support.h: kSigmas, kTimeFloorS, total_floor): M independent
// pulses give a mean and a standard error SE; a check passes when |mean − closed form| < 5·SE
// plus the reference's own precision. The direct estimator on a plane is nearly deterministic,
// so the floors usually decide.
#include <fmt/format.h>
#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogr_spatialref.h>
#include <unistd.h>

#include <cctype>
#include <cmath>
#include <filesystem>
#include <functional>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <random>

#include "sim/capture/time_binning.h"
#include "sim/core/config.h"
#include "sim/core/error.h"
#include "sim/core/geodesy.h"
#include "sim/core/units.h"
#include "sim/scanner/beam.h"
#include "sim/scene/scene.h"
#include "sim/sim_config.h"
#include "sim/trace/embree_scene.h"
#include "tests/physics/support.h"

namespace photongate::test {
namespace {

std::string name_of(std::string n) {
    for (char& c : n)
        if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
    return n;
}

// The mean and the standard deviation of the bin centres a return is binned into: the pulse
// (Gaussian, σ) arriving at mu, binned from the gate start t0 in bins of Δ. Exact for any Δ, so
// the bins wider than the pulse (where Sheppard's Δ²/12 no longer holds) are checked too.
std::pair<double, double> binned_moments(double mu, double sigma, double t0, double delta) {
    const double lo = mu - 12 * sigma, hi = mu + 12 * sigma;
    const int64_t k0 = int64_t(std::floor((lo - t0) / delta)),
                  k1 = int64_t(std::floor((hi - t0) / delta));
    double w = 0, m1 = 0, m2 = 0;
    auto cdf = [&](double t) { return 0.5 * std::erfc(-(t - mu) / (sigma * std::sqrt(2.0))); };
    for (int64_t k = k0; k <= k1; ++k) {
        const double a = t0 + double(k) * delta, b = a + delta,
                     c = 0.5 * (a + b) - mu;  // relative to mu
        const double p = cdf(b) - cdf(a);
        w += p, m1 += p * c, m2 += p * c * c;
    }
    const double mean = m1 / w;
    return {mu + mean, std::sqrt(std::max(0.0, m2 / w - mean * mean))};
}

// ---------------------------------------------------------------------------------------------
// A flat Lambertian plane at nadir: the total against the range equation and the mean arrival
// against the radiometric integral, over platform heights, bins, gates, extinction, reflectance,
// divergence and pulse energy.

struct Case {
    std::string name;
    PlaneScenario s;
};

void PrintTo(const Case& c, std::ostream* os) {
    *os << c.name;
}

class StressPlane : public ::testing::TestWithParam<Case> {};

// What the capture itself may move a return's moments by, beyond the Monte Carlo error:
// - the node split (time_binning.h): quadratic interpolation over nodes δ apart of a pulse of
//   scale σ is within √3/27·δ³·max|g‴| ≤ 0.09·(δ/σ)³ of each bin's count, which moves the mean
//   and the spread by at most that much of σ (0 where the bins are binned exactly);
// - the span trim: at most 1e-6 of the counts dropped at each end, ~5 σ out, moving the mean by
//   ≤ 5e-6 σ and the spread by ≤ 2.5e-5 σ.
struct CaptureAllowance {
    double mean_s = 0.0, sd_s = 0.0;
};

CaptureAllowance capture_allowance(const PlaneScenario& s, double sigma) {
    const sim::PulseProfile pulse(sim::GaussianPulse{pulse_sigma(s)});
    const double delta = s.delta_ns * 1e-9;
    const sim::GateConfig gate{sim::GateConfig::Mode::kFixed, 0.0, 100 * delta, delta, 100};
    const sim::BinKernel kernel(pulse, gate);
    const double node =
        kernel.exact() ? 0.0 : 0.09 * std::pow(kernel.node_spacing_s() / sigma, 3) * sigma;
    return {node + 5e-6 * sigma, node + 2.5e-5 * sigma};
}

// The run's return against the plane's closed forms: the total against the range equation, the
// mean arrival and its spread in bin centres against the exact binned moments of the pulse at
// the round trip. `what` names the case in the messages.
void expect_plane_return(const PlaneScenario& s, const PlaneSummary& m, const std::string& what) {
    const double expect = range_equation(s);
    ASSERT_GT(expect, 0.0);
    EXPECT_NEAR(m.total.mean, expect, kSigmas * m.total.se + total_floor(expect))
        << what << ": relative error " << m.total.mean / expect - 1 << ", relative SE "
        << m.total.se / expect;
    const Expected e = expected_plane_return(s);
    const double sigma = std::sqrt(pulse_sigma(s) * pulse_sigma(s) + e.var_s);
    const auto [mean_bins, sd_bins] =
        binned_moments(e.mean_s, sigma, plane_gate_start_s(s), s.delta_ns * 1e-9);
    const CaptureAllowance a = capture_allowance(s, sigma);
    EXPECT_NEAR(m.mean_t.mean, mean_bins, kSigmas * m.mean_t.se + kTimeFloorS + a.mean_s)
        << what << ": round trip " << e.mean_s << " s; error " << (m.mean_t.mean - mean_bins)
        << " s";
    EXPECT_NEAR(m.sd_t.mean, sd_bins, kSigmas * m.sd_t.se + kTimeFloorS + a.sd_s) << what;
}

TEST_P(StressPlane, TotalIsTheRangeEquationAndMeanArrivalTheRoundTrip) {
    const PlaneScenario& s = GetParam().s;
    expect_plane_return(s, summarise(run_pulses(plane_scene_json(s))), GetParam().name);
}

std::vector<Case> plane_cases() {
    std::vector<Case> out;
    auto add = [&](std::string name, PlaneScenario s) { out.push_back({std::move(name), s}); };
    PlaneScenario base;
    base.rows = base.cols = 8, base.ifov_urad = 200.0;  // the same 1.6 mrad field, fewer pixels
    base.pulses = 8;
    // Platform heights: 100 m, 20 km, and spaceborne 300-700 km (ICESat-2-class: ~17 µrad
    // beam, 10-15 m footprint, 0.8 m telescope, 4 x 4 pixels of 20 µrad).
    {
        PlaneScenario s = base;
        s.range_m = 100.0;
        add("Altitude100m", s);
        s.range_m = 20e3, s.divergence_mrad = 0.05;
        add("Altitude20km", s);
    }
    for (double h_km : {300.0, 500.0, 700.0}) {
        PlaneScenario s = base;
        s.range_m = h_km * 1e3, s.divergence_mrad = 0.0175, s.rows = s.cols = 4, s.ifov_urad = 20.0;
        s.aperture_m = 0.8, s.energy_uj = 50.0, s.pulse_fwhm_ns = 1.5;
        add(fmt::format("Spaceborne{}km", h_km), s);
    }
    // Large local coordinates: the plane and the platform 45 km east and north of the origin
    // (vertices at the edge of the tracer's float precision, refined in double).
    {
        PlaneScenario s = base;
        s.center_enu_m = {45e3, -45e3, 0.0};
        add("FarFromTheOrigin45km", s);
    }
    // Bins from 1 ps to 10 ns (a 1 ns pulse: 1 ps bins resolve it finely, 10 ns bins hold it in
    // one or two), and a 3 ms gate of 10 ns bins (300 000 bins a pixel).
    for (double d : {0.001, 0.01, 1.0, 10.0}) {
        PlaneScenario s = base;
        s.delta_ns = d, s.rows = s.cols = 2, s.ifov_urad = 800.0;
        add(fmt::format("Bin{}ns", d), s);
    }
    {
        PlaneScenario s = base;
        s.delta_ns = 10.0, s.gate_half_ns = 1.5e6, s.rows = s.cols = 1, s.ifov_urad = 1600.0;
        s.range_m = 300e3, s.divergence_mrad = 0.05;
        add("Gate3msOf10nsBins", s);
    }
    // Extinction 0 to 0.1 /m (two-way e^-20 over 100 m), reflectance 1e-4 and 1.
    {
        PlaneScenario s = base;
        s.extinction_per_m = 0.1, s.range_m = 100.0;
        add("Extinction0p1PerMetre", s);
        s = base, s.reflectance = 1e-4;
        add("Reflectance1e-4", s);
        s.reflectance = 1.0;
        add("Reflectance1", s);
    }
    // Divergence 1 µrad (the beam inside one pixel) to 10 mrad (the field sees its centre).
    {
        PlaneScenario s = base;
        s.divergence_mrad = 0.001;
        add("Divergence1urad", s);
        s.divergence_mrad = 10.0;
        add("Divergence10mrad", s);
    }
    // Expected counts per bin from ~1e-9 (1 fJ) to ~1e9 (100 J; physically absurd, numerically
    // a test of the float counts and the trims).
    {
        PlaneScenario s = base;
        s.energy_uj = 1e-9;
        add("CountsPerBin1e-9", s);
        s.energy_uj = 1e8;
        add("CountsPerBin1e9", s);
    }
    return out;
}

INSTANTIATE_TEST_SUITE_P(Numerical, StressPlane, ::testing::ValuesIn(plane_cases()),
                         [](const ::testing::TestParamInfo<Case>& i) {
                             return name_of(i.param.name);
                         });

// The counts scale with the pulse energy exactly: the same seed draws the same samples, so from
// 1 fJ to 100 J the totals differ by the energy ratio to float rounding of the stored counts.
TEST(StressPlane, CountsScaleWithEnergyOverSeventeenDecades) {
    PlaneScenario s;
    s.rows = s.cols = 8, s.ifov_urad = 200.0, s.pulses = 3;
    s.energy_uj = 1.0;
    const std::vector<PulseTally> ref = run_pulses(plane_scene_json(s));
    for (double e : {1e-9, 1e-3, 1e3, 1e8}) {
        s.energy_uj = e;
        const std::vector<PulseTally> t = run_pulses(plane_scene_json(s));
        ASSERT_EQ(t.size(), ref.size());
        for (size_t p = 0; p < t.size(); ++p) {
            EXPECT_NEAR(t[p].total / e, ref[p].total, 1e-6 * ref[p].total)
                << e << " uJ, pulse " << p;
            EXPECT_NEAR(t[p].mean_s, ref[p].mean_s, 1e-15) << e << " uJ, pulse " << p;
        }
    }
}

// Incidence up to 89°: the tilted plane's total and mean arrival against the radiometric
// integral over the beam (the footprint stretches 11-fold at 85° and 57-fold at 89°, where the
// beam's 3σ footprint spans ±17 m of range, ±115 ns of round trip: the gate is ±400 ns so
// that the whole return is in it).
class StressIncidence : public ::testing::TestWithParam<double> {};

TEST_P(StressIncidence, TiltedPlaneMatchesTheRadiometricIntegral) {
    PlaneScenario s;
    s.rows = s.cols = 8, s.ifov_urad = 200.0, s.pulses = 8;
    s.tilt_deg = GetParam();
    s.divergence_mrad = 0.2;
    s.gate_half_ns = 400.0;
    const PlaneSummary m = summarise(run_pulses(plane_scene_json(s)));
    const Expected e = expected_plane_return(s);
    ASSERT_GT(e.total, 0.0);
    EXPECT_NEAR(m.total.mean, e.total, kSigmas * m.total.se + total_floor(e.total))
        << "tilt " << s.tilt_deg << ": relative error " << m.total.mean / e.total - 1;
    EXPECT_NEAR(m.mean_t.mean, e.mean_s,
                kSigmas * m.mean_t.se + kTimeFloorS + 1e-3 * std::sqrt(e.var_s));
}

INSTANTIATE_TEST_SUITE_P(Numerical, StressIncidence, ::testing::Values(60.0, 75.0, 85.0, 89.0),
                         [](const ::testing::TestParamInfo<double>& i) {
                             return fmt::format("Tilt{}deg", int(i.param));
                         });

// ---------------------------------------------------------------------------------------------
// DEMs at large projected coordinates: a flat GeoTIFF in UTM zone 18N (northings ~4.77e6 m,
// eastings ~2.9e5 m), elevation 150 m on the ellipsoid, under the platform at the origin and
// 30 km east of it. Its triangles come through the projection in double: the return must be
// the range equation at the surface's range. 30 km out the surface lies 70.6 m below the
// tangent plane and is tilted 0.27° to it: the closed forms take the tilt (the range equation
// of the total is the nadir one, 1.1e-5 of itself off there, inside its 1e-4 floor).

// A w×h flat raster of `elevation` m in `epsg`, its centre at projected (e, n), `cell` m pixels.
void write_flat_dem(const std::string& path, int epsg, double e, double n, double cell, int size,
                    double elevation) {
    GDALAllRegister();
    GDALDriver* drv = GetGDALDriverManager()->GetDriverByName("GTiff");
    ASSERT_NE(drv, nullptr);
    GDALDataset* ds = drv->Create(path.c_str(), size, size, 1, GDT_Float32, nullptr);
    ASSERT_NE(ds, nullptr);
    double gt[6] = {e - 0.5 * size * cell, cell, 0, n + 0.5 * size * cell, 0, -cell};
    ASSERT_EQ(ds->SetGeoTransform(gt), CE_None);
    OGRSpatialReference srs;
    ASSERT_EQ(srs.importFromEPSG(epsg), OGRERR_NONE);
    ASSERT_EQ(ds->SetSpatialRef(&srs), CE_None);
    std::vector<float> v(size_t(size) * size, float(elevation));
    ASSERT_EQ(ds->GetRasterBand(1)->RasterIO(GF_Write, 0, 0, size, size, v.data(), size, size,
                                             GDT_Float32, 0, 0, nullptr),
              CE_None);
    GDALClose(ds);
}

// Projected (easting, northing) of a geodetic point in `epsg`.
std::pair<double, double> projected(const Geodetic& g, int epsg) {
    OGRSpatialReference wgs, utm;
    wgs.importFromEPSG(4326), utm.importFromEPSG(epsg);
    wgs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    utm.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    OGRCoordinateTransformation* ct = OGRCreateCoordinateTransformation(&wgs, &utm);
    double x = g.lon_rad / kDegToRad, y = g.lat_rad / kDegToRad;
    EXPECT_TRUE(ct && ct->Transform(1, &x, &y));
    OGRCoordinateTransformation::DestroyCT(ct);
    return {x, y};
}

class StressDem : public ::testing::TestWithParam<double> {};

TEST_P(StressDem, FlatUtmDemReturnsTheRangeEquation) {
    const double east_m = GetParam();
    // The scene origin of plane_scene_json: 43° N, 77.6° W, 150 m.
    const LocalFrame frame(Geodetic{43.0 * kDegToRad, -77.6 * kDegToRad, 150.0});
    // The surface point below the platform: on the DEM (150 m on the ellipsoid), east_m east.
    Geodetic g = frame.geodetic_from_enu({east_m, 0.0, 0.0});
    g.h_m = 150.0;
    const glm::dvec3 ground = frame.enu_from_geodetic(g);
    const auto [e, n] = projected(g, 32618);
    ASSERT_GT(n, 4.7e6);
    const std::string tif =
        (std::filesystem::temp_directory_path() /
         fmt::format("photongate_stress_dem_{}_{}.tif", int(east_m), ::getpid()))
            .string();
    write_flat_dem(tif, 32618, e, n, 2.0, 300, 150.0);
    PlaneScenario s;
    s.rows = s.cols = 8, s.ifov_urad = 200.0, s.pulses = 8;
    s.center_enu_m = ground;
    // The surface's own up, leaning east by 30 km / 6371 km = 0.27° there: the closed forms take
    // that tilt (it widens the return by (1000 m · 4.7 mrad · 0.25 mrad)·2/c = 7.9 ps in
    // quadrature, 7e-14 s of its spread).
    Geodetic above = g;
    above.h_m += 1.0;
    const glm::dvec3 up = frame.enu_from_geodetic(above) - ground;
    ASSERT_NEAR(up.y, 0.0, 1e-6);
    s.tilt_deg = std::atan2(up.x, up.z) / kDegToRad;
    nlohmann::json doc = nlohmann::json::parse(plane_scene_json(s));
    doc["scene"]["geometry"] = {{{"type", "dem"}, {"path", tif}, {"material", "m"}}};
    const PlaneSummary m = summarise(run_pulses(doc.dump()));
    std::filesystem::remove(tif);
    expect_plane_return(s, m, fmt::format("{} m east, surface {} m in ENU", east_m, ground.z));
}

INSTANTIATE_TEST_SUITE_P(Numerical, StressDem, ::testing::Values(0.0, 30e3),
                         [](const ::testing::TestParamInfo<double>& i) {
                             return fmt::format("UtmDem{}kmEast", int(i.param / 1e3));
                         });

// ---------------------------------------------------------------------------------------------
// Faint air: volume backscatter down to 1e-8 /(m sr) (~6e-3 photons a pulse from 300-750 m),
// with and without extinction, against the Measures equation (tests/physics/atmosphere_test.cpp
// has the method): n = N0·T·A·β·ξ·∫ e^{-2αR}/R² dR over the gate's ranges, ξ the beam's energy
// inside the field of view. The ground (1000 m) is beyond the gate. The floor, 2e-6 of the
// expectation, is the float storage of the counts and the solver's range quadrature.

double simpson(const std::function<double(double)>& g, double a, double b, int n = 20000) {
    const double h = (b - a) / n;
    double sum = g(a) + g(b);
    for (int i = 1; i < n; ++i) sum += g(a + i * h) * (i % 2 ? 4.0 : 2.0);
    return sum * h / 3.0;
}

struct AirCase {
    double beta, alpha;
};

class StressAir : public ::testing::TestWithParam<AirCase> {};

TEST_P(StressAir, FaintBackscatterIsTheMeasuresEquation) {
    const AirCase c = GetParam();
    PlaneScenario s;
    s.rows = s.cols = 8, s.ifov_urad = 200.0, s.pulses = 8;
    nlohmann::json doc = nlohmann::json::parse(plane_scene_json(s));
    doc["scene"]["atmosphere"] = {{"extinction_per_m", c.alpha}, {"backscatter_per_m_sr", c.beta}};
    const double start_ns = std::floor(2 * 300.0 / kSpeedOfLight_mps * 1e9),
                 stop_ns = std::ceil(2 * 750.0 / kSpeedOfLight_mps * 1e9);
    doc["instrument"]["gate"] = {{"start_ns", start_ns}, {"stop_ns", stop_ns}, {"delta_ns", 1.0}};
    const PlaneSummary m = summarise(run_pulses(doc.dump()));
    const double half_fov = 0.5 * s.rows * s.ifov_urad * 1e-6;
    const double xi =
        sim::beam_fraction_in_rect(sim::BeamProfile::kGaussian, s.divergence_mrad * 1e-3, -half_fov,
                                   half_fov, -half_fov, half_fov);
    const double ra = 0.5 * kSpeedOfLight_mps * start_ns * 1e-9,
                 rb = 0.5 * kSpeedOfLight_mps * stop_ns * 1e-9;
    const double expect =
        n0_of(s) * s.optics * 0.25 * kPi * s.aperture_m * s.aperture_m * c.beta * xi *
        simpson([&](double r) { return std::exp(-2 * c.alpha * r) / (r * r); }, ra, rb);
    ASSERT_GT(expect, 0.0);
    EXPECT_NEAR(m.total.mean, expect, kSigmas * m.total.se + 2e-6 * expect)
        << "beta " << c.beta << ", alpha " << c.alpha << ": relative error "
        << m.total.mean / expect - 1;
    // The mean range of the return: ∫ R·e^{-2αR}/R² dR over ∫ e^{-2αR}/R² dR, in time.
    const double mean_r =
        simpson([&](double r) { return std::exp(-2 * c.alpha * r) / r; }, ra, rb) /
        simpson([&](double r) { return std::exp(-2 * c.alpha * r) / (r * r); }, ra, rb);
    EXPECT_NEAR(m.mean_t.mean, 2 * mean_r / kSpeedOfLight_mps,
                kSigmas * m.mean_t.se + kTimeFloorS + 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Numerical, StressAir,
                         ::testing::Values(AirCase{1e-8, 0.0}, AirCase{1e-8, 1e-3},
                                           AirCase{1e-6, 0.0}),
                         [](const ::testing::TestParamInfo<AirCase>& i) {
                             return name_of(fmt::format("Backscatter{:g}Extinction{:g}",
                                                        i.param.beta, i.param.alpha));
                         });

// ---------------------------------------------------------------------------------------------
// The tracer from orbit: rays from 500 km onto a mesh of 1 m triangles pick the triangle their
// exact (double) line crosses. In float from the orbit an oblique ray is off its line by a few
// millimetres, which picks a neighbour for about 1 % of the rays; the tracer moves far origins
// to the scene in double first (sim/trace/embree_scene.h).

TEST(StressTracer, RaysFromOrbitHitTheTriangleTheirExactLineCrosses) {
    using namespace photongate::sim;
    constexpr int kCells = 40;
    TriangleMesh mesh;
    mesh.name = "grid";
    for (int j = 0; j <= kCells; ++j)
        for (int i = 0; i <= kCells; ++i) mesh.vertices_enu.push_back({i - 20.0, j - 20.0, 0.0});
    auto vid = [](int i, int j) { return uint32_t(j * (kCells + 1) + i); };
    for (int j = 0; j < kCells; ++j)
        for (int i = 0; i < kCells; ++i) {
            // Lower-right and upper-left of each cell, split along its (i, j)-(i+1, j+1) diagonal.
            mesh.triangles.push_back({vid(i, j), vid(i + 1, j), vid(i + 1, j + 1)});
            mesh.triangles.push_back({vid(i, j), vid(i + 1, j + 1), vid(i, j + 1)});
            mesh.material.push_back(0), mesh.material.push_back(0);
        }
    Scene scene{LocalFrame(Geodetic{0.7, 0.2, 0.0}), {}, {}, std::nullopt, {}, {}, 0, false};
    scene.meshes = {mesh};
    scene.triangle_count = mesh.triangles.size();
    const EmbreeScene tracer(scene);
    std::mt19937_64 gen(11);
    std::uniform_real_distribution<double> u(-19.9, 19.9);
    // Off to one side (5.7° off nadir) at coordinates float cannot hold: rounded to float, the
    // origin moves by up to 2 mm across and 16 mm along, the direction by 2 mm at the ground.
    const glm::dvec3 orbit(40012.3456, -30021.7731, 500123.4567);
    std::vector<Ray> rays;
    std::vector<uint32_t> expect;
    while (rays.size() < 4000) {
        const glm::dvec3 target(u(gen), u(gen), 0.0);
        const double fx = target.x - std::floor(target.x), fy = target.y - std::floor(target.y);
        // Not within 10 µm of an edge or the diagonal, where the choice is rounding's.
        if (std::min({fx, 1 - fx, fy, 1 - fy, std::abs(fx - fy)}) < 1e-5) continue;
        const int i = int(std::floor(target.x + 20.0)), j = int(std::floor(target.y + 20.0));
        expect.push_back(uint32_t(2 * (j * kCells + i) + (fy > fx ? 1 : 0)));
        rays.push_back({orbit, glm::normalize(target - orbit), 1e30});
    }
    std::vector<Hit> hits(rays.size());
    tracer.intersect(rays, hits, false);
    int wrong = 0, missed = 0;
    double worst_m = 0.0;
    for (size_t k = 0; k < rays.size(); ++k) {
        if (!hits[k].valid) {
            ++missed;
            continue;
        }
        wrong += hits[k].triangle != expect[k];
        const glm::dvec3 exact =
            rays[k].origin_enu + (-rays[k].origin_enu.z / rays[k].dir_enu.z) * rays[k].dir_enu;
        worst_m = std::max(worst_m, glm::length(hits[k].p_enu - exact));
    }
    EXPECT_EQ(missed, 0);
    EXPECT_EQ(wrong, 0) << "of " << rays.size();
    // The hit point from the double refinement: the line's own point, to rounding at 500 km.
    EXPECT_LT(worst_m, 1e-6);
    // Shadow rays from orbit see the same mesh: toward a point 1 m below it, blocked; toward a
    // point above it, free.
    std::vector<Ray> shadow;
    for (size_t k = 0; k < 64; ++k) {
        const glm::dvec3 below =
            rays[k].origin_enu +
            (-(rays[k].origin_enu.z + 1.0) / rays[k].dir_enu.z) * rays[k].dir_enu;
        shadow.push_back(
            {rays[k].origin_enu, rays[k].dir_enu, glm::length(below - rays[k].origin_enu)});
        shadow.push_back(
            {rays[k].origin_enu, rays[k].dir_enu, glm::length(below - rays[k].origin_enu) - 2.0});
    }
    std::vector<uint8_t> blocked(shadow.size(), 7);
    tracer.occluded(shadow, blocked, false);
    for (size_t k = 0; k < shadow.size(); ++k) EXPECT_EQ(int(blocked[k]), k % 2 == 0 ? 1 : 0) << k;
}

// ---------------------------------------------------------------------------------------------
// Out of scope: refused with the key and the range, not simulated into garbage.

TEST(StressLimits, PlatformBeyondOneThousandKilometresIsRefusedByName) {
    PlaneScenario s;
    nlohmann::json doc = nlohmann::json::parse(plane_scene_json(s));
    doc["platform"]["static"]["position_enu_m"] = {0.0, 0.0, 1.5e6};
    try {
        run_pulses(doc.dump());
        ADD_FAILURE() << "a platform 1500 km up was accepted";
    } catch (const std::exception& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("platform.static.position_enu_m"), std::string::npos) << what;
        EXPECT_NE(what.find("[-1e+06, 1e+06] m"), std::string::npos) << what;
    }
    doc["platform"]["static"]["position_enu_m"] = {0.0, 0.0, -6e5};
    try {
        run_pulses(doc.dump());
        ADD_FAILURE() << "a platform 600 km below the origin was accepted";
    } catch (const std::exception& e) {
        EXPECT_NE(std::string(e.what()).find("at least -50 km"), std::string::npos) << e.what();
    }
    // East and north stay within 50 km of the origin (the local frame's tangent plane).
    doc["platform"]["static"]["position_enu_m"] = {60e3, 0.0, 1000.0};
    try {
        run_pulses(doc.dump());
        ADD_FAILURE() << "a platform 60 km east of the origin was accepted";
    } catch (const std::exception& e) {
        EXPECT_NE(std::string(e.what()).find("within ±50 km"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace photongate::test
