// Media (sim/scene/medium.h): phase functions, the leaves' projection and scattering functions,
// box clipping, Beer–Lambert depth and free-path sampling, each against closed forms or an
// independent quadrature. Statistical checks use N draws and |x − expected| < 5 SE; the
// χ² checks compare with the critical value at p = 1e-4.
#include "sim/scene/medium.h"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>
#include <vector>

#include "sim/core/config.h"
#include "sim/core/error.h"
#include "sim/core/units.h"
#include "tests/support/test_support.h"

namespace photongate::sim {
namespace {

// χ² critical values at p = 1e-4 by degrees of freedom (9, 19).
double chi2_critical(int dof) {
    return dof == 9 ? 33.72 : dof == 19 ? 51.18 : 1e300;
}

glm::dvec3 dir(double theta, double phi) {
    return {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
}

std::vector<PhaseFunction> phases() {
    return {{PhaseKind::kIsotropic, 0.0},
            {PhaseKind::kHenyeyGreenstein, 0.7},
            {PhaseKind::kHenyeyGreenstein, -0.4},
            {PhaseKind::kHenyeyGreenstein, 0.95},
            {PhaseKind::kRayleigh, 0.0}};
}

TEST(PhaseFunction, IntegratesToOneOverTheSphere) {
    for (const PhaseFunction& p : phases()) {
        // ∫ p dω = 2π ∫ p(μ) dμ, midpoint in μ (p is smooth; HG 0.95 is peaked: many nodes).
        const int n = 400000;
        double s = 0.0;
        for (int i = 0; i < n; ++i) s += p.eval(-1.0 + (i + 0.5) * 2.0 / n);
        EXPECT_NEAR(s * 2.0 / n * 2.0 * kPi, 1.0, 1e-6) << int(p.kind) << " g " << p.g;
    }
}

TEST(PhaseFunction, SampledMeanCosineIsG) {
    for (const PhaseFunction& p : phases()) {
        Rng rng(1, 2, RngStream::kMedium, uint64_t(p.kind) * 100 + uint64_t(50 + 40 * p.g));
        const glm::dvec3 w = glm::normalize(glm::dvec3(0.3, -0.2, -0.9));
        const int n = 200000;
        double s = 0.0, s2 = 0.0;
        for (int i = 0; i < n; ++i) {
            const double u1 = rng.uniform(), u2 = rng.uniform();
            const double c = glm::dot(p.sample(w, u1, u2), w);
            s += c, s2 += c * c;
        }
        const double mean = s / n, se = std::sqrt((s2 / n - mean * mean) / n);
        EXPECT_NEAR(mean, p.mean_cosine(), 5.0 * se) << int(p.kind) << " g " << p.g;
    }
}

TEST(PhaseFunction, SamplesFollowTheDensityChiSquare) {
    for (const PhaseFunction& p : phases()) {
        Rng rng(3, 4, RngStream::kMedium, uint64_t(p.kind) * 100 + uint64_t(50 + 40 * p.g));
        const glm::dvec3 w(0.0, 0.0, 1.0);
        const int bins = 20, n = 100000;
        std::vector<double> count(bins, 0.0), expect(bins, 0.0);
        for (int i = 0; i < n; ++i) {
            const double u1 = rng.uniform(), u2 = rng.uniform();
            const double c = p.sample(w, u1, u2).z;
            count[std::min(bins - 1, int((c + 1.0) * 0.5 * bins))] += 1.0;
        }
        for (int b = 0; b < bins; ++b) {
            const int m = 2000;
            for (int k = 0; k < m; ++k)
                expect[b] += p.eval(-1.0 + (b + (k + 0.5) / m) * 2.0 / bins);
            expect[b] *= 2.0 / bins / m * 2.0 * kPi * n;
        }
        double chi2 = 0.0;
        for (int b = 0; b < bins; ++b)
            chi2 += (count[b] - expect[b]) * (count[b] - expect[b]) / expect[b];
        EXPECT_LT(chi2, chi2_critical(bins - 1)) << int(p.kind) << " g " << p.g;
    }
}

const LeafAngleDistribution kLaws[] = {
    LeafAngleDistribution::kSpherical, LeafAngleDistribution::kUniform,
    LeafAngleDistribution::kPlanophile, LeafAngleDistribution::kErectophile};

// G at nadir is E[cos θ_L] and the backscatter at nadir E[cos² θ_L]·ρ/π, in closed form:
// spherical 1/2, 1/3; uniform 2/π, 1/2; planophile 8/(3π), 3/4; erectophile 4/(3π), 1/4.
struct LawMoments {
    double mean_cos, mean_cos2;
};
LawMoments moments(LeafAngleDistribution d) {
    switch (d) {
        case LeafAngleDistribution::kSpherical:
            return {0.5, 1.0 / 3.0};
        case LeafAngleDistribution::kUniform:
            return {2.0 / kPi, 0.5};
        case LeafAngleDistribution::kPlanophile:
            return {8.0 / (3.0 * kPi), 0.75};
        case LeafAngleDistribution::kErectophile:
            return {4.0 / (3.0 * kPi), 0.25};
    }
    return {};
}

TEST(LeafOptics, ProjectionMatchesClosedFormsAndIntegratesToAHalf) {
    for (LeafAngleDistribution d : kLaws) {
        const LeafOptics l(d, 0.45, 0.4);
        EXPECT_NEAR(l.projection(1.0), moments(d).mean_cos, 2e-6) << int(d);
        EXPECT_NEAR(l.projection(-1.0), moments(d).mean_cos, 2e-6) << int(d);
        // ∫₀¹ G(μ) dμ = ½ for every leaf angle distribution (Ross 1981).
        const int n = 20000;
        double s = 0.0;
        for (int i = 0; i < n; ++i) s += l.projection((i + 0.5) / n);
        EXPECT_NEAR(s / n, 0.5, 2e-5) << int(d);
        // The inclination density integrates to 1.
        double f = 0.0;
        for (int i = 0; i < n; ++i) f += l.inclination_density((i + 0.5) * 0.5 * kPi / n);
        EXPECT_NEAR(f * 0.5 * kPi / n, 1.0, 1e-6) << int(d);
    }
}

TEST(LeafOptics, BackscatterAtNadirIsTheSecondMomentOfTheLeafNormals) {
    for (LeafAngleDistribution d : kLaws) {
        const LeafOptics l(d, 0.45, 0.4);
        const double expected = 0.45 * moments(d).mean_cos2 / kPi;
        EXPECT_NEAR(l.scattering({0, 0, -1}, {0, 0, 1}), expected, 2e-3 * expected) << int(d);
        EXPECT_NEAR(l.scattering_quadrature({0, 0, -1}, {0, 0, 1}, 400, 800), expected,
                    1e-5 * expected)
            << int(d);
    }
}

TEST(LeafOptics, SphericalClosedFormMatchesQuadrature) {
    const LeafOptics l(LeafAngleDistribution::kSpherical, 0.45, 0.4);
    const glm::dvec3 wi = glm::normalize(glm::dvec3(0.2, 0.1, -0.97));
    for (double beta : {0.0, 0.3, 1.0, 1.57, 2.2, 2.9, kPi}) {
        // ω at angle β from ω' (rotate about an axis normal to ω').
        const glm::dvec3 a = glm::normalize(glm::cross(wi, glm::dvec3(1, 0, 0)));
        const glm::dvec3 wo = std::cos(beta) * wi + std::sin(beta) * glm::cross(a, wi);
        const double q = l.scattering_quadrature(wi, wo, 600, 1200);
        EXPECT_NEAR(l.scattering(wi, wo), q, 2e-4 * (q + 0.01)) << beta;
    }
}

TEST(LeafOptics, TablesMatchQuadratureAndConserveEnergy) {
    for (LeafAngleDistribution d : kLaws) {
        const LeafOptics l(d, 0.45, 0.4);
        double worst = 0.0, peak = 0.0;
        for (double ti : {0.1, 0.7, 1.2, 2.0, 2.9})
            for (double to : {0.05, 0.8, 1.5, 2.3, 3.1})
                for (double dphi : {0.0, 0.9, 2.0, 3.1}) {
                    const glm::dvec3 wi = dir(ti, 0.4), wo = dir(to, 0.4 + dphi);
                    const double q = l.scattering_quadrature(wi, wo, 200, 400);
                    worst = std::max(worst, std::abs(l.scattering(wi, wo) - q)),
                    peak = std::max(peak, q);
                }
        // Interpolation on the 49 × 49 × 25 grid of (θ', θ, Δφ): within 1 % of the function's
        // peak (measured: below 0.4 %).
        EXPECT_LT(worst, 0.01 * peak) << int(d);
        // ∫ Γ/π dω = (ρ + τ)·G(ω') for several incidences (the table's quadrature, 200 × 400
        // nodes).
        for (double ti : {0.0, 0.6, 1.3, 2.5}) {
            const glm::dvec3 wi = dir(ti, 0.0);
            const int nt = 200, np = 400;
            double s = 0.0;
            for (int i = 0; i < nt; ++i)
                for (int j = 0; j < np; ++j) {
                    const double th = (i + 0.5) * kPi / nt;
                    s += l.scattering(wi, dir(th, (j + 0.5) * 2.0 * kPi / np)) * std::sin(th);
                }
            s *= (kPi / nt) * (2.0 * kPi / np);
            const double expected = l.albedo() * l.projection(wi.z);
            EXPECT_NEAR(s, expected, 0.01 * expected) << int(d) << " incidence " << ti;
        }
    }
}

TEST(LeafOptics, SampledDirectionsFollowTheScatteringFunction) {
    // Spherical: the scattering angle's cosine in 20 bins against the closed form; planophile:
    // the outgoing μ in 10 bins against the quadrature.
    for (LeafAngleDistribution d :
         {LeafAngleDistribution::kSpherical, LeafAngleDistribution::kPlanophile}) {
        const LeafOptics l(d, 0.45, 0.25);
        const glm::dvec3 wi = glm::normalize(glm::dvec3(0.5, 0.0, -0.8));
        const bool sph = d == LeafAngleDistribution::kSpherical;
        const int bins = sph ? 20 : 10, n = 100000;
        std::vector<double> count(bins, 0.0), expect(bins, 0.0);
        Rng rng(5, 6, RngStream::kMedium, uint64_t(d));
        for (int i = 0; i < n; ++i) {
            const glm::dvec3 wo = l.sample(wi, rng);
            const double x = sph ? glm::dot(wo, wi) : wo.z;
            count[std::min(bins - 1, int((x + 1.0) * 0.5 * bins))] += 1.0;
        }
        // Expected: n · ∫_bin σ(ω'→ω)/(albedo · G) dω, over the bin's band of μ (or cos β).
        const double norm = l.albedo() * l.projection(wi.z);
        const glm::dvec3 a = glm::normalize(glm::cross(wi, glm::dvec3(0, 1, 0))),
                         b = glm::cross(wi, a);
        for (int k = 0; k < bins; ++k) {
            const int m = sph ? 200 : 16, nphi = sph ? 1 : 24;
            double s = 0.0;
            for (int i = 0; i < m; ++i) {
                const double x = -1.0 + (k + (i + 0.5) / m) * 2.0 / bins,
                             sx = std::sqrt(1.0 - x * x);
                for (int j = 0; j < nphi; ++j) {
                    const double phi = (j + 0.5) * 2.0 * kPi / nphi;
                    const glm::dvec3 wo = sph ? x * wi + sx * a : dir(std::acos(x), phi);
                    s += (sph ? 2.0 * kPi * l.scattering(wi, wo)
                              : l.scattering_quadrature(wi, wo, 32, 64) * 2.0 * kPi / nphi);
                }
            }
            (void)b;
            expect[k] = n * s * (2.0 / bins / m) / norm;
        }
        double chi2 = 0.0, total = 0.0;
        for (int k = 0; k < bins; ++k)
            chi2 += (count[k] - expect[k]) * (count[k] - expect[k]) / expect[k], total += expect[k];
        EXPECT_NEAR(total, n, 2e-3 * n) << int(d);  // the expected counts' own normalisation
        EXPECT_LT(chi2, chi2_critical(bins - 1)) << int(d);
    }
}

Media slab(double sigma_s, double sigma_a) {
    Medium m;
    m.box = {{-100, -100, 10}, {100, 100, 30}};
    m.scattering_per_m = sigma_s, m.absorption_per_m = sigma_a;
    return Media({m});
}

TEST(Media, BeerLambertThroughASlab) {
    const Media media = slab(0.03, 0.02);
    for (double theta : {0.0, 0.5, 1.0}) {
        const glm::dvec3 d = dir(kPi - theta, 0.7);                          // downward
        const glm::dvec3 a(0, 0, 50), b = a + d * (60.0 / std::cos(theta));  // to z = −10
        EXPECT_NEAR(media.optical_depth(a, b), 0.05 * 20.0 / std::cos(theta), 1e-12);
        EXPECT_NEAR(media.transmission(a, b), std::exp(-0.05 * 20.0 / std::cos(theta)), 1e-12);
        // A segment ending inside the slab.
        const glm::dvec3 c = a + d * (30.0 / std::cos(theta));  // z = 20
        EXPECT_NEAR(media.optical_depth(a, c), 0.05 * 10.0 / std::cos(theta), 1e-12);
    }
    EXPECT_DOUBLE_EQ(media.optical_depth({0, 0, 50}, {0, 0, 40}), 0.0);
}

TEST(Media, FreePathsFollowBeerLambert) {
    const Media media = slab(0.03, 0.02);  // τ = 1 vertically
    const glm::dvec3 o(0, 0, 50), d(0, 0, -1);
    Rng rng(7, 8, RngStream::kMedium, 0);
    const int n = 200000;
    int hits = 0;
    double s = 0.0, s2 = 0.0;
    for (int i = 0; i < n; ++i) {
        const auto e = media.sample_interaction(o, d, 60.0, rng.uniform_open0());
        if (!e) continue;
        ++hits;
        const double depth = e->t - 20.0;  // metres into the slab
        ASSERT_GE(depth, 0.0);
        ASSERT_LE(depth, 20.0);
        s += depth, s2 += depth * depth;
    }
    const double p = 1.0 - std::exp(-1.0);
    EXPECT_NEAR(double(hits) / n, p, 5.0 * std::sqrt(p * (1 - p) / n));
    // Mean depth of an interaction inside [0, L] for σ: 1/σ − L/(e^{σL} − 1).
    const double sigma = 0.05, L = 20.0, mean = s / hits,
                 se = std::sqrt((s2 / hits - mean * mean) / hits);
    EXPECT_NEAR(mean, 1.0 / sigma - L / (std::exp(sigma * L) - 1.0), 5.0 * se);
    // A surface before the slab stops the ray first.
    EXPECT_FALSE(media.sample_interaction(o, d, 15.0, 1e-300).has_value());
}

TEST(Media, CanopyExtinctionFollowsG) {
    Medium m;
    m.box = {{-100, -100, 0}, {100, 100, 10}};
    m.leaf_area_density = 0.3;
    m.leaves = std::make_shared<LeafOptics>(LeafAngleDistribution::kPlanophile, 0.4, 0.3);
    const Media media({m});
    for (double theta : {0.0, 0.6, 1.1}) {
        const glm::dvec3 d = dir(kPi - theta, 0.2);
        const glm::dvec3 a(0, 0, 20), b = a + d * (30.0 / std::cos(theta));
        EXPECT_NEAR(media.optical_depth(a, b),
                    0.3 * m.leaves->projection(std::cos(theta)) * 10.0 / std::cos(theta), 1e-12);
    }
    EXPECT_DOUBLE_EQ(m.albedo(), 0.7);
}

TEST(MediaConfig, OverlapsBothFormsAndOtherShapesAreRefused) {
    auto read = [](const std::string& media) {
        ConfigDocument doc =
            ConfigDocument::from_text(R"({"media": )" + media + "}", "scene.json", ".");
        ConfigReader r = doc.root();
        const Media m = read_media(r, LocalFrame(Geodetic{0.7, -1.3, 0.0}));
        doc.finish();
        return m.size();
    };
    const std::string fog =
        R"({"type": "box", "min_enu_m": [0, 0, 0], "max_enu_m": [10, 10, 10], "scattering_per_m": 0.01})";
    EXPECT_EQ(read("[" + fog + "]"), 1u);
    const std::string touching =
        R"({"type": "box", "min_enu_m": [10, 0, 0], "max_enu_m": [20, 10, 10], "absorption_per_m": 0.01})";
    EXPECT_EQ(read("[" + fog + ", " + touching + "]"), 2u);
    test::expect_names_all(test::config_error_of([&] { read("[" + fog + ", " + fog + "]"); }),
                           {"media[1].min_enu_m", "overlaps"});
    test::expect_names_all(
        test::config_error_of([&] {
            read(
                R"([{"type": "box", "min_enu_m": [0, 0, 0], "max_enu_m": [1, 1, 1], "scattering_per_m": 0.1, "leaf_area_density_m2_m3": 1}])");
        }),
        {"leaf_area_density_m2_m3", "not both"});
    test::expect_names_all(test::config_error_of([&] {
                               read(R"([{"type": "obj", "voxel_m": 1, "scattering_per_m": 0.1}])");
                           }),
                           {"media[0].path"});
    test::expect_names_all(test::config_error_of([&] { read(R"([{"type": "voxels"}])"); }),
                           {"media[0].density", "takes a file"});
    test::expect_names_all(
        test::config_error_of([&] {
            read(
                R"([{"type": "box", "min_enu_m": [0, 0, 5], "max_enu_m": [1, 1, 1], "scattering_per_m": 0.1}])");
        }),
        {"media[0].max_enu_m", "exceed"});
    test::expect_names_all(
        test::config_error_of([&] {
            read(
                R"([{"type": "box", "min_enu_m": [0, 0, 0], "max_enu_m": [1, 1, 1], "leaf_area_density_m2_m3": 1,
                      "leaf_reflectance": 0.7, "leaf_transmittance": 0.5}])");
        }),
        {"leaf_transmittance", "exceeds 1"});
    test::expect_names_all(
        test::config_error_of([&] {
            read(
                R"([{"type": "box", "min_enu_m": [0, 0, 0], "max_enu_m": [1, 1, 1], "scattering_per_m": 0.1,
                      "phase": {"type": "henyey_greenstein", "g": 1.0}}])");
        }),
        {"phase.g"});
}

}  // namespace
}  // namespace photongate::sim
