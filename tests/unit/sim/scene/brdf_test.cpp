// The BRDF family (sim/scene/brdf.h) against its defining properties, for parameter sets other
// than any scene's: reciprocity; the sample's pdf and weight against pdf() and f(); the sampled
// directions against pdf() (χ² over cells of the hemisphere); the albedo against an integral of
// f·cos that does not use the model's sampling (a quadrature) and against the mean sample weight;
// the white furnace (albedo parameters at 1 reflect everything at every incidence); and the
// parts' closed forms (GGX normalisation, the visible-normal identity, Fresnel).
//
// Statistical checks use k = 5 (two-sided false-failure rate 6e-7 per check) or a χ² critical
// value at p = 1e-4; quadrature checks state their own error bound.
#include "sim/scene/brdf.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "sim/core/rng.h"
#include "sim/scene/material.h"

namespace photongate::sim {
namespace {

constexpr double kSigmas = 5.0;

struct Case {
    std::string name;
    Material m;
    bool smooth = true;  // f·cos smooth enough for a (θ, φ) midpoint quadrature
};

std::vector<Case> cases() {
    return {
        {"lambertian 0.7", LambertianMaterial{0.7}},
        {"oren_nayar 0.8 σ0.5", OrenNayarMaterial(0.8, 0.5)},
        {"oren_nayar 1 σ1", OrenNayarMaterial(1.0, 1.0)},
        {"glossy F0 0.04 α0.3 ρd 0.6", GlossyMaterial(0.04, 0.3, 0.6)},
        {"glossy F0 1 α0.6", GlossyMaterial(1.0, 0.6, 0.0)},
        {"glossy F0 0.5 α0.05 ρd 0.3", GlossyMaterial(0.5, 0.05, 0.3), false},
        {"glossy F0 0.02 α0.9 ρd 1", GlossyMaterial(0.02, 0.9, 1.0)},
    };
}

// A normal that is not an axis, so the shading frame is exercised.
const glm::dvec3 kNormal = glm::normalize(glm::dvec3(0.3, -0.4, 0.87));

glm::dvec3 dir_at(const ShadingFrame& fr, double mu, double phi) {
    const double s = std::sqrt(std::max(0.0, 1.0 - mu * mu));
    return fr.to_world({s * std::cos(phi), s * std::sin(phi), mu});
}

// ∫ f(ωi, ωo) cos θo dωo by the midpoint rule in (cos θo, φo), 400 × 400.
double albedo_by_quadrature(const Material& m, const glm::dvec3& wi) {
    const ShadingFrame fr(kNormal);
    const int nm = 400, np = 400;
    double s = 0.0;
    for (int i = 0; i < nm; ++i) {
        const double mu = (i + 0.5) / nm;
        for (int j = 0; j < np; ++j)
            s += brdf(m, wi, dir_at(fr, mu, 2 * kPi * (j + 0.5) / np), kNormal) * mu;
    }
    return s * (1.0 / nm) * (2 * kPi / np);
}

TEST(Brdf, IsReciprocalAndNonNegative) {
    const ShadingFrame fr(kNormal);
    for (const Case& c : cases()) {
        Rng r(21, 0, RngStream::kScatter, 0);
        for (int k = 0; k < 20000; ++k) {
            const glm::dvec3 a = dir_at(fr, r.uniform_open0(), 2 * kPi * r.uniform());
            const glm::dvec3 b = dir_at(fr, r.uniform_open0(), 2 * kPi * r.uniform());
            const double fab = brdf(c.m, a, b, kNormal), fba = brdf(c.m, b, a, kNormal);
            ASSERT_GE(fab, 0.0) << c.name;
            ASSERT_NEAR(fab, fba, 1e-12 * (1.0 + fab)) << c.name;
        }
        // Below the surface: nothing.
        const glm::dvec3 up = dir_at(fr, 0.6, 0.3), down = -dir_at(fr, 0.5, 1.0);
        EXPECT_EQ(brdf(c.m, up, down, kNormal), 0.0) << c.name;
        EXPECT_EQ(brdf(c.m, down, up, kNormal), 0.0) << c.name;
    }
}

TEST(Brdf, SampleCarriesItsOwnPdfAndWeight) {
    const ShadingFrame fr(kNormal);
    for (const Case& c : cases())
        for (double mu_i : {0.03, 0.3, 0.7, 1.0}) {
            const glm::dvec3 wi = dir_at(fr, mu_i, 0.4);
            Rng r(22, 0, RngStream::kScatter, uint64_t(mu_i * 1000));
            for (int k = 0; k < 20000; ++k) {
                const BrdfSample s = sample_brdf(c.m, wi, kNormal, r.uniform(), r.uniform());
                if (s.weight == 0.0) continue;  // lost below the surface
                ASSERT_NEAR(glm::length(s.wo), 1.0, 1e-12) << c.name;
                const double cos_o = glm::dot(s.wo, kNormal);
                ASSERT_GT(cos_o, 0.0) << c.name;
                const double p = brdf_pdf(c.m, wi, s.wo, kNormal);
                ASSERT_NEAR(s.pdf, p, 1e-9 * p) << c.name << " μi " << mu_i;
                const double w = brdf(c.m, wi, s.wo, kNormal) * cos_o / p;
                ASSERT_NEAR(s.weight, w, 1e-9 * w) << c.name << " μi " << mu_i;
            }
        }
}

// Critical value of χ² with `dof` degrees of freedom at upper-tail probability 1e-4
// (Wilson–Hilferty; within 1 % for dof ≥ 10).
double chi2_critical_1e4(int dof) {
    const double z = 3.7190165, v = 2.0 / (9.0 * dof);
    return dof * std::pow(1.0 - v + z * std::sqrt(v), 3);
}

TEST(Brdf, SampledDirectionsFollowThePdf) {
    // Cells: 16 in cos θo × 24 in φo (relative to the frame); their probabilities integrate
    // pdf() on a 12 × 12 midpoint grid per cell; directions lost below the surface form one more
    // cell with the remaining probability. Cells expecting fewer than 20 are pooled. The peaked
    // glossy case (α 0.05) is left out: a cell grid cannot integrate its pdf.
    const ShadingFrame fr(kNormal);
    constexpr int kMu = 16, kPhi = 24, kSub = 12, kN = 400000;
    for (const Case& c : cases()) {
        if (!c.smooth) continue;
        for (double mu_i : {0.15, 0.6, 0.95}) {
            const glm::dvec3 wi = dir_at(fr, mu_i, 0.0);
            std::vector<double> expected(kMu * kPhi + 1, 0.0);
            double inside = 0.0;
            for (int a = 0; a < kMu; ++a)
                for (int b = 0; b < kPhi; ++b) {
                    double p = 0.0;
                    for (int i = 0; i < kSub; ++i)
                        for (int j = 0; j < kSub; ++j) {
                            const double mu = (a + (i + 0.5) / kSub) / kMu;
                            const double phi = 2 * kPi * (b + (j + 0.5) / kSub) / kPhi;
                            p += brdf_pdf(c.m, wi, dir_at(fr, mu, phi), kNormal);
                        }
                    p *= (1.0 / kMu) * (2 * kPi / kPhi) / (kSub * kSub);
                    expected[size_t(a * kPhi + b)] = p * kN;
                    inside += p;
                }
            expected.back() = std::max(0.0, 1.0 - inside) * kN;
            std::vector<double> seen(expected.size(), 0.0);
            Rng r(23, 0, RngStream::kScatter, uint64_t(mu_i * 100));
            for (int k = 0; k < kN; ++k) {
                const BrdfSample s = sample_brdf(c.m, wi, kNormal, r.uniform(), r.uniform());
                if (s.weight == 0.0) {
                    seen.back() += 1;
                    continue;
                }
                const glm::dvec3 l = fr.to_local(s.wo);
                double phi = std::atan2(l.y, l.x);
                if (phi < 0) phi += 2 * kPi;
                const int a = std::min(kMu - 1, int(l.z * kMu)),
                          b = std::min(kPhi - 1, int(phi / (2 * kPi) * kPhi));
                seen[size_t(a * kPhi + b)] += 1;
            }
            double chi2 = 0.0, pool_e = 0.0, pool_s = 0.0;
            int cells = 0;
            for (size_t i = 0; i < expected.size(); ++i) {
                if (expected[i] < 20.0) {
                    pool_e += expected[i], pool_s += seen[i];
                    continue;
                }
                chi2 += (seen[i] - expected[i]) * (seen[i] - expected[i]) / expected[i];
                ++cells;
            }
            if (pool_e >= 20.0) {
                chi2 += (pool_s - pool_e) * (pool_s - pool_e) / pool_e;
                ++cells;
            } else {
                EXPECT_LT(pool_s, 20.0 + kSigmas * std::sqrt(20.0)) << c.name;
            }
            EXPECT_LT(chi2, chi2_critical_1e4(cells - 1))
                << c.name << " μi " << mu_i << ", " << cells << " cells";
        }
    }
}

TEST(Brdf, AlbedoIsTheIntegralOfFCosine) {
    // Quadrature error: the cell grid's midpoint rule on a smooth integrand, ≲ 1e-4 here, plus
    // the tables' linear interpolation between 129 cosines (AlbedoTableMatchesFineQuadrature).
    const ShadingFrame fr(kNormal);
    for (const Case& c : cases()) {
        if (!c.smooth) continue;
        for (double mu_i : {0.05, 0.25, 0.5, 0.8, 1.0}) {
            const glm::dvec3 wi = dir_at(fr, mu_i, 1.1);
            const double a = albedo(c.m, wi, kNormal);
            EXPECT_LE(a, 1.0 + 1e-12) << c.name;
            EXPECT_NEAR(albedo_by_quadrature(c.m, wi), a, 5e-4) << c.name << " μi " << mu_i;
        }
    }
}

TEST(Brdf, MeanSampleWeightIsTheAlbedo) {
    const ShadingFrame fr(kNormal);
    constexpr int kN = 200000;
    for (const Case& c : cases())
        for (double mu_i : {0.05, 0.25, 0.5, 0.8, 1.0}) {
            const glm::dvec3 wi = dir_at(fr, mu_i, 2.0);
            Rng r(24, 0, RngStream::kScatter, uint64_t(mu_i * 100));
            double s = 0.0, s2 = 0.0;
            for (int k = 0; k < kN; ++k) {
                const double w = sample_brdf(c.m, wi, kNormal, r.uniform(), r.uniform()).weight;
                s += w, s2 += w * w;
            }
            const double mean = s / kN, se = std::sqrt(std::max(0.0, s2 / kN - mean * mean) / kN);
            // Plus the tables' interpolation error (≤ 5e-4, AlbedoTableMatchesFineQuadrature).
            EXPECT_NEAR(mean, albedo(c.m, wi, kNormal), kSigmas * se + 5e-4)
                << c.name << " μi " << mu_i;
        }
}

TEST(Brdf, WhiteFurnaceReflectsEverythingAtEveryIncidence) {
    // Albedo parameters at 1: the models' albedo is 1 for every incidence, by construction of
    // the multiple-scattering lobes; MeanSampleWeightIsTheAlbedo checks it against sampling.
    const ShadingFrame fr(kNormal);
    const std::vector<Material> white = {
        LambertianMaterial{1.0},         OrenNayarMaterial(1.0, 0.7),
        GlossyMaterial(1.0, 0.25, 0.0),  GlossyMaterial(0.3, 0.45, 1.0),
        GlossyMaterial(1.0, 0.002, 0.5), SpecularMaterial{1.0, 0.0}};
    for (size_t k = 0; k < white.size(); ++k)
        for (double mu = 0.01; mu <= 1.0; mu += 0.07)
            EXPECT_NEAR(albedo(white[k], dir_at(fr, mu, 0.0), kNormal), 1.0, 1e-12)
                << "model " << k << " μ " << mu;
    // And by sampling: mean weight 1 within k·σ plus the table error.
    Rng r(25, 0, RngStream::kScatter, 0);
    for (size_t k = 0; k < white.size(); ++k)
        for (double mu : {0.1, 0.5, 0.9}) {
            const glm::dvec3 wi = dir_at(fr, mu, 0.7);
            double s = 0.0, s2 = 0.0;
            constexpr int kN = 100000;
            for (int i = 0; i < kN; ++i) {
                const double w =
                    sample_brdf(white[k], wi, kNormal, r.uniform(), r.uniform()).weight;
                s += w, s2 += w * w;
            }
            const double mean = s / kN, se = std::sqrt(std::max(0.0, s2 / kN - mean * mean) / kN);
            EXPECT_NEAR(mean, 1.0, kSigmas * se + 5e-4) << "model " << k << " μ " << mu;
        }
}

TEST(Brdf, AlbedoTableMatchesFineQuadrature) {
    // The GGX single-scattering albedo (F = 1) the multiple-scattering lobe is built on, between
    // the table's nodes, against ∫ f_ss cos θo dωo by the midpoint rule in cos θo and, over half
    // the azimuths (f_ss is even in φo), in t with φo = π (1 − t³): dense toward the forward
    // direction φo = π, where the lobe narrows in azimuth at grazing incidence. 4000 × 500:
    // converged to < 1e-6 (8000 × 1000 agrees).
    for (double alpha : {0.08, 0.4, 1.0}) {
        const GlossyMaterial g(1.0, alpha, 0.0);
        const glm::dvec3 n(0, 0, 1);
        for (double mu : {0.0123, 0.0577, 0.2011, 0.5039, 0.9961}) {
            const glm::dvec3 wi(std::sqrt(1 - mu * mu), 0.0, mu);
            auto half_sphere = [&](auto&& integrand, int nm, int np) {
                double sum = 0.0;
                for (int i = 0; i < nm; ++i) {
                    const double mo = (i + 0.5) / nm, so = std::sqrt(1 - mo * mo);
                    for (int j = 0; j < np; ++j) {
                        const double t = (j + 0.5) / np, phi = kPi * (1.0 - t * t * t);
                        sum += integrand(glm::dvec3(so * std::cos(phi), so * std::sin(phi), mo)) *
                               mo * 3.0 * t * t;
                    }
                }
                return sum * (1.0 / nm) * (2 * kPi / np);
            };
            const double e_ref = half_sphere(
                [&](const glm::dvec3& wo) { return g.single_scatter(wi, wo, 1.0); }, 4000, 500);
            // The specular layer's albedo is 1 here (F0 = 1: its ms lobe tops E up exactly).
            EXPECT_NEAR(g.specular_albedo(mu), 1.0, 1e-12);
            EXPECT_LE(e_ref, 1.0 + 1e-9);
            // The ms lobe's albedo, ∫ f_ms cos θo dωo (smooth: 400 × 200), is 1 − E_table(μ): the
            // table holds E to 2.4e-4 (measured; the edge-refined grid of brdf.cpp at 64 × 64).
            const double ms = half_sphere(
                [&](const glm::dvec3& wo) {
                    return g.f(wi, wo, n) - g.single_scatter(wi, wo, 1.0);
                },
                400, 200);
            EXPECT_NEAR(1.0 - ms, e_ref, 3e-4) << "α " << alpha << " μ " << mu;
        }
    }
}

TEST(Ggx, DistributionIsNormalisedAndVisibleNormalsProjectToTheViewCosine) {
    // ∫ D(h) cos θh dωh = 1 and ∫ G1(ω) max(0, ω·h) D(h) dωh = cos θ (Heitz 2014, eqs. 4 and 2),
    // by a midpoint rule in (cos θh, φh), 20000 × 200: D's peak at cos θh = 1 is ~α²/2 wide in
    // cos θh, so ≥ 200 cells across it for these widths (error ≲ 1e-6).
    for (double alpha : {0.15, 0.5, 0.9}) {
        const GlossyMaterial g(0.04, alpha, 0.0);
        const glm::dvec3 w = glm::normalize(glm::dvec3(0.6, 0.2, 0.5));
        const double g1 = 1.0 / (1.0 + g.smith_lambda(w));
        const int nm = 20000, np = 200;
        double norm = 0.0, proj = 0.0;
        for (int i = 0; i < nm; ++i) {
            const double mu = (i + 0.5) / nm, s = std::sqrt(1 - mu * mu);
            for (int j = 0; j < np; ++j) {
                const double phi = 2 * kPi * (j + 0.5) / np;
                const glm::dvec3 h(s * std::cos(phi), s * std::sin(phi), mu);
                const double d = g.ggx_d(h);
                norm += d * mu;
                proj += g1 * std::max(0.0, glm::dot(w, h)) * d;
            }
        }
        const double cell = (1.0 / nm) * (2 * kPi / np);
        EXPECT_NEAR(norm * cell, 1.0, 1e-5) << "α " << alpha;
        EXPECT_NEAR(proj * cell, w.z, 1e-5) << "α " << alpha;
    }
}

TEST(OrenNayar, ZeroRoughnessIsLambertianAndRoughnessBackscatters) {
    const ShadingFrame fr(kNormal);
    const OrenNayarMaterial smooth(0.6, 0.0), rough(0.6, 1.0);
    Rng r(26, 0, RngStream::kScatter, 0);
    for (int k = 0; k < 1000; ++k) {
        const glm::dvec3 a = dir_at(fr, r.uniform_open0(), 2 * kPi * r.uniform());
        const glm::dvec3 b = dir_at(fr, r.uniform_open0(), 2 * kPi * r.uniform());
        ASSERT_NEAR(smooth.f(a, b, kNormal), 0.6 / kPi, 1e-12);
    }
    // Monostatic at 60°: Fujii's lobe is A (1 + σ sin²θ / cos θ) = A (1 + 1.5 σ), well above
    // the Lambertian's 1/π (with the multiple-scattering lobe, which adds more).
    const glm::dvec3 w60 = dir_at(fr, 0.5, 0.2), w0 = kNormal;
    const double a = 1.0 / (kPi * (1.0 + (0.5 - 2.0 / (3.0 * kPi))));
    EXPECT_NEAR(rough.single_scatter(0.5, 0.5, 1.0), a * 2.5, 1e-12);
    EXPECT_GT(rough.f(w60, w60, kNormal), 1.4 * 0.6 / kPi);
    EXPECT_GT(rough.f(w60, w60, kNormal), rough.f(w0, w0, kNormal));
}

TEST(Specular, ReflectsAboutTheNormalWithFresnelReflectance) {
    const ShadingFrame fr(kNormal);
    const SpecularMaterial water{0.0, 1.33}, mirror{0.9, 0.0};
    for (double mu : {0.05, 0.4, 1.0}) {
        const glm::dvec3 wi = dir_at(fr, mu, 0.9);
        const BrdfSample s = water.sample(wi, kNormal, 0.3, 0.8);
        EXPECT_TRUE(s.delta);
        EXPECT_NEAR(glm::dot(s.wo, kNormal), mu, 1e-12);
        EXPECT_NEAR(glm::length(s.wo + wi - 2.0 * mu * kNormal), 0.0, 1e-12);
        EXPECT_NEAR(s.weight, fresnel_dielectric(mu, 1.33), 1e-14);
        EXPECT_DOUBLE_EQ(mirror.sample(wi, kNormal, 0.1, 0.2).weight, 0.9);
        EXPECT_EQ(water.f(wi, s.wo, kNormal), 0.0);  // a delta: no value in any direction
    }
    EXPECT_TRUE(is_delta(Material{water}));
    // Normal incidence ((η − 1)/(η + 1))², Brewster's angle tan θ = η (p wave vanishes:
    // R = r_s²/2), grazing → 1.
    EXPECT_NEAR(fresnel_dielectric(1.0, 1.33), std::pow(0.33 / 2.33, 2), 1e-15);
    const double tb = std::atan(1.5), ci = std::cos(tb), ct = std::cos(kPi / 2 - tb);
    const double rs = (ci - 1.5 * ct) / (ci + 1.5 * ct);
    EXPECT_NEAR(fresnel_dielectric(ci, 1.5), 0.5 * rs * rs, 1e-15);
    EXPECT_NEAR(fresnel_dielectric(1e-9, 1.33), 1.0, 1e-8);
}

}  // namespace
}  // namespace photongate::sim
