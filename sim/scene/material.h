// Surface materials: a closed family of BRDFs (sim/scene/brdf.h; std::variant), dispatched with
// std::visit so hot loops make no virtual calls. Each member gives its BRDF value f_r (1/sr), the
// density of its importance sampling, samples with their throughput weight, and its directional
// albedo. New BRDFs join the variant; every std::visit below then fails to compile until they are
// handled.
#pragma once

#include <cstdint>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <string>
#include <variant>
#include <vector>

#include "sim/core/config.h"
#include "sim/core/units.h"
#include "sim/scene/brdf.h"

namespace photongate::sim {

using Material =
    std::variant<LambertianMaterial, OrenNayarMaterial, GlossyMaterial, SpecularMaterial>;

inline double brdf(const Material& m, const glm::dvec3& wi, const glm::dvec3& wo,
                   const glm::dvec3& n) {
    return std::visit([&](const auto& x) { return x.f(wi, wo, n); }, m);
}
inline double brdf_pdf(const Material& m, const glm::dvec3& wi, const glm::dvec3& wo,
                       const glm::dvec3& n) {
    return std::visit([&](const auto& x) { return x.pdf(wi, wo, n); }, m);
}
inline double albedo(const Material& m, const glm::dvec3& wi, const glm::dvec3& n) {
    return std::visit([&](const auto& x) { return x.albedo(wi, n); }, m);
}
inline BrdfSample sample_brdf(const Material& m, const glm::dvec3& wi, const glm::dvec3& n,
                              double u1, double u2) {
    return std::visit([&](const auto& x) { return x.sample(wi, n, u1, u2); }, m);
}
// A pure delta lobe (mirror): f = 0 in every direction, so nothing is gathered or connected there.
inline bool is_delta(const Material& m) {
    return std::visit([](const auto& x) { return std::decay_t<decltype(x)>::kDelta; }, m);
}

// Named materials of a scene; triangles refer to them by index. Read-only after construction,
// so thread-safe to share.
class MaterialTable {
  public:
    uint16_t add(std::string name, Material m);
    // Index of `name`, or -1.
    int find(const std::string& name) const;
    const Material& operator[](uint16_t i) const { return materials_[i]; }
    const std::string& name(uint16_t i) const { return names_[i]; }
    size_t size() const { return materials_.size(); }
    const std::vector<std::string>& names() const { return names_; }
    // Whether any material is a pure delta lobe (mirror): the capture then follows sample rays
    // through mirrors and adds the source's mirror images.
    bool any_delta() const;

  private:
    std::vector<std::string> names_;
    std::vector<Material> materials_;
};

// Reads "scene.materials": {"soil": {"brdf": "lambertian", "reflectance": 0.3}, ...}; the
// models and their keys are in docs/scene-keys.md.
MaterialTable read_materials(ConfigReader r);

}  // namespace photongate::sim
