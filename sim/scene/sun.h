// The sun, the passive source that sets a photon-counting receiver's daytime noise floor
// (DESIGN §3). `scene.sun`: zenith and azimuth (clockwise from north) of the sun's direction,
// the spectral irradiance at the top of the atmosphere at the laser wavelength, and the one-way
// atmospheric transmission along the sun's path. With the receiver's filter bandwidth Δλ, a
// surface whose normal makes θ_i with the sun receives E = E_λ · Δλ · T_sun · cos θ_i (W/m²)
// unless something between it and the sun shadows it; the capture turns that into each pixel's
// background rate (sim/capture/capture.h, PassiveSource). Below the horizon: night, nothing.
#pragma once

#include <cmath>
#include <glm/vec3.hpp>
#include <optional>

#include "sim/core/config.h"

namespace photongate::sim {

struct Sun {
    double zenith_rad = 0.0, azimuth_rad = 0.0;
    double irradiance_w_m3 = 0.0;  // spectral irradiance at the top of the atmosphere, W/(m² m)
    double transmission = 1.0;     // one-way, along the sun's path to the ground
    // Mean angular radius of the solar disk (0.2666°).
    static constexpr double kAngularRadiusRad = 4.653e-3;

    bool up() const { return zenith_rad < 0.5 * 3.14159265358979323846; }
    // Unit direction toward the sun, ENU.
    glm::dvec3 direction_enu() const {
        const double s = std::sin(zenith_rad);
        return {s * std::sin(azimuth_rad), s * std::cos(azimuth_rad), std::cos(zenith_rad)};
    }
    // Solid angle of the solar disk.
    static double solid_angle_sr() {
        return 2.0 * 3.14159265358979323846 * (1.0 - std::cos(kAngularRadiusRad));
    }
};

// Reads "scene.sun" (optional; absent = no passive light).
std::optional<Sun> read_sun(std::optional<ConfigReader> r);

}  // namespace photongate::sim
