// Photon launch: origin on the exit aperture and direction from the beam profile, in ENU, for a
// source at a given pose. Each modeled photon stands for N₀/N_model real photons.
#pragma once

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "sim/core/rng.h"
#include "sim/scanner/beam.h"

namespace photongate::sim {

struct Emitter {
    BeamProfile beam = BeamProfile::kGaussian;
    double divergence_rad = 0.0;
    double aperture_radius_m = 0.0;
    glm::dvec3 origin_enu{0.0};
    glm::dquat q_enu_from_src{1, 0, 0, 0};

    Emitter() = default;
    Emitter(const SourceConfig& s, const glm::dvec3& origin, const glm::dquat& q)
        : beam(s.beam),
          divergence_rad(s.divergence.value()),
          aperture_radius_m(s.exit_aperture_radius_m),
          origin_enu(origin),
          q_enu_from_src(q) {}

    void launch(Rng& rng, glm::dvec3& origin, glm::dvec3& dir) const {
        const double u1 = rng.uniform(), u2 = rng.uniform();
        dir = q_enu_from_src * sample_beam_direction_src(beam, divergence_rad, u1, u2);
        origin = origin_enu;
        if (aperture_radius_m > 0.0) {
            const double r = aperture_radius_m * std::sqrt(rng.uniform()),
                         phi = 2.0 * kPi * rng.uniform();
            origin += q_enu_from_src * glm::dvec3(r * std::cos(phi), r * std::sin(phi), 0.0);
        }
    }
};

}  // namespace photongate::sim
