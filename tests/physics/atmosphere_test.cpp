// The analytic atmosphere against closed forms (issue 12, item 3; docs/physics.md). Its
// single-scattering return is the Measures equation: a receiver of aperture A_rx and optics
// T_opt, N₀ photons sent, volume backscatter β_π and extinction α, sees from the range interval
// [R_a, R_b]
//   n = N₀ · T_opt · A_rx · ∫ β_π(R) · ξ(R) · e^{−2τ(R)} / R² dR
// with ξ(R) the overlap of the beam with the field of view (for a co-axial beam the beam's
// energy inside it; bi-static: zero in the blind zone, 1 once the beam's cone lies inside the
// field of view). The hard-target limit: a thin layer holding B = ∫β dz returns what a
// Lambertian plane of ρ = π·B returns at its range. Layered extinction attenuates a plane's
// return by e^{−2τ}, τ = ∫ α dz along the column. Checks are |mean − closed form| < 5·SE over
// 12 pulses (each pulse re-jitters the pixel samples), plus 2e-6 for float storage and the
// quadrature of the 1/R² integrand (midpoint over ≤ 1 ns steps: < 1e-9 here).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

#include "sim/core/config.h"
#include "sim/core/units.h"
#include "sim/scanner/beam.h"
#include "sim/sim_stage.h"
#include "tests/physics/support.h"

namespace photongate::test {
namespace {

struct AirScene {
    std::string atmosphere = R"({"extinction_per_m": 0, "backscatter_per_m_sr": 1e-5})";
    double ground_z = 0.0;  // plane below the platform (the gate may end before it)
    std::string ground_material = R"({"brdf": "lambertian", "reflectance": 0.3})";
    double height_m = 1000.0;                   // platform height
    double gate_from_m = 300, gate_to_m = 750;  // ranges the gate spans (co-axial, 2R/c)
    std::string beam = "gaussian";
    double divergence_mrad = 0.5;
    glm::dvec3 source_offset_m{0.0};
    int rows = 16;
    double ifov_urad = 100;
    double delta_ns = 1.0;
    std::string estimator = "direct_indirect";
    int pulses = 12;
    std::string media = "[]";
};

std::string air_json(const AirScene& s) {
    const double c = kSpeedOfLight_mps;
    return fmt::format(
        R"({{
  "scene": {{"origin": {{"lat_deg": 43.0, "lon_deg": -77.6, "h_m": 150.0}},
            "geometry": [{{"type": "plane", "point_enu_m": [0, 0, {}], "normal_enu": [0, 0, 1], "half_size_m": 300, "material": "m"}}],
            "materials": {{"m": {}}}, "atmosphere": {}, "media": {}}},
  "instrument": {{
    "source": {{"wavelength_nm": 1064, "pulse_energy_uj": 10, "pulse_fwhm_ns": 1.0, "beam_profile": "{}", "divergence_mrad": {},
                "prf_hz": 20000, "position_instr_m": [{}, {}, {}]}},
    "receiver": {{"aperture_diameter_m": 0.1, "optics_transmission": 0.8, "focal_plane": {{"rows": {}, "cols": {}, "ifov_urad": {}}}}},
    "gate": {{"start_ns": {}, "stop_ns": {}, "delta_ns": {}}}}},
  "platform": {{"static": {{"position_enu_m": [0, 0, {}], "roll_deg": 0, "pitch_deg": 0, "heading_deg": 0}}}},
  "tasks": [{{"start_s": 0.0, "pulses": {}}}],
  "simulation": {{"photons_per_pulse": 20000, "seed": 11, "estimator": "{}"}}
}})",
        s.ground_z, s.ground_material, s.atmosphere, s.media, s.beam, s.divergence_mrad,
        s.source_offset_m.x, s.source_offset_m.y, s.source_offset_m.z, s.rows, s.rows, s.ifov_urad,
        std::floor(2 * s.gate_from_m / c * 1e9), std::ceil(2 * s.gate_to_m / c * 1e9), s.delta_ns,
        s.height_m, s.pulses, s.estimator);
}

// Each pulse's counts per gate bin, summed over the array; and the gate's start and bin.
struct Profiles {
    std::vector<std::vector<double>> bins;
    double gate_start_s = 0.0, delta_s = 0.0;
    // Sum over bins whose centres lie in [t0, t1) after emission, per pulse.
    std::vector<double> window(double t0, double t1) const {
        std::vector<double> out;
        for (const auto& b : bins) {
            double sum = 0.0;
            for (size_t k = 0; k < b.size(); ++k) {
                const double t = gate_start_s + (k + 0.5) * delta_s;
                if (t >= t0 && t < t1) sum += b[k];
            }
            out.push_back(sum);
        }
        return out;
    }
    // Bin edges of the window above, after emission.
    std::pair<double, double> edges(double t0, double t1) const {
        const double k0 = std::ceil((t0 - gate_start_s) / delta_s - 0.5),
                     k1 = std::ceil((t1 - gate_start_s) / delta_s - 0.5);
        return {gate_start_s + k0 * delta_s, gate_start_s + k1 * delta_s};
    }
};

Profiles run(const std::string& json) {
    Profiles p;
    for_each_pulse(json, [&](const sim::SimConfig& cfg, const sim::PulseOutput& out) {
        p.gate_start_s = cfg.instrument.gate.start_s;
        p.delta_s = cfg.instrument.gate.delta_s;
        std::vector<double> b(cfg.instrument.gate.n_bins, 0.0);
        size_t v = 0;
        for (size_t s = 0; s < out.spans.row.size(); ++s)
            for (uint32_t k = 0; k < out.spans.length[s]; ++k)
                b[out.spans.first_bin[s] + k] += out.spans.values[v++];
        p.bins.push_back(std::move(b));
    });
    return p;
}

double photons_per_pulse() {
    return 10e-6 / (kPlanck_js * kSpeedOfLight_mps / 1064e-9);
}
double receiver_factor() {
    return photons_per_pulse() * 0.8 * kPi * 0.05 * 0.05;
}  // N₀ · T_opt · A_rx

// ∫_{Ra}^{Rb} g(R) dR by composite Simpson (g smooth: 1/R² times exponentials).
double integrate(const std::function<double(double)>& g, double a, double b, int n = 20000) {
    const double h = (b - a) / n;
    double s = g(a) + g(b);
    for (int i = 1; i < n; ++i) s += g(a + i * h) * (i % 2 ? 4.0 : 2.0);
    return s * h / 3.0;
}

constexpr double kFloor = 2e-6;

void expect_window(const std::vector<double>& x, double expected, const std::string& what) {
    const MeanSe m = mean_se(x);
    EXPECT_NEAR(m.mean, expected, 5 * m.se + kFloor * expected)
        << what << ": relative error " << m.mean / expected - 1 << ", SE " << m.se / expected;
}

// Co-axial, homogeneous: the return per range window is the lidar equation with ξ the beam's
// energy inside the field of view, e^{−2αR} and 1/R², for both beams and both estimators.
struct HomogeneousCase {
    std::string beam, estimator;
    double divergence_mrad, alpha, beta;
};

class Homogeneous : public ::testing::TestWithParam<HomogeneousCase> {};

TEST_P(Homogeneous, ReturnPerRangeWindowIsTheMeasuresEquation) {
    const HomogeneousCase hc = GetParam();
    AirScene s;
    s.beam = hc.beam;
    s.estimator = hc.estimator;
    s.divergence_mrad = hc.divergence_mrad;
    s.atmosphere =
        fmt::format(R"({{"extinction_per_m": {}, "backscatter_per_m_sr": {}}})", hc.alpha, hc.beta);
    const Profiles p = run(air_json(s));
    const double half_fov = 0.5 * s.rows * s.ifov_urad * 1e-6;
    const double xi = sim::beam_fraction_in_rect(
        hc.beam == "gaussian" ? sim::BeamProfile::kGaussian : sim::BeamProfile::kTopHat,
        hc.divergence_mrad * 1e-3, -half_fov, half_fov, -half_fov, half_fov);
    const double c = kSpeedOfLight_mps;
    for (const auto& [r0, r1] : {std::pair{350.0, 700.0}, {350.0, 450.0}, {600.0, 700.0}}) {
        const auto [t0, t1] = p.edges(2 * r0 / c, 2 * r1 / c);
        const double expected =
            receiver_factor() * hc.beta * xi *
            integrate([&](double R) { return std::exp(-2 * hc.alpha * R) / (R * R); }, 0.5 * c * t0,
                      0.5 * c * t1);
        expect_window(p.window(2 * r0 / c, 2 * r1 / c), expected, fmt::format("{}–{} m", r0, r1));
    }
    // Nothing comes back from the ground at 1000 m: the gate closes at 750 m.
}

INSTANTIATE_TEST_SUITE_P(
    Measures, Homogeneous,
    ::testing::Values(HomogeneousCase{"gaussian", "direct_indirect", 0.5, 0.0, 1e-5},
                      HomogeneousCase{"gaussian", "direct_indirect", 0.3, 2e-4, 3e-6},
                      HomogeneousCase{"gaussian", "photon_map", 0.5, 1e-4, 1e-5},
                      HomogeneousCase{"top_hat", "direct_indirect", 0.4, 5e-5, 2e-5}));

// The ray stops at the first surface: with the ground inside the gate, the atmosphere adds the
// Measures return before the ground and nothing after it (difference with the same scene in
// clear air, same samples).
TEST(Measures, StopsAtTheFirstSurface) {
    AirScene s;
    s.height_m = 600.0;
    s.atmosphere = R"({"backscatter_per_m_sr": 1e-5})";
    const Profiles fog = run(air_json(s));
    s.atmosphere = R"({"backscatter_per_m_sr": 0})";
    const Profiles clear = run(air_json(s));
    const double c = kSpeedOfLight_mps;
    const double half_fov = 0.5 * s.rows * s.ifov_urad * 1e-6;
    const double xi = sim::beam_fraction_in_rect(sim::BeamProfile::kGaussian, 0.5e-3, -half_fov,
                                                 half_fov, -half_fov, half_fov);
    std::vector<double> before, after;
    const auto [t0, t1] = fog.edges(2 * 350 / c, 2 * 590 / c);
    const std::vector<double> f0 = fog.window(2 * 350 / c, 2 * 590 / c),
                              c0 = clear.window(2 * 350 / c, 2 * 590 / c);
    // After the ground: from 8 pulse σ past its return to the gate's end.
    const double t_after = 2 * 600 / c + 8 * 1e-9 / 2.3548;
    const std::vector<double> f1 = fog.window(t_after, 1.0), c1 = clear.window(t_after, 1.0);
    for (size_t i = 0; i < f0.size(); ++i) {
        before.push_back(f0[i] - c0[i]);
        after.push_back(f1[i] - c1[i]);
    }
    const double expected = receiver_factor() * 1e-5 * xi * (2 / (c * t0) - 2 / (c * t1));
    expect_window(before, expected, "350–590 m");
    for (double a : after) EXPECT_NEAR(a, 0.0, 1e-6 * expected);
}

// Hard-target limit: a layer 2 m thick holding B = ∫β dz (triangle profile) returns what a
// Lambertian plane with ρ/π = B at the layer's middle returns, up to the exact ∫β/R² dz.
// The air's return behind and inside a medium: an absorbing box (σ_a 0.01 /m, no scattering, so
// no return of its own) across ranges 450–550 m. Against the same scene without it (the same
// samples): the window before the box is unchanged, the one behind it is e^{−2σ_a·100 m} (both
// within 2e-6: off-axis pixels cross the box along 100 m/cos θ, θ up to the field's 1.1 mrad
// corner: 2σ_a·100 m·(1/cos θ − 1) = 1.3e-6), and inside the box the return follows ∫ e^{−2αR −
// 2σ_a(R − 450)}/R² dR over ∫ e^{−2αR}/R² dR, within 1e-5: the pulse (σ_R = 6.4 cm) carries returns
// across the window's ends, where the box's factor differs from the window's mean by up to e^{±0.8}
// (measured 1.7e-6).
TEST(Measures, AirBehindAndInsideAMediumIsAttenuatedByIt) {
    AirScene s;
    s.atmosphere = R"({"extinction_per_m": 1e-4, "backscatter_per_m_sr": 1e-5})";
    const Profiles clear = run(air_json(s));
    s.media =
        R"([{"type": "box", "min_enu_m": [-300, -300, 450], "max_enu_m": [300, 300, 550], "absorption_per_m": 0.01}])";
    const Profiles boxed = run(air_json(s));
    const double c = kSpeedOfLight_mps, alpha = 1e-4, k = 0.01;
    for (const auto& [r0, r1, what] :
         {std::tuple{350.0, 440.0, "before"}, {560.0, 700.0, "behind"}, {460.0, 540.0, "inside"}}) {
        const auto [t0, t1] = clear.edges(2 * r0 / c, 2 * r1 / c);
        const double ra = 0.5 * c * t0, rb = 0.5 * c * t1;
        auto tau_box = [&](double R) { return k * std::clamp(R - 450.0, 0.0, 100.0); };
        const double expected =
            integrate([&](double R) { return std::exp(-2 * alpha * R - 2 * tau_box(R)) / (R * R); },
                      ra, rb) /
            integrate([&](double R) { return std::exp(-2 * alpha * R) / (R * R); }, ra, rb);
        const std::vector<double> a = boxed.window(2 * r0 / c, 2 * r1 / c),
                                  b = clear.window(2 * r0 / c, 2 * r1 / c);
        for (size_t p = 0; p < a.size(); ++p)
            EXPECT_NEAR(a[p] / b[p], expected,
                        (std::string(what) == "inside" ? 1e-5 : 2e-6) * expected)
                << what << " pulse " << p << ": " << a[p] / b[p] << " vs " << expected;
    }
}

TEST(Measures, ThinLayerReturnsWhatAPlaneOfRhoEqualsPiTimesItsIntegralReturns) {
    const double beta0 = 1e-4, z_mid = 400.0, H = 1000.0;  // ranges 599–601 m
    const double B = beta0 * 1.0;                          // triangle of base 2 m
    AirScene layer;
    layer.atmosphere = fmt::format(
        R"({{"layers": [{{"height_m": {}, "backscatter_per_m_sr": 0}}, {{"height_m": {}, "backscatter_per_m_sr": {}}},
                                                  {{"height_m": {}, "backscatter_per_m_sr": 0}}]}})",
        z_mid - 1, z_mid, beta0, z_mid + 1);
    AirScene plane = layer;
    plane.atmosphere = "{}";
    plane.ground_z = z_mid;
    plane.ground_material = fmt::format(R"({{"brdf": "lambertian", "reflectance": {}}})", kPi * B);
    const Profiles pl = run(air_json(layer)), pp = run(air_json(plane));
    const std::vector<double> nl = pl.window(0, 1), np = pp.window(0, 1);
    std::vector<double> ratio;
    for (size_t i = 0; i < nl.size(); ++i) ratio.push_back(nl[i] / np[i]);
    // ∫β(z)/R(z)² dz · R₀² / B for the triangle.
    const double R0 = H - z_mid;
    const double expected =
        integrate([&](double z) { return beta0 * (1 - std::abs(z - z_mid)) / ((H - z) * (H - z)); },
                  z_mid - 1, z_mid, 2000) +
        integrate([&](double z) { return beta0 * (1 - std::abs(z - z_mid)) / ((H - z) * (H - z)); },
                  z_mid, z_mid + 1, 2000);
    const MeanSe m = mean_se(ratio);
    EXPECT_NEAR(m.mean, expected * R0 * R0 / B, 5 * m.se + kFloor)
        << "ratio " << m.mean << " SE " << m.se;
    EXPECT_GT(mean_se(np).mean, 1.0);  // a real return, not two zeros
}

// Bi-static overlap: a top-hat beam of half-angle θ from a source 0.2 m beside the receiver,
// axes parallel, a field of view of half-width φ. At range R the beam's disk (radius R·θ) sits
// 0.2 m off the field's square (half-width R·φ): no overlap below 0.2/(φ + θ) (the blind zone),
// full overlap beyond 0.2/(φ − θ), the exact disk–square overlap in between.
double disk_in_square(double cx, double r,
                      double half) {  // fraction of the disk inside |x|,|y| ≤ half
    const int n = 2000;
    double in = 0;
    for (int i = 0; i < n; ++i) {
        const double x = cx - r + (i + 0.5) * 2 * r / n;
        const double hy = std::sqrt(std::max(0.0, r * r - (x - cx) * (x - cx)));
        if (std::abs(x) > half) continue;
        in += 2 * std::min(hy, half);
    }
    return in * (2 * r / n) / (kPi * r * r);
}

TEST(Measures, BiStaticOverlapIsZeroInTheBlindZoneAndOneFarOut) {
    AirScene s;
    s.beam = "top_hat";
    s.divergence_mrad = 0.25;
    s.source_offset_m = {0.2, 0.0, 0.0};
    s.gate_from_m = 100;
    s.gate_to_m = 700;
    const Profiles p = run(air_json(s));
    const double c = kSpeedOfLight_mps, theta = 0.25e-3, phi = 0.5 * s.rows * s.ifov_urad * 1e-6;
    const double r_blind = 0.2 / (phi + std::tan(theta)),
                 r_full = 0.2 / (phi - std::tan(theta));  // 190 m, 364 m
    // Blind zone, up to 5 m before its edge (the pulse reaches 1.7 m): exactly nothing.
    for (double n : p.window(0, 2 * (r_blind - 5) / c)) EXPECT_EQ(n, 0.0);
    // Full overlap: ξ = 1.
    {
        const auto [t0, t1] = p.edges(2 * 400 / c, 2 * 690 / c);
        const double expected = receiver_factor() * 1e-5 * (2 / (c * t0) - 2 / (c * t1));
        expect_window(p.window(2 * 400 / c, 2 * 690 / c), expected, "full overlap 400–690 m");
    }
    // Partial overlap: ξ(R) rises from 0 to 1 (disk-in-square fraction; the source's offset
    // lies along the receiver's row axis, the ENU x of a level platform).
    for (const auto& [r0, r1] : {std::pair{200.0, 250.0}, {250.0, 300.0}, {300.0, 360.0}}) {
        const auto [t0, t1] = p.edges(2 * r0 / c, 2 * r1 / c);
        const double expected =
            receiver_factor() * 1e-5 *
            integrate(
                [&](double R) {
                    return disk_in_square(0.2, R * std::tan(theta), R * phi) / (R * R);
                },
                0.5 * c * t0, 0.5 * c * t1, 200);
        // The disk–square quadrature (2000 strips) is good to ~1e-5 of the window.
        const MeanSe m = mean_se(p.window(2 * r0 / c, 2 * r1 / c));
        EXPECT_NEAR(m.mean, expected, 5 * m.se + 1e-4 * expected)
            << r0 << "–" << r1 << " m: relative " << m.mean / expected - 1 << " SE "
            << m.se / expected;
    }
    EXPECT_LT(r_blind, r_full);
}

// The same geometry with a Gaussian beam (the direct samples follow the far-field beam, which
// the parallax moves off them at short range): ξ(R) is the beam's energy inside the field of
// view shifted by the parallax 0.2/R, from the blind side to full overlap.
TEST(Measures, BiStaticGaussianOverlapFollowsTheParallax) {
    AirScene s;
    s.divergence_mrad = 0.25;
    s.source_offset_m = {0.2, 0.0, 0.0};
    s.gate_from_m = 100;
    s.gate_to_m = 700;
    const Profiles p = run(air_json(s));
    const double c = kSpeedOfLight_mps, phi = 0.5 * s.rows * s.ifov_urad * 1e-6;
    for (const auto& [r0, r1] :
         {std::pair{150.0, 200.0}, {200.0, 300.0}, {300.0, 450.0}, {450.0, 690.0}}) {
        const auto [t0, t1] = p.edges(2 * r0 / c, 2 * r1 / c);
        const double expected =
            receiver_factor() * 1e-5 *
            integrate(
                [&](double R) {
                    const double shift = 0.2 / R;
                    return sim::beam_fraction_in_rect(sim::BeamProfile::kGaussian, 0.25e-3,
                                                      -phi - shift, phi - shift, -phi, phi) /
                           (R * R);
                },
                0.5 * c * t0, 0.5 * c * t1, 2000);
        const MeanSe m = mean_se(p.window(2 * r0 / c, 2 * r1 / c));
        // The shifted-rectangle form of ξ is a small-angle one: ~(b/R)·φ ≤ 1e-6 relative.
        EXPECT_NEAR(m.mean, expected, 5 * m.se + 1e-5 * expected)
            << r0 << "–" << r1 << " m: relative " << m.mean / expected - 1 << " SE "
            << m.se / expected;
    }
}

// A layered profile of both coefficients: the return per window is ∫ β(z) e^{−2τ(z)} / R² dR
// with τ(z) = ∫_z^H α dz' along the column (computed here by quadrature, independently of the
// solver's closed form for the piecewise-linear profile).
TEST(Measures, LayeredReturnIsTheIntegralOverTheProfile) {
    AirScene s;
    s.atmosphere =
        R"({"layers": [{"height_m": 0, "extinction_per_m": 1e-3, "backscatter_per_m_sr": 2e-5},
                                  {"height_m": 400, "extinction_per_m": 2e-4, "backscatter_per_m_sr": 5e-6},
                                  {"height_m": 1200, "extinction_per_m": 0, "backscatter_per_m_sr": 0}]})";
    const Profiles p = run(air_json(s));
    auto lin = [](double z, double a0, double a1, double a2) {
        if (z <= 0) return a0;
        if (z <= 400) return a0 + (a1 - a0) * z / 400;
        if (z <= 1200) return a1 + (a2 - a1) * (z - 400) / 800;
        return a2;
    };
    auto alpha = [&](double z) { return lin(z, 1e-3, 2e-4, 0); };
    auto beta = [&](double z) { return lin(z, 2e-5, 5e-6, 0); };
    const double H = s.height_m, c = kSpeedOfLight_mps;
    const double half_fov = 0.5 * s.rows * s.ifov_urad * 1e-6;
    const double xi = sim::beam_fraction_in_rect(sim::BeamProfile::kGaussian, 0.5e-3, -half_fov,
                                                 half_fov, -half_fov, half_fov);
    for (const auto& [r0, r1] : {std::pair{350.0, 700.0}, {550.0, 650.0}}) {
        const auto [t0, t1] = p.edges(2 * r0 / c, 2 * r1 / c);
        const double expected = receiver_factor() * xi *
                                integrate(
                                    [&](double R) {
                                        const double tau = integrate(alpha, H - R, H, 800);
                                        return beta(H - R) * std::exp(-2 * tau) / (R * R);
                                    },
                                    0.5 * c * t0, 0.5 * c * t1, 2000);
        expect_window(p.window(2 * r0 / c, 2 * r1 / c), expected, fmt::format("{}–{} m", r0, r1));
    }
}

// Layered extinction: a plane's return under α(z) falling linearly from 2e-4/m at the ground to
// 0 at 1500 m is the clear-air return times e^{−2τ}, τ = ∫₀^H α dz, for both estimators (the
// forward pass's photon weights and the capture's paths); same seed, same samples.
TEST(LayeredAtmosphere, PlaneReturnIsAttenuatedByTheColumnsOpticalDepth) {
    for (const std::string estimator : {"direct_indirect", "photon_map"}) {
        AirScene s;
        s.estimator = estimator;
        s.pulses = 3;
        s.gate_from_m = 990;
        s.gate_to_m = 1010;
        s.delta_ns = 0.25;
        s.atmosphere =
            R"({"layers": [{"height_m": 0, "extinction_per_m": 2e-4}, {"height_m": 1500, "extinction_per_m": 0}]})";
        const Profiles hazy = run(air_json(s));
        s.atmosphere = "{}";
        const Profiles clear = run(air_json(s));
        const double tau = 2e-4 * (1000.0 - 1000.0 * 1000.0 / 3000.0);
        const std::vector<double> h = hazy.window(0, 1), c = clear.window(0, 1);
        for (size_t i = 0; i < h.size(); ++i)
            // Off-axis paths are longer by 1/cos θ ≤ 1 + 3e-7 (θ ≤ 0.8 mrad): 1e-7 of τ.
            EXPECT_NEAR(h[i] / c[i], std::exp(-2 * tau), 1e-6) << estimator;
    }
}

}  // namespace
}  // namespace photongate::test
