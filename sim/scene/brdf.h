// Surface reflection models (BRDFs) at the source wavelength. Each gives its value f_r (1/sr),
// the solid-angle density of its own importance sampling, a sample with its throughput weight
// f·cos θo / pdf, and its directional-hemispherical reflectance (albedo). All are reciprocal
// (f(ωi, ωo) = f(ωo, ωi)) and energy-conserving (albedo ≤ 1 for every ωi); with their albedo
// parameters at 1 they reflect everything (the white furnace).
//
// Conventions: directions are unit vectors in the world frame pointing away from the surface;
// `n` is the unit normal on the side the light arrives from (the tracer orients it so). A
// direction on the far side of n gets f = 0 (no transmission: media and leaves are volumes of
// their own, DESIGN §3).
//
// Models:
//  - Lambertian: f = ρ/π.
//  - Rough diffuse (Oren–Nayar family): the "improved" Oren–Nayar of Fujii (2013, "A tiny
//    improvement of Oren–Nayar reflectance model") for single scattering, plus the
//    multiple-scattering lobe that makes it energy-preserving, the construction of Kulla & Conty
//    (2017, "Revisiting physically based shading at Imageworks") that the EON model (Portsmouth,
//    Kutz & Hill 2025, JCGT 14(1)) applies to Fujii's lobe:
//      f = ρ · [f₁(ωi, ωo) + (1 − E₁(μi))(1 − E₁(μo)) / (π (1 − Ē₁))],
//      f₁ = (1 + σ s/t) / (π (1 + (1/2 − 2/(3π)) σ)),  s = ωi·ωo − μi μo,  t = max(μi, μo) if s > 0
//      else 1,
//    E₁(μ) the albedo of f₁ and Ē₁ = 2∫E₁ μ dμ (tabulated at construction). The albedo is ρ at
//    every incidence; σ ∈ [0, 1] shapes the lobe (σ = 0 is Lambertian; larger σ backscatters:
//    a monostatic lidar sees a rough surface brighter at oblique incidence).
//  - Glossy (GGX microfacet over a diffuse base): Trowbridge–Reitz (GGX) normal distribution of
//    width α, height-correlated Smith masking-shadowing, Schlick's Fresnel with normal-incidence
//    reflectance F₀ (Walter et al. 2007; Heitz 2014), its multiple-scattering compensation
//    (Kulla & Conty 2017: F_ms (1 − E(μi))(1 − E(μo)) / (π (1 − Ē)), F_ms = F̄² Ē / (1 − F̄(1 − Ē)),
//    F̄ = F₀ + (1 − F₀)/21), and a diffuse base of reflectance ρ_d that takes what the specular
//    layer leaves, reciprocally: ρ_d (1 − E_s(μi))(1 − E_s(μo)) / (π (1 − Ē_s)), E_s the
//    specular layer's albedo. Albedo = E_s(μi) + ρ_d (1 − E_s(μi)). Sampled by the visible
//    normals (Heitz 2018, "Sampling the GGX distribution of visible normals") and the cosine,
//    mixed in proportion to the two lobes' albedos (one-sample balance heuristic).
//  - Specular (perfect mirror, e.g. calm water): a delta lobe along the mirror direction, with
//    constant reflectance or the unpolarised Fresnel reflectance of a dielectric of index η.
//    f and pdf are 0 for every direction (a delta); sample() returns the mirror direction.
//    Light that would be transmitted is absorbed (no water column yet).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <memory>

#include "sim/core/units.h"

namespace photongate::sim {

// A sampled outgoing direction. weight = f·cos θo / pdf (the photon's throughput factor; the
// reflectance for a delta lobe); 0 when the sample is lost (below the surface).
struct BrdfSample {
    glm::dvec3 wo{0.0};
    double weight = 0.0;
    double pdf = 0.0;  // solid-angle density; 0 for a delta lobe
    bool delta = false;
};

// Orthonormal basis about a unit normal (Duff et al. 2017, "Building an orthonormal basis,
// revisited"), with local z = n.
struct ShadingFrame {
    glm::dvec3 t, b, n;
    explicit ShadingFrame(const glm::dvec3& normal) : n(normal) {
        const double s = std::copysign(1.0, n.z);
        const double a = -1.0 / (s + n.z), c = n.x * n.y * a;
        t = glm::dvec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
        b = glm::dvec3(c, s + n.y * n.y * a, -n.y);
    }
    glm::dvec3 to_local(const glm::dvec3& v) const {
        return {glm::dot(v, t), glm::dot(v, b), glm::dot(v, n)};
    }
    glm::dvec3 to_world(const glm::dvec3& v) const { return v.x * t + v.y * b + v.z * n; }
};

// Cosine-weighted direction about local z from two uniforms (Malley's method), pdf cos θ / π.
glm::dvec3 sample_cosine_local(double u1, double u2);

// A directional albedo E(μ) on [0, 1], tabulated at kNodes cosines μ_k = (k/(kNodes − 1))²
// (dense toward grazing, where albedos change fastest) and linear in μ between them; `average`
// is Ē = 2∫E(μ) μ dμ of that piecewise-linear function, exactly, so a lobe built as
// (1 − E(μi))(1 − E(μo)) / (π (1 − Ē)) has albedo 1 − E(μi) exactly.
class AlbedoTable {
  public:
    static constexpr int kNodes = 129;
    static constexpr double kGrazingCos = 1e-6;  // where the node at μ = 0 is evaluated
    AlbedoTable() = default;
    // f(μ) evaluated at each node, in parallel.
    static AlbedoTable tabulate(const std::function<double(double)>& f);
    static double node(int k) {
        const double x = double(k) / (kNodes - 1);
        return x * x;
    }
    double operator()(double mu) const {
        mu = std::clamp(mu, 0.0, 1.0);
        const int k = std::min(int(std::sqrt(mu) * (kNodes - 1)), kNodes - 2);
        const double a = (mu - node(k)) / (node(k + 1) - node(k));
        return (1 - a) * v_[size_t(k)] + a * v_[size_t(k) + 1];
    }
    double average() const { return average_; }

  private:
    std::array<double, kNodes> v_{};
    double average_ = 0.0;
    void finish();
};

// Ideal diffuse reflector: f_r = ρ/π, albedo ρ.
struct LambertianMaterial {
    double reflectance = 0.0;
    static constexpr bool kDelta = false;

    double f(const glm::dvec3& wi, const glm::dvec3& wo, const glm::dvec3& n) const {
        return glm::dot(wi, n) > 0.0 && glm::dot(wo, n) > 0.0 ? reflectance / kPi : 0.0;
    }
    double pdf(const glm::dvec3&, const glm::dvec3& wo, const glm::dvec3& n) const {
        return std::max(0.0, glm::dot(wo, n)) / kPi;
    }
    double albedo(const glm::dvec3&, const glm::dvec3&) const { return reflectance; }
    // Cosine-weighted hemisphere about n from two uniforms; f·cos/pdf = ρ for every sample.
    glm::dvec3 sample_direction(const glm::dvec3& n, double u1, double u2) const;
    BrdfSample sample(const glm::dvec3&, const glm::dvec3& n, double u1, double u2) const {
        const glm::dvec3 wo = sample_direction(n, u1, u2);
        return {wo, reflectance, std::max(0.0, glm::dot(wo, n)) / kPi, false};
    }
};

// Energy-preserving rough diffuse (Fujii's Oren–Nayar with its multiple-scattering lobe).
class OrenNayarMaterial {
  public:
    static constexpr bool kDelta = false;
    OrenNayarMaterial(double reflectance, double roughness);
    double reflectance() const { return rho_; }
    double roughness() const { return sigma_; }

    double f(const glm::dvec3& wi, const glm::dvec3& wo, const glm::dvec3& n) const;
    double pdf(const glm::dvec3&, const glm::dvec3& wo, const glm::dvec3& n) const {
        return std::max(0.0, glm::dot(wo, n)) / kPi;
    }
    double albedo(const glm::dvec3&, const glm::dvec3&) const { return rho_; }
    BrdfSample sample(const glm::dvec3& wi, const glm::dvec3& n, double u1, double u2) const;
    // Fujii's single-scattering lobe alone, for ρ = 1 (local cosines and ωi·ωo).
    double single_scatter(double mu_i, double mu_o, double cos_io) const;

  private:
    double rho_ = 0.0, sigma_ = 0.0, a_ = 0.0;
    std::shared_ptr<const AlbedoTable> e1_;  // albedo of the single-scattering lobe (ρ = 1)
};

// GGX microfacet specular layer over a diffuse base.
class GlossyMaterial {
  public:
    static constexpr bool kDelta = false;
    GlossyMaterial(double specular_reflectance, double roughness, double diffuse_reflectance);
    double specular_reflectance() const { return f0_; }
    double roughness() const { return alpha_; }
    double diffuse_reflectance() const { return rho_d_; }

    double f(const glm::dvec3& wi, const glm::dvec3& wo, const glm::dvec3& n) const;
    double pdf(const glm::dvec3& wi, const glm::dvec3& wo, const glm::dvec3& n) const;
    double albedo(const glm::dvec3& wi, const glm::dvec3& n) const;
    BrdfSample sample(const glm::dvec3& wi, const glm::dvec3& n, double u1, double u2) const;

    // The model's parts, in the local frame (z = normal), exposed for the tests.
    double ggx_d(const glm::dvec3& h) const;         // normal distribution D(h), 1/sr
    double smith_lambda(const glm::dvec3& w) const;  // Λ(w)
    double single_scatter(const glm::dvec3& wi, const glm::dvec3& wo, double f0) const;
    // A visible normal for wi (local, wi.z > 0) from two uniforms.
    glm::dvec3 sample_visible_normal(const glm::dvec3& wi, double u1, double u2) const;
    double specular_albedo(double mu) const;  // E_s(μ), the specular layer with its ms lobe

  private:
    struct Tables {
        AlbedoTable e;    // single scattering, F = 1
        AlbedoTable e_f;  // single scattering with Fresnel
        AlbedoTable e_s;  // the whole specular layer (single + multiple scattering)
    };
    double f0_ = 0.0, alpha_ = 0.0, rho_d_ = 0.0;
    double f_ms_ = 0.0;  // F_ms, the multiple-scattering lobe's Fresnel factor
    std::shared_ptr<const Tables> tables_;
    double f_local(const glm::dvec3& wi, const glm::dvec3& wo) const;
    double specular_probability(double mu_i) const;
};

// Perfect mirror: constant reflectance, or Fresnel of a dielectric of index `ior` (> 1).
struct SpecularMaterial {
    double reflectance = 1.0;  // used when ior == 0
    double ior = 0.0;
    static constexpr bool kDelta = true;

    double f(const glm::dvec3&, const glm::dvec3&, const glm::dvec3&) const { return 0.0; }
    double pdf(const glm::dvec3&, const glm::dvec3&, const glm::dvec3&) const { return 0.0; }
    double albedo(const glm::dvec3& wi, const glm::dvec3& n) const {
        return reflectance_at(glm::dot(wi, n));
    }
    double reflectance_at(double cos_i) const;
    BrdfSample sample(const glm::dvec3& wi, const glm::dvec3& n, double, double) const {
        const double c = glm::dot(wi, n);
        return {2.0 * c * n - wi, reflectance_at(c), 0.0, true};
    }
};

// Unpolarised Fresnel reflectance of a dielectric interface (from the side of index 1 into η > 1).
double fresnel_dielectric(double cos_i, double eta);

}  // namespace photongate::sim
