// The passive (solar) background against closed forms (issue 12, item 4; docs/physics.md). A
// surface's radiance under the sun is f_r(ω_sun, ω_rx) · E⊥ · cos θ_i, E⊥ = E_λ · Δλ · T_sun,
// so a pixel that sees it all receives
//   b = f_r · E⊥ · cos θ_i · A_rx · Ω_pix · T_opt · e^{−αR} / (h c/λ)   photons/s,
// Ω_pix the pixel's exact solid angle. These rates carry no Monte Carlo noise beyond the
// sub-pixel quadrature of the integrand over the pixel (jittered stratified samples): its
// relative variation across a pixel, ~3θ·IFOV from cos³θ at off-axis angle θ (plus, for a
// glossy lobe, the change of f_r over the pixel's ±IFOV/2 of ω_rx), bounds the error, with a
// floor of 1e-6 for float storage; shadows and night are zeros, exactly.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>
#include <memory>

#include "sim/core/config.h"
#include "sim/core/error.h"
#include "sim/core/units.h"
#include "sim/scene/material.h"
#include "sim/sim_stage.h"
#include "tests/physics/support.h"
#include "tests/support/test_support.h"

namespace photongate::test {
namespace {

struct SunScene {
    std::string geometry =
        R"({"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, 0, 1], "half_size_m": 200, "material": "m"})";
    std::string materials = R"({"m": {"brdf": "lambertian", "reflectance": 0.4}})";
    double zenith_deg = 40, azimuth_deg = 120, irradiance = 0.64, transmission = 0.7;
    double filter_nm = 1.0, extinction = 0.0;
    std::string atmosphere;  // replaces {"extinction_per_m": extinction} when set
    double height_m = 500.0;
    int rows = 8;
    double ifov_urad = 50;
    std::string estimator = "direct_indirect";
    bool with_sun = true;
    std::string media = "[]";
};

std::string scene_json(const SunScene& s) {
    const double t0_ns = 2 * s.height_m / kSpeedOfLight_mps * 1e9;
    return fmt::format(
        R"({{
  "scene": {{"origin": {{"lat_deg": 43.0, "lon_deg": -77.6, "h_m": 150.0}}, "geometry": [{}], "materials": {},
            "atmosphere": {}{}, "media": {}}},
  "instrument": {{
    "source": {{"wavelength_nm": 1064, "pulse_energy_uj": 10, "pulse_fwhm_ns": 1.0, "divergence_mrad": 0.2, "prf_hz": 20000}},
    "receiver": {{"aperture_diameter_m": 0.1, "optics_transmission": 0.8, "filter_bandwidth_nm": {},
                 "focal_plane": {{"rows": {}, "cols": {}, "ifov_urad": {}}}}},
    "gate": {{"start_ns": {}, "stop_ns": {}, "delta_ns": 0.5}}}},
  "platform": {{"static": {{"position_enu_m": [0, 0, {}], "roll_deg": 0, "pitch_deg": 0, "heading_deg": 0}}}},
  "tasks": [{{"start_s": 0.0, "pulses": 3}}],
  "simulation": {{"photons_per_pulse": 20000, "seed": 5, "estimator": "{}"}}
}})",
        s.geometry, s.materials,
        s.atmosphere.empty() ? fmt::format(R"({{"extinction_per_m": {}}})", s.extinction)
                             : s.atmosphere,
        s.with_sun
            ? fmt::format(
                  R"(, "sun": {{"zenith_deg": {}, "azimuth_deg": {}, "irradiance_w_m2_nm": {}, "transmission": {}}})",
                  s.zenith_deg, s.azimuth_deg, s.irradiance, s.transmission)
            : std::string(),
        s.media, s.filter_nm, s.rows, s.rows, s.ifov_urad, std::floor(t0_ns - 100),
        std::ceil(t0_ns + 100), s.height_m, s.estimator);
}

// Background rates of every pulse, rows·cols each.
std::vector<std::vector<float>> backgrounds(const std::string& json) {
    std::vector<std::vector<float>> b;
    for_each_pulse(json, [&](const sim::SimConfig&, const sim::PulseOutput& out) {
        b.push_back(out.background_rate_hz);
    });
    return b;
}

// Solid angle of the tangent-plane rectangle [u0, u1] × [v0, v1] at unit distance.
double rect_solid_angle(double u0, double u1, double v0, double v1) {
    auto f = [](double u, double v) { return std::atan(u * v / std::sqrt(1 + u * u + v * v)); };
    return f(u1, v1) - f(u0, v1) - f(u1, v0) + f(u0, v0);
}

double pixel_solid_angle(const SunScene& s, int r, int c) {
    const double i = s.ifov_urad * 1e-6;
    return rect_solid_angle((r - 0.5 * s.rows) * i, (r + 1 - 0.5 * s.rows) * i,
                            (c - 0.5 * s.rows) * i, (c + 1 - 0.5 * s.rows) * i);
}

// Tolerance on a pixel's rate: the integrand's relative variation over the pixel (above).
double quadrature_tolerance(const SunScene& s) {
    const double ifov = s.ifov_urad * 1e-6, corner = 0.5 * s.rows * ifov * std::sqrt(2.0);
    return std::max(1e-6, 3.0 * corner * ifov);
}

double photon_energy() {
    return kPlanck_js * kSpeedOfLight_mps / 1064e-9;
}

// E⊥·A_rx·T_opt/(hc/λ): photons/s per (sr · unit f_r·cos θ_i).
double scale(const SunScene& s) {
    return s.irradiance * 1e9 * s.filter_nm * 1e-9 * s.transmission * 0.25 * kPi * 0.01 * 0.8 /
           photon_energy();
}

TEST(SolarBackground, LambertianPlaneGivesRhoOverPiTimesTheIrradianceInEveryPixel) {
    for (const char* estimator : {"direct_indirect", "photon_map"})
        for (double alpha : {0.0, 2e-4}) {
            SunScene s;
            s.estimator = estimator;
            s.extinction = alpha;
            const double cos_i = std::cos(40 * kDegToRad);
            for (const auto& b : backgrounds(scene_json(s)))
                for (int r = 0; r < s.rows; ++r)
                    for (int c = 0; c < s.rows; ++c) {
                        // Range to the pixel's centre on the plane (e^{−αR} varies by < 1e-9 across
                        // it).
                        const double u = (r + 0.5 - 0.5 * s.rows) * s.ifov_urad * 1e-6,
                                     v = (c + 0.5 - 0.5 * s.rows) * s.ifov_urad * 1e-6;
                        const double range = s.height_m * std::sqrt(1 + u * u + v * v);
                        const double expect = 0.4 / kPi * cos_i * std::exp(-alpha * range) *
                                              scale(s) * pixel_solid_angle(s, r, c);
                        EXPECT_NEAR(b[size_t(r * s.rows + c)], expect,
                                    quadrature_tolerance(s) * expect)
                            << estimator << " α " << alpha;
                    }
        }
}

TEST(SolarBackground, FollowsTheBrdfTowardTheSun) {
    // Oren–Nayar and glossy: the rate is the model's f_r(ω_sun, ω_rx) (ω_rx straight up here).
    const double zen = 35 * kDegToRad, az = 200 * kDegToRad;
    const glm::dvec3 to_sun(std::sin(zen) * std::sin(az), std::sin(zen) * std::cos(az),
                            std::cos(zen)),
        up(0, 0, 1);
    const std::vector<std::pair<std::string, sim::Material>> cases = {
        {R"({"brdf": "oren_nayar", "reflectance": 0.5, "roughness": 0.7})",
         sim::OrenNayarMaterial(0.5, 0.7)},
        {R"({"brdf": "glossy", "specular_reflectance": 0.3, "roughness": 0.6, "diffuse_reflectance": 0.2})",
         sim::GlossyMaterial(0.3, 0.6, 0.2)}};
    for (const auto& [json, m] : cases) {
        SunScene s;
        s.materials = R"({"m": )" + json + "}";
        s.zenith_deg = 35, s.azimuth_deg = 200;
        s.rows = 1;
        const double expect =
            sim::brdf(m, to_sun, up, up) * std::cos(zen) * scale(s) * pixel_solid_angle(s, 0, 0);
        // Lambertian of the same normal-incidence albedo: far from it (the check can fail).
        const double lambert =
            sim::albedo(m, up, up) / kPi * std::cos(zen) * scale(s) * pixel_solid_angle(s, 0, 0);
        EXPECT_GT(std::abs(lambert / expect - 1), 0.02) << json;
        // f_r over the pixel's ±25 µrad of ω_rx: |d ln f/dθ| ≲ 2 for these lobes, so ≤ 5e-5.
        for (const auto& b : backgrounds(scene_json(s)))
            EXPECT_NEAR(b[0], expect, 5e-5 * expect) << json;
    }
}

TEST(SolarBackground, ShadowedGroundIsDarkAndLitGroundIsNot) {
    // A 10 m × 10 m roof 10 m above the ground at the origin; the sun 45° up in the east: the
    // roof's shadow is the square centred 10 m west, x ∈ [−15, −5], y ∈ [−5, 5]. 20 × 20 pixels
    // of 4 mrad from 500 m: 2 m squares on the ground, east = column (v), north = row (u).
    SunScene s;
    s.geometry =
        R"({"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, 0, 1], "half_size_m": 200, "material": "m"},
                    {"type": "plane", "point_enu_m": [0, 0, 10], "normal_enu": [0, 0, 1], "half_size_m": 5, "material": "m"})";
    s.zenith_deg = 45, s.azimuth_deg = 90;
    s.rows = 20;
    s.ifov_urad = 4000;
    const double lit = 0.4 / kPi * std::cos(45 * kDegToRad) * scale(s);
    for (const char* estimator : {"direct_indirect", "photon_map"}) {
        s.estimator = estimator;
        int dark = 0, bright = 0;
        for (const auto& b : backgrounds(scene_json(s)))
            for (int r = 0; r < s.rows; ++r)
                for (int c = 0; c < s.rows; ++c) {
                    const double rate = b[size_t(r * s.rows + c)],
                                 full = lit * pixel_solid_angle(s, r, c);
                    // The pixel's corners on the ground (the roof lies inside its own 10 m square).
                    auto ground = [&](double rr, double cc) {
                        const double i = s.ifov_urad * 1e-6;
                        return glm::dvec2((cc - 0.5 * s.rows) * i * s.height_m,
                                          (rr - 0.5 * s.rows) * i * s.height_m);
                    };
                    const glm::dvec2 lo = ground(r, c), hi = ground(r + 1, c + 1);
                    const bool in_shadow = lo.x >= -15 && hi.x <= -5 && lo.y >= -5 && hi.y <= 5 &&
                                           hi.x <= -5.3;  // clear of the roof's view
                    const bool clear = hi.x <= -15.5 || lo.x >= 5.5 || hi.y <= -5.5 || lo.y >= 5.5;
                    if (in_shadow) {
                        EXPECT_EQ(rate, 0.0) << estimator << " pixel " << r << " " << c;
                        ++dark;
                    } else if (clear) {
                        EXPECT_NEAR(rate, full, quadrature_tolerance(s) * full)
                            << estimator << " pixel " << r << " " << c;
                        ++bright;
                    } else {
                        EXPECT_GE(rate, 0.0);
                        EXPECT_LE(rate, full * (1 + quadrature_tolerance(s)));
                    }
                }
        EXPECT_GT(dark, 3 * 8) << estimator;  // the test looks at the shadow at all
        EXPECT_GT(bright, 3 * 200) << estimator;
    }
}

// The media's own sunlit radiance: a fog slab 10 m deep (its top 20 m up) over a black plane,
// seen from 500 m at nadir, the sun at 40°. Single scattering gives, per unit pixel solid angle,
//   L = E⊥ · σ_s p(cos β) ∫₀^D e^{−σ_t s/μ_s} e^{−σ_t s} ds = E⊥ σ_s p(cos β)(1 − e^{−σ_t D(1 +
//   1/μ_s)})/(σ_t(1 + 1/μ_s)),
// cos β = −cos θ_s (sunlight travelling down, scattered up). Isotropic and Henyey–Greenstein, thin
// and dense. The steps take the total depth linear across each, exact in a slab; allowed: the
// pixel quadrature, and (HG) the phase function's change over the field (β off nadir by up to the
// corner angle, 2.8e-4 rad: 1.4e-4 of p at g = 0.6; measured within ±5.5e-5).
TEST(SolarBackground, SunlitFogSlabGivesItsSingleScatteringRadiance) {
    for (const auto& [phase, g, sigma_s] :
         {std::tuple{std::string(R"({"type": "isotropic"})"), 0.0, 0.01},
          std::tuple{std::string(R"({"type": "henyey_greenstein", "g": 0.6})"), 0.6, 0.01},
          std::tuple{std::string(R"({"type": "isotropic"})"), 0.0, 2.0}}) {
        // (the last: a dense slab, 24 free paths deep, where a step's depth changes by far more
        // than 1)
        SunScene s;
        s.materials = R"({"m": {"brdf": "lambertian", "reflectance": 0.0}})";
        const double sigma_t = 1.2 * sigma_s;
        s.media = fmt::format(
            R"([{{"type": "box", "min_enu_m": [-300, -300, 10], "max_enu_m": [300, 300, 20],
                                    "scattering_per_m": {}, "absorption_per_m": {}, "phase": {}}}])",
            sigma_s, sigma_t - sigma_s, phase);
        const double mu_s = std::cos(40 * kDegToRad), depth = 10.0, cb = -mu_s;
        auto phase_of = [&](double c) {
            return g == 0.0 ? 1.0 / (4 * kPi)
                            : (1 - g * g) / (4 * kPi * std::pow(1 + g * g - 2 * g * c, 1.5));
        };
        const double p = phase_of(cb);
        const double k = sigma_t * (1 + 1 / mu_s);
        const double radiance = sigma_s * p * -std::expm1(-k * depth) / k;
        // Off nadir the scattering angle differs by up to the field's corner angle: p's change
        // there.
        const double corner = 0.5 * s.rows * s.ifov_urad * 1e-6 * std::sqrt(2.0),
                     beta = std::acos(cb);
        const double phase_spread = std::max(std::abs(phase_of(std::cos(beta + corner)) - p),
                                             std::abs(phase_of(std::cos(beta - corner)) - p)) /
                                    p;
        const double tol = 1e-6 + quadrature_tolerance(s) + phase_spread;
        for (const auto& b : backgrounds(scene_json(s)))
            for (int r = 0; r < s.rows; ++r)
                for (int c = 0; c < s.rows; ++c) {
                    const double expect = radiance * scale(s) * pixel_solid_angle(s, r, c);
                    EXPECT_NEAR(b[size_t(r * s.rows + c)], expect, tol * expect)
                        << phase << " pixel " << r << "," << c;
                }
    }
}

TEST(SolarBackground, NightAndNoSunGiveNothingAndNeedNoFilter) {
    SunScene night;
    night.zenith_deg = 95;
    night.filter_nm = 0;  // not needed at night
    for (const auto& b : backgrounds(scene_json(night)))
        for (float v : b) EXPECT_EQ(v, 0.0f);
    SunScene none;
    none.with_sun = false;
    none.filter_nm = 0;
    for (const auto& b : backgrounds(scene_json(none)))
        for (float v : b) EXPECT_EQ(v, 0.0f);
}

TEST(SolarBackground, SunUpWithoutAFilterBandwidthIsAConfigError) {
    SunScene s;
    s.filter_nm = 0;
    const std::string m = config_error_of([&] { backgrounds(scene_json(s)); });
    expect_names_all(m, {"instrument.receiver.filter_bandwidth_nm", "scene.sun"});
}

TEST(SolarBackground, CalmWaterGlintsWhenTheSunsImageIsInView) {
    // A level mirror under a nadir view: every sample ray reflects straight up. With the sun
    // 0.15° from the zenith (2.6 mrad, inside the disk's 4.65 mrad radius) each pixel sees the
    // disk's radiance E⊥/Ω_sun times water's Fresnel reflectance at normal incidence; 0.5° from
    // the zenith (8.7 mrad) none does, and a mirror has nothing else to give.
    SunScene s;
    s.materials = R"({"m": {"brdf": "specular", "ior": 1.33}})";
    s.zenith_deg = 0.15;
    const double r_normal = std::pow(0.33 / 2.33, 2);
    const double disk = 2 * kPi * (1 - std::cos(4.653e-3));
    for (const char* estimator : {"direct_indirect", "photon_map"}) {
        s.estimator = estimator;
        for (const auto& b : backgrounds(scene_json(s)))
            for (int r = 0; r < s.rows; ++r)
                for (int c = 0; c < s.rows; ++c) {
                    const double expect = r_normal * scale(s) / disk * pixel_solid_angle(s, r, c);
                    // R at the pixel's tiny off-normal angle (≤ 0.3 mrad) differs by < 1e-8.
                    EXPECT_NEAR(b[size_t(r * s.rows + c)], expect, quadrature_tolerance(s) * expect)
                        << estimator;
                }
    }
    s.zenith_deg = 0.5;
    for (const auto& b : backgrounds(scene_json(s)))
        for (float v : b) EXPECT_EQ(v, 0.0f);
}

// A sunlit wall seen through a 45° mirror in a layered atmosphere: the receiver looks down 300 m
// onto the mirror, which turns the view 50 m west onto a wall facing east, lit by a sun in the
// east. The rate is the clear-air one times e^{−τ} of the real path (down the column, then level
// at the mirror's height), not of the straight line to the receiver's image (level at z = 0 all
// 350 m: τ 0.28 against 0.19 here). Ratio against the same scene in clear air (same samples),
// pixel by pixel, against τ of the pixel's central ray: the within-pixel change of τ is
// ~|α'|·(s + D)·H·IFOV/2 ≈ 8e-7, plus float storage.
TEST(SolarBackground, LayeredAtmosphereThroughAMirrorTakesTheRealPath) {
    const double H = 300.0, D = 50.0;
    SunScene s;
    s.geometry = fmt::format(
        R"({{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [-1, 0, 1], "half_size_m": 3, "material": "mirror"}},
                                {{"type": "plane", "point_enu_m": [{}, 0, 0], "normal_enu": [1, 0, 0], "half_size_m": 60, "material": "wall"}})",
        -D);
    s.materials =
        R"({"mirror": {"brdf": "specular", "reflectance": 0.9}, "wall": {"brdf": "lambertian", "reflectance": 0.6}})";
    s.zenith_deg = 60, s.azimuth_deg = 90;  // from the east, 30° above the horizon
    s.height_m = H;
    s.atmosphere =
        R"({"layers": [{"height_m": -100, "extinction_per_m": 1e-3}, {"height_m": 400, "extinction_per_m": 0}]})";
    const auto hazy = backgrounds(scene_json(s));
    s.atmosphere = "{}";
    const auto clear = backgrounds(scene_json(s));
    auto alpha = [](double z) { return 1e-3 * (400.0 - z) / 500.0; };  // linear between the nodes
    const double ifov = s.ifov_urad * 1e-6;
    const glm::dvec3 rx(0, 0, H), n = glm::normalize(glm::dvec3(-1, 0, 1));
    for (size_t p = 0; p < hazy.size(); ++p)
        for (int r = 0; r < s.rows; ++r)
            for (int c = 0; c < s.rows; ++c) {
                // Central ray: rows along north (instrument x), columns along east, looking down.
                const double u = (r + 0.5 - 0.5 * s.rows) * ifov,
                             v = (c + 0.5 - 0.5 * s.rows) * ifov;
                const glm::dvec3 d = glm::normalize(glm::dvec3(v, u, -1.0));
                const double t1 = glm::dot(glm::dvec3(0.0) - rx, n) / glm::dot(d, n);
                const glm::dvec3 m = rx + t1 * d, d2 = d - 2.0 * glm::dot(d, n) * n;
                const double t2 = (-D - m.x) / d2.x;
                const glm::dvec3 w = m + t2 * d2;
                // Exact for α linear in z along each straight leg: α at the leg's middle height.
                const double tau = alpha(0.5 * (rx.z + m.z)) * t1 + alpha(0.5 * (m.z + w.z)) * t2;
                const size_t k = size_t(r * s.rows + c);
                ASSERT_GT(clear[p][k], 0.0f) << r << "," << c;
                EXPECT_NEAR(hazy[p][k] / clear[p][k], std::exp(-tau), 3e-6)
                    << "pixel " << r << "," << c << " τ " << tau;
            }
}

}  // namespace
}  // namespace photongate::test
