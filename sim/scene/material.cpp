#include "sim/scene/material.h"

#include <cmath>

namespace photongate::sim {

glm::dvec3 LambertianMaterial::sample_direction(const glm::dvec3& n, double u1, double u2) const {
    // Malley's method: uniform disk → hemisphere; pdf = cos θ / π.
    const double r = std::sqrt(u1), phi = 2.0 * kPi * u2;
    const double x = r * std::cos(phi), y = r * std::sin(phi), z = std::sqrt(std::max(0.0, 1.0 - u1));
    // Orthonormal basis about n (Duff et al. 2017, "Building an orthonormal basis, revisited").
    const double s = std::copysign(1.0, n.z);
    const double a = -1.0 / (s + n.z), b = n.x * n.y * a;
    const glm::dvec3 t(1.0 + s * n.x * n.x * a, s * b, -s * n.x);
    const glm::dvec3 bt(b, s + n.y * n.y * a, -n.y);
    return x * t + y * bt + z * n;
}

uint16_t MaterialTable::add(std::string name, Material m) {
    names_.push_back(std::move(name));
    materials_.push_back(m);
    return uint16_t(materials_.size() - 1);
}

int MaterialTable::find(const std::string& name) const {
    for (size_t i = 0; i < names_.size(); ++i)
        if (names_[i] == name) return int(i);
    return -1;
}

MaterialTable read_materials(ConfigReader r) {
    MaterialTable table;
    for (const std::string& name : r.member_names()) {
        ConfigReader m = r.member(name);
        const std::string kind = m.choice("brdf", "lambertian", {"lambertian"}, "BRDF model of the material");
        if (kind == "lambertian") {
            LambertianMaterial l;
            l.reflectance = m.number("reflectance", std::nullopt, Range::closed(0.0, 1.0),
                                     "hemispherical reflectance (albedo) at the source wavelength");
            table.add(name, l);
        }
        if (table.size() > 65535) r.fail(name, "too many materials (at most 65535)");
    }
    if (table.size() == 0) r.fail("", "at least one material is required");
    return table;
}

}  // namespace photongate::sim
