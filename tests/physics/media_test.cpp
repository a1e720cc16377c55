// Participating media and turbid canopies against closed forms (issue 12, item 2; docs/physics.md,
// Media). A co-axial lidar at height H looks down through a horizontal slab [z_lo, z_hi] onto a
// Lambertian ground of reflectance ρ_g. For a slab of extinction κ (κ = u_L·G(θ) for leaves,
// σ_s + σ_a for matter) and backscatter σ_b (u_L·ρ_L·E[cos² θ_L]/π at nadir for leaves,
// σ_s·p(π) for matter), single scattering gives, along a line of sight at zenith angle θ,
//   canopy: n_c = N₀ · T_opt · A_rx · ξ · σ_b ∫_{R_t}^{R_b} e^{−2κ(R − R_t)} / R² dR
//   ground: n_g = N₀ · T_opt · A_rx · ξ · (ρ_g/π) · cos θ · e^{−2κ·(z_hi − z_lo)/cos θ} / R_g²
// (ξ the beam's energy inside the field of view). The gap probability through the slab is
// P(θ) = e^{−G(θ)·LAI/cos θ}; the two-way ground return is attenuated by P². G and the moments
// E[cos θ_L], E[cos² θ_L] of each leaf angle law are computed here independently of the code
// (closed forms at nadir; a 2-D quadrature over leaf normals off nadir).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <vector>

#include "sim/core/h5.h"
#include "sim/core/units.h"
#include "sim/sim_stage.h"
#include "tests/physics/support.h"

namespace photongate::test {
namespace {

struct SlabScene {
    std::string medium;  // the slab's medium keys (JSON members), "" = no slab
    std::string media;  // the whole scene.media array instead (e.g. a voxel grid), "" = from medium
    double z_lo = 10.0, z_hi = 20.0;
    double height_m = 500.0;
    double roll_deg = 0.0;  // off-nadir view
    double ground_reflectance = 0.3;
    double ifov_urad = 1500.0;
    double divergence_mrad = 0.5;
    std::string estimator = "direct_indirect";
    int max_bounces = 1;
    long photons = 20000;
    std::string gather = R"({"radius_pixels": 0.5})";
    std::string volume_gather = R"({"radius_m": 0.5})";
    int samples_side = 2;
    int pulses = 6;
};

std::string slab_json(const SlabScene& s) {
    const double c = kSpeedOfLight_mps, cos_t = std::cos(s.roll_deg * kDegToRad);
    const double r0 = (s.height_m - s.z_hi - 6.0) / cos_t, r1 = (s.height_m + 6.0) / cos_t;
    const std::string media =
        !s.media.empty() ? s.media
        : s.medium.empty()
            ? "[]"
            : fmt::format(
                  R"([{{"type": "box", "min_enu_m": [-1500, -1500, {}], "max_enu_m": [1500, 1500, {}], {}}}])",
                  s.z_lo, s.z_hi, s.medium);
    return fmt::format(R"({{
  "scene": {{"origin": {{"lat_deg": 43.0, "lon_deg": -77.6, "h_m": 150.0}},
            "geometry": [{{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, 0, 1], "half_size_m": 2000, "material": "g"}}],
            "materials": {{"g": {{"brdf": "lambertian", "reflectance": {}}}}}, "media": {}}},
  "instrument": {{
    "source": {{"wavelength_nm": 1064, "pulse_energy_uj": 10, "pulse_fwhm_ns": 1.0, "beam_profile": "gaussian", "divergence_mrad": {},
                "prf_hz": 20000}},
    "receiver": {{"aperture_diameter_m": 0.1, "optics_transmission": 0.8, "focal_plane": {{"rows": 1, "cols": 1, "ifov_urad": {}}}}},
    "gate": {{"start_ns": {}, "stop_ns": {}, "delta_ns": 0.5}}}},
  "platform": {{"static": {{"position_enu_m": [0, 0, {}], "roll_deg": {}, "pitch_deg": 0, "heading_deg": 0}}}},
  "tasks": [{{"start_s": 0.0, "pulses": {}}}],
  "simulation": {{"photons_per_pulse": {}, "seed": 5, "estimator": "{}", "max_bounces": {}, "samples_per_pixel_side": {},
                  "gather": {}, "volume_gather": {}}}
}})",
                       s.ground_reflectance, media, s.divergence_mrad, s.ifov_urad,
                       std::floor(2 * r0 / c * 1e9), std::ceil(2 * r1 / c * 1e9), s.height_m,
                       s.roll_deg, s.pulses, s.photons, s.estimator, s.max_bounces, s.samples_side,
                       s.gather, s.volume_gather);
}

// Per pulse: counts in the slab's window and in the ground's (range windows along the line of
// sight, ±3 m around each; the pulse is 1 ns).
struct Windows {
    std::vector<double> slab, ground;
};

Windows run(const SlabScene& s) {
    Windows w;
    const double cos_t = std::cos(s.roll_deg * kDegToRad);
    const double c = kSpeedOfLight_mps;
    for_each_pulse(slab_json(s), [&](const sim::SimConfig& cfg, const sim::PulseOutput& out) {
        double slab = 0.0, ground = 0.0;
        size_t v = 0;
        for (size_t k = 0; k < out.spans.row.size(); ++k)
            for (uint32_t b = 0; b < out.spans.length[k]; ++b) {
                const double t = cfg.instrument.gate.start_s +
                                 (out.spans.first_bin[k] + b + 0.5) * cfg.instrument.gate.delta_s;
                const double range = 0.5 * c * t;
                const double x = out.spans.values[v++];
                if (range > (s.height_m - s.z_hi) / cos_t - 3.0 &&
                    range < (s.height_m - s.z_lo) / cos_t + 3.0)
                    slab += x;
                if (std::abs(range - s.height_m / cos_t) < 3.0) ground += x;
            }
        w.slab.push_back(slab);
        w.ground.push_back(ground);
    });
    return w;
}

std::vector<double> ratio(const std::vector<double>& a, const std::vector<double>& b) {
    std::vector<double> r;
    for (size_t i = 0; i < a.size(); ++i) r.push_back(a[i] / b[i]);
    return r;
}

// ∫_a^b g(R) dR by composite Simpson.
double integrate(const std::function<double(double)>& g, double a, double b, int n = 20000) {
    const double h = (b - a) / n;
    double s = g(a) + g(b);
    for (int i = 1; i < n; ++i) s += g(a + i * h) * (i % 2 ? 4.0 : 2.0);
    return s * h / 3.0;
}

double receiver_factor() {  // N₀ · T_opt · A_rx
    return 10e-6 / (kPlanck_js * kSpeedOfLight_mps / 1064e-9) * 0.8 * kPi * 0.05 * 0.05;
}

struct Law {
    std::string name;
    double mean_cos, mean_cos2;             // E[cos θ_L], E[cos² θ_L]: closed forms
    std::function<double(double)> density;  // f(θ_L) on [0, π/2]
};

std::vector<Law> laws() {
    return {{"spherical", 0.5, 1.0 / 3.0, [](double t) { return std::sin(t); }},
            {"uniform", 2.0 / kPi, 0.5, [](double) { return 2.0 / kPi; }},
            {"planophile", 8.0 / (3.0 * kPi), 0.75,
             [](double t) { return 2.0 / kPi * (1.0 + std::cos(2.0 * t)); }},
            {"erectophile", 4.0 / (3.0 * kPi), 0.25,
             [](double t) { return 2.0 / kPi * (1.0 - std::cos(2.0 * t)); }}};
}

// G(θ) = E_n |n·ω| by a 2-D midpoint quadrature over leaf normals.
double projection(const Law& law, double theta) {
    const glm::dvec3 w(std::sin(theta), 0.0, std::cos(theta));
    const int nt = 1500, np = 1500;
    double s = 0.0, ws = 0.0;
    for (int i = 0; i < nt; ++i) {
        const double tl = (i + 0.5) * 0.5 * kPi / nt, f = law.density(tl);
        double ring = 0.0;
        for (int j = 0; j < np; ++j) {
            const double pl = (j + 0.5) * 2.0 * kPi / np;
            ring += std::abs(std::sin(tl) * std::cos(pl) * w.x + std::cos(tl) * w.z);
        }
        s += f * ring / np, ws += f;
    }
    return s / ws;
}

std::string leaves(const std::string& law, double lad = 0.2) {
    return fmt::format(
        R"("leaf_area_density_m2_m3": {}, "leaf_angle_distribution": "{}", "leaf_reflectance": 0.45, "leaf_transmittance": 0.4)",
        lad, law);
}

// Writes `values` ([layer][north][east], `dims`) as the HDF5 dataset `name` of a voxel medium file.
std::filesystem::path write_grid(const std::string& file, const std::string& name,
                                 const std::vector<float>& values,
                                 const std::vector<uint64_t>& dims) {
    const std::filesystem::path p =
        std::filesystem::temp_directory_path() / fmt::format("pg_media_{}_{}.h5", file, ::getpid());
    h5::File f = h5::File::create(p);
    f.write<float>(name, std::span<const float>(values), dims);
    f.close();
    return p;
}

// A spherical canopy of LAD 0.2 as a voxel grid whose cells alternate between 0.2 and the next
// float32 above it (a 3-D checkerboard): the physics of the homogeneous slab to 1e-7, but every
// cell its own run, so the estimators step across voxel boundaries everywhere.
std::string striped_voxel_canopy() {
    std::vector<float> v;
    for (int k = 0; k < 10; ++k)
        for (int j = 0; j < 5; ++j)
            for (int i = 0; i < 5; ++i)
                v.push_back((i + j + k) % 2 ? std::nextafter(0.2f, 1.0f) : 0.2f);
    const std::filesystem::path p = write_grid("striped", "leaf_area_density", v, {10, 5, 5});
    return fmt::format(
        R"([{{"type": "voxels", "leaf_area_density_m2_m3": "{}", "voxel_m": 1, "cell_m": 462,
                             "min_enu_m": [-1155, -1155, 10], "leaf_angle_distribution": "spherical",
                             "leaf_reflectance": 0.45, "leaf_transmittance": 0.4}}])",
        p.string());
}

// The canopy's single-scattering return against the ground's, at nadir, per leaf angle law:
// the ratio of the closed forms. ξ, the pixel quadrature and N₀ cancel; what is left is the
// slab's 1/R² integral and the leaves' G and backscatter. The spherical law's Γ is in closed
// form in the code too (the ratio holds to 1e-6); the others' is tabulated (quadrature over 32 ×
// 64 leaf normals: 2e-3 at nadir backscatter, tests/unit/sim/scene/medium_test.cpp).
TEST(Canopy, CanopyToGroundEnergyRatioIsTheClosedFormForEveryLeafAngleLaw) {
    for (const Law& law : laws()) {
        SlabScene s;
        s.medium = leaves(law.name);
        const Windows w = run(s);
        const double u = 0.2, kappa = u * law.mean_cos, sigma_b = u * 0.45 * law.mean_cos2 / kPi;
        const double rt = s.height_m - s.z_hi, rb = s.height_m - s.z_lo;
        const double canopy =
            sigma_b *
            integrate([&](double R) { return std::exp(-2 * kappa * (R - rt)) / (R * R); }, rt, rb);
        const double ground =
            0.3 / kPi * std::exp(-2 * kappa * (s.z_hi - s.z_lo)) / (s.height_m * s.height_m);
        const MeanSe m = mean_se(ratio(w.slab, w.ground));
        const double tol = (law.name == "spherical" ? 1e-6 : 3e-3) * canopy / ground;
        std::printf("canopy/ground %-11s %.6f vs %.6f: %+.2e (SE %.1e)\n", law.name.c_str(), m.mean,
                    canopy / ground, m.mean / (canopy / ground) - 1, m.se / m.mean);
        EXPECT_NEAR(m.mean, canopy / ground, 5 * m.se + tol)
            << law.name << ": relative error " << m.mean / (canopy / ground) - 1 << ", SE "
            << m.se / m.mean;
    }
}

// Gap probability: the ground's return through the slab over the one without it is
// P(θ)² = e^{−2 G(θ) LAI / cos θ}, for each law at 0°, 30° and 55° off nadir (both runs use the
// same sample rays, so the ratio is exact per sample). Allowed: 5e-5 of P², for the closed
// form's single line of sight against the samples' spread over the beam (the slant factor
// 1/cos θ curves: 1.5e-5 at 55°) and G's interpolation on 257 nodes of |μ|.
TEST(Canopy, GapProbabilityIsExpOfMinusGLaiOverCosThetaForEveryLeafAngleLaw) {
    for (const Law& law : laws())
        for (double theta_deg : {0.0, 30.0, 55.0}) {
            SlabScene s;
            s.roll_deg = theta_deg;
            s.medium = leaves(law.name, 0.25);
            const Windows with = run(s);
            s.medium.clear();
            const Windows without = run(s);
            const double theta = theta_deg * kDegToRad, lai = 0.25 * (s.z_hi - s.z_lo);
            const double p = std::exp(-projection(law, theta) * lai / std::cos(theta));
            const MeanSe m = mean_se(ratio(with.ground, without.ground));
            std::printf("gap %-11s %4.0f deg: P^2 %.6f vs %.6f: %+.2e\n", law.name.c_str(),
                        theta_deg, m.mean, p * p, m.mean / (p * p) - 1);
            EXPECT_NEAR(m.mean, p * p, 5 * m.se + 5e-5 * p * p)
                << law.name << " at " << theta_deg << " deg: relative error "
                << m.mean / (p * p) - 1;
        }
}

// The forward pass and the volume photon map: photons sample their free paths in the slab and
// are stored where they interact; with max_bounces 1 they stop there, so the photon-map
// estimator's ground return is the uncollided light (Beer–Lambert both ways) and its slab
// return the single scattering of the closed form. Thin and thick slabs of fog (isotropic and
// Henyey–Greenstein) and a spherical canopy. Gather radius 5 cm against a 10 m slab: the blur
// at its faces biases the slab's estimate by about r/(8·depth) ≈ 6e-4, allowed for.
struct PhotonMapCase {
    std::string name, medium;
    double kappa, sigma_b;
};

class SlabPhotonMap : public ::testing::TestWithParam<PhotonMapCase> {};

TEST_P(SlabPhotonMap, UncollidedGroundAndSingleScatteringMatchTheClosedForms) {
    const PhotonMapCase pc = GetParam();
    SlabScene s;
    if (pc.medium == "voxels")
        s.media = striped_voxel_canopy();
    else
        s.medium = pc.medium;
    s.estimator = "photon_map";
    s.photons = 100000;
    s.samples_side = 24;
    s.gather = R"({"radius_m": 0.05})";
    s.volume_gather = R"({"radius_m": 0.05})";
    s.pulses = 8;
    const Windows with = run(s);
    s.medium.clear(), s.media.clear();
    const Windows without = run(s);
    const double depth = s.z_hi - s.z_lo;
    const double t2 = std::exp(-2 * pc.kappa * depth);
    const MeanSe g = mean_se(ratio(with.ground, without.ground));
    std::printf("%s: ground %+.2e (SE %.1e)\n", pc.name.c_str(), g.mean / t2 - 1, g.se / t2);
    EXPECT_NEAR(g.mean, t2, 5 * g.se)
        << pc.name << " ground: relative error " << g.mean / t2 - 1 << ", SE " << g.se / t2;

    // ξ: the Gaussian beam (σ = θ_d/2 per axis) inside the ±0.75 mrad field of view.
    const double xi = std::pow(std::erf(0.75 / (0.25 * std::sqrt(2.0))), 2);
    const double rt = s.height_m - s.z_hi, rb = s.height_m - s.z_lo;
    const double slab =
        receiver_factor() * xi * pc.sigma_b *
        integrate([&](double R) { return std::exp(-2 * pc.kappa * (R - rt)) / (R * R); }, rt, rb);
    const MeanSe m = mean_se(with.slab);
    std::printf("%s: slab %+.2e (SE %.1e)\n", pc.name.c_str(), m.mean / slab - 1, m.se / slab);
    EXPECT_NEAR(m.mean, slab, 5 * m.se + 6e-4 * slab)
        << pc.name << " slab: relative error " << m.mean / slab - 1 << ", SE " << m.se / slab;
}

INSTANTIATE_TEST_SUITE_P(
    Media, SlabPhotonMap,
    ::testing::Values(
        PhotonMapCase{"thin isotropic fog",
                      R"("scattering_per_m": 0.004, "absorption_per_m": 0.001)", 0.005,
                      0.004 / (4 * kPi)},
        PhotonMapCase{
            "thick HG fog",
            R"("scattering_per_m": 0.06, "absorption_per_m": 0.01, "phase": {"type": "henyey_greenstein", "g": 0.7})",
            0.07, 0.06 * (1 - 0.49) / (4 * kPi * std::pow(1.7, 3))},
        PhotonMapCase{"spherical canopy", leaves("spherical"), 0.1, 0.2 * 0.45 / (3 * kPi)},
        PhotonMapCase{"spherical canopy in voxels", "voxels", 0.1, 0.2 * 0.45 / (3 * kPi)}),
    [](const auto& info) {
        std::string n = info.param.name;
        for (char& ch : n)
            if (ch == ' ') ch = '_';
        return n;
    });

// Multiple scattering in a canopy, two ways: the direct + indirect estimator (first interaction
// from the beam by MediaSolver, the rest from the photon maps) against the photon map for
// everything, max_bounces 4, the same spherical canopy slab (LAI 2, albedo 0.85). Their slab
// returns must agree within 5 SE of the difference plus the volume gather's face blur on the
// photon map's share (r/(8·depth) = 3.1e-3 at r = 0.25 m), and both must exceed the single
// scattering of the closed form by more than 3 SE (the multiple scattering adds a few per cent).
TEST(Canopy, DirectIndirectAndPhotonMapAgreeOnMultipleScattering) {
    SlabScene s;
    s.medium = leaves("spherical");
    s.max_bounces = 4;
    s.photons = 100000;
    s.samples_side = 8;
    s.pulses = 12;
    // A wide beam in a wider field: the beam spans many sample rays, and no gather sphere lies
    // near the field's edge (1 mrad σ against a 3 mrad half-field: 0.96 m to spare at 480 m).
    s.divergence_mrad = 2.0;
    s.ifov_urad = 6000;
    s.volume_gather = R"({"radius_m": 0.25})";
    s.gather = R"({"radius_m": 0.25})";
    const Windows di = run(s);
    s.estimator = "photon_map";
    const Windows pm = run(s);
    const MeanSe a = mean_se(di.slab), b = mean_se(pm.slab);
    const double xi = std::pow(std::erf(3.0 / (1.0 * std::sqrt(2.0))), 2);
    const double rt = s.height_m - s.z_hi, rb = s.height_m - s.z_lo;
    const double single =
        receiver_factor() * xi * 0.2 * 0.45 / (3 * kPi) *
        integrate([&](double R) { return std::exp(-2 * 0.1 * (R - rt)) / (R * R); }, rt, rb);
    std::printf(
        "canopy multiple scattering: d+i %.6g (SE %.2g), photon map %.6g (SE %.2g), single %.6g: "
        "d+i/single %.4f, pm/single %.4f\n",
        a.mean, a.se, b.mean, b.se, single, a.mean / single, b.mean / single);
    EXPECT_NEAR(a.mean, b.mean, 5 * std::hypot(a.se, b.se) + 3.1e-3 * b.mean);
    EXPECT_GT(a.mean - single, 3 * a.se);
    EXPECT_GT(b.mean - single, 3 * b.se);
}

// The direct estimator's media return (MediaSolver) for the same fog slabs, against the closed
// form with ξ: exact but for the beam's angular spread inside the pixel (below 1e-6).
TEST(Fog, DirectSingleScatteringIsTheClosedForm) {
    for (
        const auto& [medium, kappa, sigma_b] :
        {std::tuple{std::string(R"("scattering_per_m": 0.004, "absorption_per_m": 0.001)"), 0.005,
                    0.004 / (4 * kPi)},
         std::tuple{
             std::string(
                 R"("scattering_per_m": 0.06, "absorption_per_m": 0.01, "phase": {"type": "rayleigh"})"),
             0.07, 0.06 * 3.0 / (8 * kPi)}}) {
        SlabScene s;
        s.medium = medium;
        s.samples_side = 8;
        const Windows w = run(s);
        const Windows* ws = &w;
        // The same samples see the ground: its ratio to the closed form removes the pixel
        // quadrature's noise (ξ and the beam weights cancel).
        const double rt = s.height_m - s.z_hi, rb = s.height_m - s.z_lo;
        const double slab =
            sigma_b *
            integrate([&](double R) { return std::exp(-2 * kappa * (R - rt)) / (R * R); }, rt, rb);
        const double ground =
            0.3 / kPi * std::exp(-2 * kappa * (s.z_hi - s.z_lo)) / (s.height_m * s.height_m);
        const MeanSe m = mean_se(ratio(ws->slab, ws->ground));
        std::printf("direct fog slab/ground %+.2e (SE %.1e)\n", m.mean / (slab / ground) - 1,
                    m.se / m.mean);
        EXPECT_NEAR(m.mean, slab / ground, 5 * m.se + 1e-6 * slab / ground)
            << medium << ": relative error " << m.mean / (slab / ground) - 1;
    }
}

// A voxel canopy of ten 1 m layers of different leaf area density (one empty) over 5 × 5 columns
// of 462 m, so that the 55° line of sight crosses a column boundary inside the canopy. Along the
// line of sight the one-way depth τ(R) is piecewise linear, and single scattering gives
//   canopy/ground = Σ_k σ_b,k ∫_layer k e^{−2τ(R)}/R² dR  /  (ρ_g/π · e^{−2τ_total} / H²)
// at nadir, σ_b,k = u_k·ρ_L/(3π) for spherical leaves; and the gap probability is
// e^{−G(θ)·Σ u_k·Δz / cos θ}. The same tolerances as the box slab's.
const std::vector<double>& layer_lad() {
    static const std::vector<double> u = {0.1,  0.4, 0.0, 0.25, 0.6,
                                          0.05, 0.3, 0.0, 0.2,  0.5};  // bottom up
    return u;
}

std::string voxel_canopy(const std::string& law) {
    std::vector<float> v;
    for (double u : layer_lad()) v.insert(v.end(), 25, float(u));
    const std::filesystem::path p = write_grid("layered", "leaf_area_density", v, {10, 5, 5});
    return fmt::format(
        R"([{{"type": "voxels", "leaf_area_density_m2_m3": "{}", "voxel_m": 1, "cell_m": 462,
                             "min_enu_m": [-1155, -1155, 10], "leaf_angle_distribution": "{}",
                             "leaf_reflectance": 0.45, "leaf_transmittance": 0.4}}])",
        p.string(), law);
}

TEST(VoxelCanopy, LayeredGridGivesTheClosedFormsOfItsLayers) {
    SlabScene s;
    s.media = voxel_canopy("spherical");
    const Windows w = run(s);
    const std::vector<double>& u = layer_lad();
    const double rt = s.height_m - s.z_hi;
    auto tau = [&](double R) {  // one-way depth from the canopy top down to range R (nadir)
        double t = 0.0;
        for (int k = 9; k >= 0; --k) {
            const double top = rt + (9 - k), depth = std::clamp(R - top, 0.0, 1.0);
            t += 0.5 * u[k] * depth;
        }
        return t;
    };
    double canopy = 0.0;
    for (int k = 0; k < 10; ++k) {
        const double top = rt + (9 - k);
        canopy += u[k] * 0.45 / (3 * kPi) *
                  integrate([&](double R) { return std::exp(-2 * tau(R)) / (R * R); }, top,
                            top + 1.0, 2000);
    }
    const double ground = 0.3 / kPi * std::exp(-2 * tau(rt + 10.0)) / (s.height_m * s.height_m);
    const MeanSe m = mean_se(ratio(w.slab, w.ground));
    std::printf("voxel canopy/ground %.6f vs %.6f: %+.2e (SE %.1e)\n", m.mean, canopy / ground,
                m.mean / (canopy / ground) - 1, m.se / m.mean);
    EXPECT_NEAR(m.mean, canopy / ground, 5 * m.se + 1e-6 * canopy / ground)
        << "relative error " << m.mean / (canopy / ground) - 1;

    double lai = 0.0;
    for (double x : u) lai += x;
    for (const Law& law : {laws()[0], laws()[3]})
        for (double theta_deg : {0.0, 30.0, 55.0}) {
            SlabScene g;
            g.roll_deg = theta_deg;
            g.media = voxel_canopy(law.name);
            const Windows with = run(g);
            g.media.clear();
            const Windows without = run(g);
            const double theta = theta_deg * kDegToRad;
            const double p = std::exp(-projection(law, theta) * lai / std::cos(theta));
            const MeanSe r = mean_se(ratio(with.ground, without.ground));
            std::printf("voxel gap %-11s %4.0f deg: P^2 %.6f vs %.6f: %+.2e\n", law.name.c_str(),
                        theta_deg, r.mean, p * p, r.mean / (p * p) - 1);
            EXPECT_NEAR(r.mean, p * p, 5 * r.se + 5e-5 * p * p)
                << law.name << " at " << theta_deg << " deg";
        }
}

// Matter in voxels: a smoke column whose density doubles layer by layer (1, 2, 4, 8 over four
// 2.5 m layers) times σ_s 0.004, σ_a 0.001 (isotropic). The direct estimator's return against
// the layered closed form, as for the homogeneous fog slab.
TEST(VoxelFog, DirectSingleScatteringThroughDensityLayersIsTheClosedForm) {
    const std::vector<double> rho = {1, 2, 4, 8};  // bottom up
    const std::filesystem::path p =
        write_grid("smoke", "density", std::vector<float>(rho.begin(), rho.end()), {4, 1, 1});
    SlabScene s;
    s.samples_side = 8;
    s.media = fmt::format(
        R"([{{"type": "voxels", "density": "{}", "voxel_m": 2.5, "cell_m": 3000, "min_enu_m": [-1500, -1500, 10],
                               "scattering_per_m": 0.004, "absorption_per_m": 0.001}}])",
        p.string());
    const Windows w = run(s);
    const double rt = s.height_m - s.z_hi;
    auto tau = [&](double R) {
        double t = 0.0;
        for (int k = 3; k >= 0; --k)
            t += 0.005 * rho[k] * std::clamp(R - (rt + 2.5 * (3 - k)), 0.0, 2.5);
        return t;
    };
    double slab = 0.0;
    for (int k = 0; k < 4; ++k) {
        const double top = rt + 2.5 * (3 - k);
        slab += rho[k] * 0.004 / (4 * kPi) *
                integrate([&](double R) { return std::exp(-2 * tau(R)) / (R * R); }, top, top + 2.5,
                          4000);
    }
    const double ground = 0.3 / kPi * std::exp(-2 * tau(rt + 10.0)) / (s.height_m * s.height_m);
    const MeanSe m = mean_se(ratio(w.slab, w.ground));
    std::printf("voxel smoke slab/ground %+.2e (SE %.1e)\n", m.mean / (slab / ground) - 1,
                m.se / m.mean);
    EXPECT_NEAR(m.mean, slab / ground, 5 * m.se + 1e-6 * slab / ground)
        << "relative error " << m.mean / (slab / ground) - 1;
}

}  // namespace
}  // namespace photongate::test
