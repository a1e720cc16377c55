// Homogeneous atmosphere: extinction α (1/m) applied deterministically to photon weights
// (Beer–Lambert, exp(−α·d)) on every segment, and volume backscatter β_π (1/(m·sr)) for the
// analytic atmospheric-return solver. Thread-safe (a value type).
#pragma once

#include <cmath>

#include "sim/core/config.h"

namespace photongate::sim {

struct Atmosphere {
    double extinction_per_m = 0.0;
    double backscatter_per_m_sr = 0.0;

    double transmission(double distance_m) const {
        return extinction_per_m > 0.0 ? std::exp(-extinction_per_m * distance_m) : 1.0;
    }
};

// Reads "scene.atmosphere" (optional; absent = vacuum).
Atmosphere read_atmosphere(std::optional<ConfigReader> r);

}  // namespace photongate::sim
