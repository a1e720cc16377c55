// The numerical stress suite (issue 13, item 1): the simulator at the edges of its range, each
// case against a closed form with a tolerance from the run's own statistics.
//
// Statistics as in tests/physics (support.h: kSigmas, kTimeFloorS, total_floor): M independent
// pulses give a mean and a standard error SE; a check passes when |mean − closed form| < 5·SE
// plus the reference's own precision. The direct estimator on a plane is nearly deterministic,
// so the floors usually decide.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <random>

#include "sim/capture/time_binning.h"
#include "sim/core/config.h"
#include "sim/core/error.h"
#include "sim/core/units.h"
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

TEST_P(StressPlane, TotalIsTheRangeEquationAndMeanArrivalTheRoundTrip) {
    const PlaneScenario& s = GetParam().s;
    const PlaneSummary m = summarise(run_pulses(plane_scene_json(s)));
    const double expect = range_equation(s);
    ASSERT_GT(expect, 0.0);
    EXPECT_NEAR(m.total.mean, expect, kSigmas * m.total.se + total_floor(expect))
        << "relative error " << m.total.mean / expect - 1 << ", relative SE "
        << m.total.se / expect;
    const Expected e = expected_plane_return(s);
    const double sigma = std::sqrt(pulse_sigma(s) * pulse_sigma(s) + e.var_s);
    const auto [mean_bins, sd_bins] =
        binned_moments(e.mean_s, sigma, plane_gate_start_s(s), s.delta_ns * 1e-9);
    const CaptureAllowance a = capture_allowance(s, sigma);
    // The mean arrival in bin centres: exact binned moments of the pulse at the round trip.
    EXPECT_NEAR(m.mean_t.mean, mean_bins, kSigmas * m.mean_t.se + kTimeFloorS + a.mean_s)
        << "round trip " << e.mean_s << " s; error " << (m.mean_t.mean - mean_bins) << " s";
    EXPECT_NEAR(m.sd_t.mean, sd_bins, kSigmas * m.sd_t.se + kTimeFloorS + a.sd_s);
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

// Incidence up to 85°: the tilted plane's total and mean arrival against the radiometric
// integral over the beam (the footprint stretches 11-fold at 85°).
class StressIncidence : public ::testing::TestWithParam<double> {};

TEST_P(StressIncidence, TiltedPlaneMatchesTheRadiometricIntegral) {
    PlaneScenario s;
    s.rows = s.cols = 8, s.ifov_urad = 200.0, s.pulses = 8;
    s.tilt_deg = GetParam();
    s.divergence_mrad = 0.2;
    const PlaneSummary m = summarise(run_pulses(plane_scene_json(s)));
    const Expected e = expected_plane_return(s);
    ASSERT_GT(e.total, 0.0);
    EXPECT_NEAR(m.total.mean, e.total, kSigmas * m.total.se + total_floor(e.total))
        << "tilt " << s.tilt_deg << ": relative error " << m.total.mean / e.total - 1;
    EXPECT_NEAR(m.mean_t.mean, e.mean_s,
                kSigmas * m.mean_t.se + kTimeFloorS + 1e-3 * std::sqrt(e.var_s));
}

INSTANTIATE_TEST_SUITE_P(Numerical, StressIncidence, ::testing::Values(60.0, 75.0, 85.0),
                         [](const ::testing::TestParamInfo<double>& i) {
                             return fmt::format("Tilt{}deg", int(i.param));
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
