#include "sim/scene/material.h"

#include <algorithm>
#include <cmath>

namespace photongate::sim {

uint16_t MaterialTable::add(std::string name, Material m) {
    names_.push_back(std::move(name));
    materials_.push_back(m);
    return uint16_t(materials_.size() - 1);
}

bool MaterialTable::any_delta() const {
    return std::any_of(materials_.begin(), materials_.end(),
                       [](const Material& m) { return is_delta(m); });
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
        const std::string kind =
            m.choice("brdf", "lambertian", {"lambertian", "oren_nayar", "glossy", "specular"},
                     "BRDF model of the material (docs/physics.md, surface reflection); the keys "
                     "below name the models they belong to");
        if (kind == "lambertian") {
            LambertianMaterial l;
            l.reflectance =
                m.number("reflectance", std::nullopt, Range::closed(0.0, 1.0),
                         "lambertian: hemispherical reflectance (albedo) at the source wavelength");
            table.add(name, l);
        } else if (kind == "oren_nayar") {
            const double rho = m.number("reflectance", std::nullopt, Range::closed(0.0, 1.0),
                                        "oren_nayar: directional albedo at the source wavelength "
                                        "(the same at every incidence)");
            const double sigma = m.number(
                "roughness", std::nullopt, Range::closed(0.0, 1.0),
                "oren_nayar: Fujii's roughness σ (0: Lambertian; 1: strongly backscattering)");
            table.add(name, OrenNayarMaterial(rho, sigma));
        } else if (kind == "glossy") {
            const double f0 =
                m.number("specular_reflectance", std::nullopt, Range::closed(0.0, 1.0),
                         "glossy: specular (Schlick Fresnel) reflectance at normal incidence, F0");
            const double alpha = m.number(
                "roughness", std::nullopt, Range::closed(1e-3, 1.0),
                "glossy: GGX width α (RMS microfacet slope / √2; α = perceptual roughness²)");
            const double rho_d =
                m.number("diffuse_reflectance", 0.0, Range::closed(0.0, 1.0),
                         "glossy: reflectance of the diffuse base under the specular layer");
            table.add(name, GlossyMaterial(f0, alpha, rho_d));
        } else {
            SpecularMaterial s;
            if (m.has("ior") == m.has("reflectance"))
                m.fail("",
                       "a specular material takes exactly one of \"reflectance\" (constant) and "
                       "\"ior\" "
                       "(Fresnel reflectance of a dielectric)");
            if (m.has("ior"))
                s.ior = m.number("ior", std::nullopt, Range::open_closed(1.0, 4.0),
                                 "specular: refractive index of a dielectric (water 1.33), for its "
                                 "Fresnel reflectance (or reflectance, not both)");
            else
                s.reflectance = m.number(
                    "reflectance", std::nullopt, Range::closed(0.0, 1.0),
                    "specular: mirror reflectance, the same at every incidence (or ior, not both)");
            table.add(name, s);
        }
        if (table.size() > 65535) r.fail(name, "too many materials (at most 65535)");
    }
    if (table.size() == 0) r.fail("", "at least one material is required");
    return table;
}

}  // namespace photongate::sim
