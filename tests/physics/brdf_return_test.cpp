// Returns from non-Lambertian surfaces through the whole simulator (issue 12, item 1): the rough
// diffuse and glossy planes against the radiometric integral with the model's own f_r (the unit
// tests check f_r itself against its defining properties; here the estimators must carry it with
// the right angles, monostatic and tilted), and the mirror against closed forms that involve no
// BRDF value at all: the source's image at nadir, nothing from a tilted mirror, and a periscope
// (down onto a 45° mirror, across to a wall), which must equal the unfolded nadir geometry times
// R² at the unfolded range.
//
// Statistics as in range_equation_test.cpp: pulses are independent replicates, k = 5 standard
// errors (Student t, 11 degrees of freedom), plus the reference's own quadrature floor (1e-4 of
// the total) for the beam-integral checks.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <glm/geometric.hpp>
#include <memory>

#include "sim/core/units.h"
#include "sim/scanner/beam.h"
#include "sim/scene/material.h"
#include "tests/physics/support.h"

namespace photongate::test {
namespace {

double n0_of(double energy_uj) {
    return energy_uj * 1e-6 * 1064e-9 / (kPlanck_js * kSpeedOfLight_mps);
}

struct BrdfCase {
    std::string name, json;
    std::shared_ptr<const sim::Material> model;
};

// Built once (the glossy tables take a fraction of a second), on first use.
const std::vector<BrdfCase>& brdf_cases() {
    auto make = [](std::string name, std::string json, sim::Material m) {
        return BrdfCase{std::move(name), std::move(json),
                        std::make_shared<const sim::Material>(std::move(m))};
    };
    static const std::vector<BrdfCase> cases = {
        make("oren_nayar", R"({"brdf": "oren_nayar", "reflectance": 0.55, "roughness": 0.9})",
             sim::OrenNayarMaterial(0.55, 0.9)),
        make(
            "glossy_dielectric",
            R"({"brdf": "glossy", "specular_reflectance": 0.04, "roughness": 0.25, "diffuse_reflectance": 0.5})",
            sim::GlossyMaterial(0.04, 0.25, 0.5)),
        make("glossy_metal", R"({"brdf": "glossy", "specular_reflectance": 0.9, "roughness": 0.5})",
             sim::GlossyMaterial(0.9, 0.5, 0.0)),
    };
    return cases;
}

// For test names, without building the materials.
const char* case_name(int which) {
    static const char* const names[] = {"oren_nayar", "glossy_dielectric", "glossy_metal"};
    return names[which];
}

class NonLambertianPlane : public ::testing::TestWithParam<std::tuple<int, double, const char*>> {};

TEST_P(NonLambertianPlane, TotalCountMatchesTheBeamIntegralWithTheModelsBrdf) {
    const auto [which, tilt, estimator] = GetParam();
    const BrdfCase c = brdf_cases()[size_t(which)];
    PlaneScenario s;
    s.material_json = c.json;
    s.brdf = [m = c.model](const glm::dvec3& wi, const glm::dvec3& wo, const glm::dvec3& n) {
        return sim::brdf(*m, wi, wo, n);
    };
    s.range_m = 800.0;
    s.tilt_deg = tilt;
    s.divergence_mrad = 0.4;
    s.estimator = estimator;
    s.photons = 150000;
    const Expected e = expected_plane_return(s);
    std::vector<double> totals;
    for (const PulseTally& t : run_pulses(plane_scene_json(s))) totals.push_back(t.total);
    const MeanSe m = mean_se(totals);
    std::printf("%-18s tilt %2.0f  %-15s  relative error %+.2e  SE %.1e\n", c.name.c_str(), tilt,
                estimator, m.mean / e.total - 1, m.se / e.total);
    EXPECT_NEAR(m.mean, e.total, kSigmas * m.se + 1e-4 * e.total)
        << c.name << " tilt " << tilt << " " << estimator << ": relative error "
        << m.mean / e.total - 1 << ", relative SE " << m.se / e.total;
    EXPECT_LT(m.se / e.total, 3e-3);
    // The Lambertian of the same albedo at normal incidence would differ: the check can fail.
    PlaneScenario lambert = s;
    lambert.material_json.clear();
    lambert.brdf = nullptr;
    lambert.reflectance = sim::albedo(*c.model, glm::dvec3(0, 0, 1), glm::dvec3(0, 0, 1));
    const double lambert_total = expected_plane_return(lambert).total;
    EXPECT_GT(std::abs(lambert_total / e.total - 1), 10 * (kSigmas * m.se / e.total + 1e-4))
        << c.name;
}

INSTANTIATE_TEST_SUITE_P(Brdfs, NonLambertianPlane,
                         ::testing::Combine(::testing::Values(0, 1, 2),
                                            ::testing::Values(0.0, 35.0),
                                            ::testing::Values("direct_indirect", "photon_map")),
                         [](const auto& i) {
                             return fmt::format("{}_tilt{}_{}", case_name(std::get<0>(i.param)),
                                                int(std::get<1>(i.param)), std::get<2>(i.param));
                         });

// A scene of planes (ENU point, normal, half size, material) under a nadir-looking platform.
std::string planes_scene(const std::string& planes, const std::string& materials, double height_m,
                         double gate_lo_ns, double gate_hi_ns, const std::string& estimator,
                         int rows = 32) {
    return fmt::format(R"({{
  "scene": {{"origin": {{"lat_deg": 43.0, "lon_deg": -77.6, "h_m": 150.0}}, "geometry": [{}],
            "materials": {}}},
  "instrument": {{
    "source": {{"wavelength_nm": 1064, "pulse_energy_uj": 10, "pulse_shape": "gaussian", "pulse_fwhm_ns": 1.0,
               "beam_profile": "gaussian", "divergence_mrad": 0.5, "prf_hz": 20000}},
    "receiver": {{"aperture_diameter_m": 0.1, "optics_transmission": 0.8,
                 "focal_plane": {{"rows": {}, "cols": {}, "ifov_urad": 50}}}},
    "gate": {{"start_ns": {}, "stop_ns": {}, "delta_ns": 0.1}}}},
  "platform": {{"static": {{"position_enu_m": [0, 0, {}], "roll_deg": 0, "pitch_deg": 0, "heading_deg": 0}}}},
  "tasks": [{{"start_s": 0.0, "pulses": 12}}],
  "simulation": {{"photons_per_pulse": 200000, "seed": 11, "estimator": "{}"}}
}})",
                       planes, materials, rows, rows, gate_lo_ns, gate_hi_ns, height_m, estimator);
}

std::string plane(glm::dvec3 p, glm::dvec3 n, double half, const char* material) {
    return fmt::format(
        R"({{"type": "plane", "point_enu_m": [{}, {}, {}], "normal_enu": [{}, {}, {}], "half_size_m": {}, "material": "{}"}})",
        p.x, p.y, p.z, n.x, n.y, n.z, half, material);
}

// Mean arrival after emission over the pulses' histograms.
double mean_arrival(const std::vector<PulseTally>& t) {
    double s = 0, w = 0;
    for (const PulseTally& p : t) s += p.mean_s * p.total, w += p.total;
    return w > 0 ? s / w : 0.0;
}

TEST(Mirror, NadirReturnIsTheSourcesImage) {
    // Co-axial, 500 m above a level mirror: the image of the source lies 1000 m away on the
    // axis, N = N0 · p_beam(0) · R · A_rx · T_opt / (2H)², p_beam(0) = 2/(π θd²) for the
    // Gaussian beam; exact (no sampling in it), all in the pixel whose corner is on the axis.
    // Constant reflectance and water's Fresnel reflectance at normal incidence ((η−1)/(η+1))².
    const double h = 500.0, td = 0.5e-3;
    const double t0_ns = 2 * h / kSpeedOfLight_mps * 1e9;
    for (const char* estimator : {"direct_indirect", "photon_map"})
        for (const auto& [json, r] : std::vector<std::pair<std::string, double>>{
                 {R"({"brdf": "specular", "reflectance": 0.8})", 0.8},
                 {R"({"brdf": "specular", "ior": 1.33})", std::pow(0.33 / 2.33, 2)}}) {
            const std::string scene =
                planes_scene(plane({0, 0, 0}, {0, 0, 1}, 50, "water"), R"({"water": )" + json + "}",
                             h, std::floor(t0_ns - 40), std::ceil(t0_ns + 40), estimator);
            const auto tallies = run_pulses(scene);
            const double expect =
                n0_of(10) * 2.0 / (kPi * td * td) * r * 0.25 * kPi * 0.01 * 0.8 / (4 * h * h);
            for (const PulseTally& t : tallies) {
                // The span trim drops ≤ 1e-6 of a span; float bins round at 6e-8.
                EXPECT_NEAR(t.total, expect, 2e-6 * expect) << json << " " << estimator;
                int lit = 0;
                for (double v : t.pixel) lit += v > 0;
                EXPECT_EQ(lit, 1) << "one pixel sees the image";
            }
            EXPECT_NEAR(mean_arrival(tallies), 2 * h / kSpeedOfLight_mps, 1e-12);
        }
}

TEST(Mirror, TiltedMirrorReturnsNothing) {
    // Tilted 3°: the image lies 105 mrad off axis, outside the 1.6 mrad field of view and far
    // outside the beam; a mirror has no diffuse part, so the pulse sees nothing at all.
    const double h = 500.0, t = 3.0 * kDegToRad;
    const double t0_ns = 2 * h / kSpeedOfLight_mps * 1e9;
    for (const char* estimator : {"direct_indirect", "photon_map"}) {
        const std::string scene =
            planes_scene(plane({0, 0, 0}, {std::sin(t), 0, std::cos(t)}, 50, "m"),
                         R"({"m": {"brdf": "specular", "reflectance": 1.0}})", h,
                         std::floor(t0_ns - 60), std::ceil(t0_ns + 60), estimator);
        for (const PulseTally& p : run_pulses(scene)) EXPECT_EQ(p.total, 0.0) << estimator;
    }
}

TEST(Mirror, PeriscopeEqualsTheUnfoldedNadirPlaneTimesRSquared) {
    // Down 400 m onto a 45° mirror at the origin (normal (−1, 0, 1)/√2), then 150 m west to a
    // vertical Lambertian wall facing east: light goes source → mirror → wall → mirror →
    // receiver, which unfolded is a nadir plane at L = 550 m seen through two reflections of R.
    // Only the photon map carries it (the wall is lit by way of the mirror), gathered at the
    // surface the sample rays reach through the mirror, from the receiver's image.
    const double h = 400.0, d = 150.0, r = 0.9, rho = 0.6;
    const double t0_ns = 2 * (h + d) / kSpeedOfLight_mps * 1e9;
    const std::string planes =
        plane({0, 0, 0}, {-1, 0, 1}, 3, "mirror") + ", " + plane({-d, 0, 0}, {1, 0, 0}, 60, "wall");
    const std::string materials = fmt::format(
        R"({{"mirror": {{"brdf": "specular", "reflectance": {}}}, "wall": {{"brdf": "lambertian", "reflectance": {}}}}})",
        r, rho);
    PlaneScenario unfolded;
    unfolded.reflectance = rho;
    unfolded.range_m = h + d;
    unfolded.divergence_mrad = 0.5;
    unfolded.rows = unfolded.cols = 32;
    const Expected e = expected_plane_return(unfolded);
    for (const char* estimator : {"direct_indirect", "photon_map"}) {
        const auto tallies = run_pulses(planes_scene(planes, materials, h, std::floor(t0_ns - 40),
                                                     std::ceil(t0_ns + 40), estimator));
        std::vector<double> totals;
        for (const PulseTally& t : tallies) totals.push_back(t.total);
        const MeanSe m = mean_se(totals);
        std::printf("periscope %-15s relative error %+.2e  SE %.1e  arrival %+.2e s\n", estimator,
                    m.mean / (r * r * e.total) - 1, m.se / e.total,
                    mean_arrival(tallies) - 2 * (h + d) / kSpeedOfLight_mps);
        EXPECT_NEAR(m.mean, r * r * e.total, kSigmas * m.se + 1e-4 * e.total)
            << estimator << ": relative error " << m.mean / (r * r * e.total) - 1;
        EXPECT_LT(m.se / e.total, 5e-3);
        // Arrival: the unfolded round trip, within the photon map's gather blur (the footprint's
        // range spread is nil on a plane facing the beam).
        EXPECT_NEAR(mean_arrival(tallies), 2 * (h + d) / kSpeedOfLight_mps, 5e-12) << estimator;
    }
}

}  // namespace
}  // namespace photongate::test
