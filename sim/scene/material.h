// Surface materials: a closed family (std::variant), dispatched with std::visit so hot loops
// make no virtual calls. Each member gives its BRDF value f_r (1/sr), its directional albedo and
// importance sampling of the outgoing direction. All directions are unit vectors in the world
// frame, pointing away from the surface; `n` is the unit normal on the side of the incident light.
// New BRDFs join the variant; every std::visit below then fails to compile until they are handled.
#pragma once

#include <cstdint>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <string>
#include <variant>
#include <vector>

#include "sim/core/config.h"
#include "sim/core/units.h"

namespace photongate::sim {

// Ideal diffuse reflector: f_r = ρ/π, albedo ρ (at the source wavelength).
struct LambertianMaterial {
    double reflectance = 0.0;

    double brdf(const glm::dvec3&, const glm::dvec3&, const glm::dvec3&) const { return reflectance / kPi; }
    double albedo(const glm::dvec3&, const glm::dvec3&) const { return reflectance; }
    // Cosine-weighted hemisphere about n from two uniforms; f·cos/pdf = ρ for every sample.
    glm::dvec3 sample_direction(const glm::dvec3& n, double u1, double u2) const;
};

using Material = std::variant<LambertianMaterial>;

inline double brdf(const Material& m, const glm::dvec3& wi, const glm::dvec3& wo, const glm::dvec3& n) {
    return std::visit([&](const auto& x) { return x.brdf(wi, wo, n); }, m);
}
inline double albedo(const Material& m, const glm::dvec3& wi, const glm::dvec3& n) {
    return std::visit([&](const auto& x) { return x.albedo(wi, n); }, m);
}
inline glm::dvec3 sample_direction(const Material& m, const glm::dvec3& n, double u1, double u2) {
    return std::visit([&](const auto& x) { return x.sample_direction(n, u1, u2); }, m);
}
// Lambertian BRDF value when it is known to be one: lets the gather skip the visit.
inline bool is_lambertian(const Material& m) { return std::holds_alternative<LambertianMaterial>(m); }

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

private:
    std::vector<std::string> names_;
    std::vector<Material> materials_;
};

// Reads "scene.materials": {"soil": {"brdf": "lambertian", "reflectance": 0.3}, ...}.
MaterialTable read_materials(ConfigReader r);

}  // namespace photongate::sim
