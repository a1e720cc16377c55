#include "sim/scene/brdf.h"

#include <oneapi/tbb/parallel_for.h>

#include <algorithm>

namespace photongate::sim {

namespace {

// The mean of g(u1, u2) over the unit square, g being a sampling routine's throughput weight and
// valid(u1, u2) whether the sample stays above the surface (g = 0 beyond). g is smooth where
// valid, but the edge of the valid region crosses the grid, where a plain midpoint rule errs by
// O(1/m) (3e-3 for GGX α = 0.08 at m = 96); cells whose corners disagree are subdivided s × s,
// which brings the error to ~3e-5 at m = 64, s = 16 (against a 1-D integral, docs/physics.md).
template <class G, class V>
double grid_mean_with_edge(int m, int sub, G&& g, V&& valid) {
    std::vector<uint8_t> corner(size_t(m + 1) * (m + 1));
    for (int i = 0; i <= m; ++i)
        for (int j = 0; j <= m; ++j)
            corner[size_t(i) * (m + 1) + j] =
                valid(std::clamp(double(i) / m, 1e-12, 1.0 - 1e-12), double(j) / m);
    double sum = 0.0;
    for (int i = 0; i < m; ++i)
        for (int j = 0; j < m; ++j) {
            const size_t c = size_t(i) * (m + 1) + j;
            const int n_valid = corner[c] + corner[c + 1] + corner[c + m + 1] + corner[c + m + 2];
            if (n_valid == 0) continue;
            if (n_valid == 4) {
                sum += g((i + 0.5) / m, (j + 0.5) / m);
                continue;
            }
            double cell = 0.0;
            for (int a = 0; a < sub; ++a)
                for (int b = 0; b < sub; ++b)
                    cell += g((i + (a + 0.5) / sub) / m, (j + (b + 0.5) / sub) / m);
            sum += cell / (double(sub) * sub);
        }
    return sum / (double(m) * m);
}

// A local direction with cosine mu in the xz plane.
glm::dvec3 local_dir(double mu) {
    return {std::sqrt(std::max(0.0, 1.0 - mu * mu)), 0.0, mu};
}

}  // namespace

glm::dvec3 sample_cosine_local(double u1, double u2) {
    const double r = std::sqrt(u1), phi = 2.0 * kPi * u2;
    return {r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.0, 1.0 - u1))};
}

AlbedoTable AlbedoTable::tabulate(const std::function<double(double)>& f) {
    AlbedoTable t;
    tbb::parallel_for(0, kNodes,
                      [&](int k) { t.v_[size_t(k)] = f(k == 0 ? kGrazingCos : node(k)); });
    t.finish();
    return t;
}

void AlbedoTable::finish() {
    // Ē = 2 ∫ E(μ) μ dμ with E linear on [a, b]: ∫ (E_a (b − μ) + E_b (μ − a))/h · μ dμ
    // = h (E_a (2a + b) + E_b (a + 2b)) / 6.
    double s = 0.0;
    for (int k = 0; k + 1 < kNodes; ++k) {
        const double a = node(k), b = node(k + 1), h = b - a;
        s += h * (v_[size_t(k)] * (2 * a + b) + v_[size_t(k) + 1] * (a + 2 * b)) / 6.0;
    }
    average_ = 2.0 * s;
}

glm::dvec3 LambertianMaterial::sample_direction(const glm::dvec3& n, double u1, double u2) const {
    return ShadingFrame(n).to_world(sample_cosine_local(u1, u2));
}

// ---------------------------------------------------------------------------------------------
// Oren–Nayar (Fujii) with its multiple-scattering lobe.

OrenNayarMaterial::OrenNayarMaterial(double reflectance, double roughness)
    : rho_(reflectance),
      sigma_(roughness),
      a_(1.0 / (kPi * (1.0 + (0.5 - 2.0 / (3.0 * kPi)) * roughness))) {
    // E₁(μ) = ∫ f₁ cos θo dωo by the midpoint rule in (cos θo, φo) over half the azimuths (f₁ is
    // even in φo): the kink of t = max(μi, μo) makes a grid of cosine-sampled directions converge
    // slowly near grazing, a grid in cos θo does not (error ~1e-6 at 256 × 128). Fujii's lobe
    // reaches E₁ = 1 at grazing; E₁ is clamped to 1 so the multiple-scattering lobe stays ≥ 0.
    e1_ = std::make_shared<const AlbedoTable>(AlbedoTable::tabulate([this](double mu) {
        constexpr int kMu = 256, kPhi = 128;
        const double si = std::sqrt(std::max(0.0, 1.0 - mu * mu));
        double sum = 0.0;
        for (int i = 0; i < kMu; ++i) {
            const double mo = (i + 0.5) / kMu, so = std::sqrt(1.0 - mo * mo);
            for (int j = 0; j < kPhi; ++j) {
                const double phi = kPi * (j + 0.5) / kPhi;
                sum += single_scatter(mu, mo, si * so * std::cos(phi) + mu * mo) * mo;
            }
        }
        return std::min(1.0, sum * (1.0 / kMu) * (2.0 * kPi / kPhi));
    }));
}

double OrenNayarMaterial::single_scatter(double mu_i, double mu_o, double cos_io) const {
    const double s = cos_io - mu_i * mu_o;
    const double t = s > 0.0 ? std::max(mu_i, mu_o) : 1.0;
    return a_ * (1.0 + sigma_ * s / t);
}

double OrenNayarMaterial::f(const glm::dvec3& wi, const glm::dvec3& wo, const glm::dvec3& n) const {
    const double mu_i = glm::dot(wi, n), mu_o = glm::dot(wo, n);
    if (!(mu_i > 0.0) || !(mu_o > 0.0)) return 0.0;
    const AlbedoTable& e = *e1_;
    const double one_minus_avg = 1.0 - e.average();
    const double ms =
        one_minus_avg > 1e-12 ? (1.0 - e(mu_i)) * (1.0 - e(mu_o)) / (kPi * one_minus_avg) : 0.0;
    return rho_ * (single_scatter(mu_i, mu_o, glm::dot(wi, wo)) + ms);
}

BrdfSample OrenNayarMaterial::sample(const glm::dvec3& wi, const glm::dvec3& n, double u1,
                                     double u2) const {
    const glm::dvec3 wo = ShadingFrame(n).to_world(sample_cosine_local(u1, u2));
    const double p = std::max(0.0, glm::dot(wo, n)) / kPi;
    if (!(p > 0.0)) return {};
    return {wo, f(wi, wo, n) * glm::dot(wo, n) / p, p, false};
}

// ---------------------------------------------------------------------------------------------
// GGX over a diffuse base.

namespace {

double schlick(double f0, double c) {
    const double m = 1.0 - std::clamp(c, 0.0, 1.0), m2 = m * m;
    return f0 + (1.0 - f0) * m2 * m2 * m;
}

}  // namespace

double GlossyMaterial::ggx_d(const glm::dvec3& h) const {
    if (!(h.z > 0.0)) return 0.0;
    const double a2 = alpha_ * alpha_;
    const double c2 = h.z * h.z;
    const double k = c2 * (a2 - 1.0) + 1.0;
    return a2 / (kPi * k * k);
}

double GlossyMaterial::smith_lambda(const glm::dvec3& w) const {
    const double c2 = w.z * w.z;
    if (!(c2 > 0.0)) return 1e300;
    const double tan2 = std::max(0.0, 1.0 - c2) / c2;
    return 0.5 * (std::sqrt(1.0 + alpha_ * alpha_ * tan2) - 1.0);
}

double GlossyMaterial::single_scatter(const glm::dvec3& wi, const glm::dvec3& wo, double f0) const {
    if (!(wi.z > 0.0) || !(wo.z > 0.0)) return 0.0;
    glm::dvec3 h = wi + wo;
    const double len = glm::length(h);
    if (!(len > 0.0)) return 0.0;
    h /= len;
    const double g2 = 1.0 / (1.0 + smith_lambda(wi) + smith_lambda(wo));
    return schlick(f0, glm::dot(wi, h)) * ggx_d(h) * g2 / (4.0 * wi.z * wo.z);
}

glm::dvec3 GlossyMaterial::sample_visible_normal(const glm::dvec3& wi, double u1, double u2) const {
    // Heitz 2018: stretch, sample the projected hemisphere, unstretch.
    const glm::dvec3 vh = glm::normalize(glm::dvec3(alpha_ * wi.x, alpha_ * wi.y, wi.z));
    const double lensq = vh.x * vh.x + vh.y * vh.y;
    const glm::dvec3 t1 =
        lensq > 0.0 ? glm::dvec3(-vh.y, vh.x, 0.0) / std::sqrt(lensq) : glm::dvec3(1, 0, 0);
    const glm::dvec3 t2 = glm::cross(vh, t1);
    const double r = std::sqrt(u1), phi = 2.0 * kPi * u2;
    const double p1 = r * std::cos(phi);
    double p2 = r * std::sin(phi);
    const double s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * std::sqrt(std::max(0.0, 1.0 - p1 * p1)) + s * p2;
    const glm::dvec3 nh =
        p1 * t1 + p2 * t2 + std::sqrt(std::max(0.0, 1.0 - p1 * p1 - p2 * p2)) * vh;
    return glm::normalize(glm::dvec3(alpha_ * nh.x, alpha_ * nh.y, std::max(1e-300, nh.z)));
}

GlossyMaterial::GlossyMaterial(double specular_reflectance, double roughness,
                               double diffuse_reflectance)
    : f0_(specular_reflectance), alpha_(roughness), rho_d_(diffuse_reflectance) {
    // Single-scattering albedo by visible-normal sampling: weight F·G2/G1(ωi).
    auto ss_albedo = [this](double f0) {
        return [this, f0](double mu) {
            const glm::dvec3 wi = local_dir(mu);
            const double lambda_i = smith_lambda(wi);
            auto reflect = [&](double u1, double u2) {
                const glm::dvec3 h = sample_visible_normal(wi, u1, u2);
                return std::pair{glm::dot(wi, h), 2.0 * glm::dot(wi, h) * h - wi};
            };
            return grid_mean_with_edge(
                64, 16,
                [&](double u1, double u2) {
                    const auto [c, wo] = reflect(u1, u2);
                    if (!(wo.z > 0.0)) return 0.0;
                    return schlick(f0, c) * (1.0 + lambda_i) / (1.0 + lambda_i + smith_lambda(wo));
                },
                [&](double u1, double u2) { return reflect(u1, u2).second.z > 0.0; });
        };
    };
    auto t = std::make_shared<Tables>();
    t->e = AlbedoTable::tabulate(ss_albedo(1.0));
    t->e_f = f0_ == 1.0 ? t->e : AlbedoTable::tabulate(ss_albedo(f0_));
    const double e_avg = t->e.average();
    const double f_avg = f0_ + (1.0 - f0_) / 21.0;
    f_ms_ = 1.0 - e_avg > 1e-12 ? f_avg * f_avg * e_avg / (1.0 - f_avg * (1.0 - e_avg)) : 0.0;
    const AlbedoTable& e = t->e;
    const AlbedoTable& e_f = t->e_f;
    // The ms lobe's albedo at μ is F_ms (1 − E(μ)) exactly (AlbedoTable::average), so
    // E_s = E_F + F_ms (1 − E), node by node.
    t->e_s = AlbedoTable::tabulate([&](double mu) { return e_f(mu) + f_ms_ * (1.0 - e(mu)); });
    tables_ = std::move(t);
}

double GlossyMaterial::specular_albedo(double mu) const {
    return tables_->e_s(mu);
}

double GlossyMaterial::f_local(const glm::dvec3& wi, const glm::dvec3& wo) const {
    if (!(wi.z > 0.0) || !(wo.z > 0.0)) return 0.0;
    const Tables& t = *tables_;
    double v = single_scatter(wi, wo, f0_);
    const double e_avg = t.e.average();
    if (f_ms_ > 0.0) v += f_ms_ * (1.0 - t.e(wi.z)) * (1.0 - t.e(wo.z)) / (kPi * (1.0 - e_avg));
    const double es_avg = t.e_s.average();
    if (rho_d_ > 0.0 && 1.0 - es_avg > 1e-12)
        v += rho_d_ * (1.0 - t.e_s(wi.z)) * (1.0 - t.e_s(wo.z)) / (kPi * (1.0 - es_avg));
    return v;
}

double GlossyMaterial::f(const glm::dvec3& wi, const glm::dvec3& wo, const glm::dvec3& n) const {
    const ShadingFrame fr(n);
    return f_local(fr.to_local(wi), fr.to_local(wo));
}

double GlossyMaterial::albedo(const glm::dvec3& wi, const glm::dvec3& n) const {
    const double mu = glm::dot(wi, n);
    if (!(mu > 0.0)) return 0.0;
    const double es = tables_->e_s(mu);
    return es + rho_d_ * (1.0 - es);
}

// Probability of sampling the visible normals rather than the cosine: the single-scattering
// lobe's share of the albedo (the multiple-scattering and diffuse lobes are broad, near-cosine).
double GlossyMaterial::specular_probability(double mu_i) const {
    const double es = tables_->e_s(mu_i);
    const double total = es + rho_d_ * (1.0 - es);
    if (!(total > 0.0)) return 1.0;
    return std::clamp(tables_->e_f(mu_i) / total, 0.0, 1.0);
}

double GlossyMaterial::pdf(const glm::dvec3& wi_w, const glm::dvec3& wo_w,
                           const glm::dvec3& n) const {
    const ShadingFrame fr(n);
    const glm::dvec3 wi = fr.to_local(wi_w), wo = fr.to_local(wo_w);
    if (!(wi.z > 0.0) || !(wo.z > 0.0)) return 0.0;
    const double ps = specular_probability(wi.z);
    glm::dvec3 h = glm::normalize(wi + wo);
    // Visible-normal density of h, D_ωi(h) = G1(ωi) max(0, ωi·h) D(h) / μi, mapped to ωo
    // through dωo = 4 (ωo·h) dh: p(ωo) = G1(ωi) D(h) / (4 μi).
    const double g1 = 1.0 / (1.0 + smith_lambda(wi));
    const double p_spec = glm::dot(wi, h) > 0.0 ? g1 * ggx_d(h) / (4.0 * wi.z) : 0.0;
    return ps * p_spec + (1.0 - ps) * wo.z / kPi;
}

BrdfSample GlossyMaterial::sample(const glm::dvec3& wi_w, const glm::dvec3& n, double u1,
                                  double u2) const {
    const ShadingFrame fr(n);
    const glm::dvec3 wi = fr.to_local(wi_w);
    if (!(wi.z > 0.0)) return {};
    const double ps = specular_probability(wi.z);
    glm::dvec3 wo;
    if (u1 < ps) {
        const glm::dvec3 h = sample_visible_normal(wi, u1 / ps, u2);
        wo = 2.0 * glm::dot(wi, h) * h - wi;
    } else {
        wo = sample_cosine_local(std::min((u1 - ps) / (1.0 - ps), std::nextafter(1.0, 0.0)), u2);
    }
    if (!(wo.z > 0.0)) return {};
    const double p = pdf(wi_w, fr.to_world(wo), n);
    if (!(p > 0.0)) return {};
    return {fr.to_world(wo), f_local(wi, wo) * wo.z / p, p, false};
}

// ---------------------------------------------------------------------------------------------

double fresnel_dielectric(double cos_i, double eta) {
    cos_i = std::clamp(cos_i, 0.0, 1.0);
    const double sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if (sin2_t >= 1.0) return 1.0;
    const double cos_t = std::sqrt(1.0 - sin2_t);
    const double rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    const double rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    return 0.5 * (rs * rs + rp * rp);
}

double SpecularMaterial::reflectance_at(double cos_i) const {
    if (!(cos_i > 0.0)) return 0.0;
    return ior > 0.0 ? fresnel_dielectric(cos_i, ior) : reflectance;
}

}  // namespace photongate::sim
