// The laser source: energy, wavelength, angular beam profile, exit aperture, temporal pulse
// and its pose in the instrument frame. Monochromatic at λ: E → N₀ = E·λ/(h·c) photons.
#pragma once

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "sim/core/config.h"
#include "sim/core/units.h"
#include "sim/scanner/pulse.h"

namespace photongate::sim {

// Far-field angular profile. Gaussian: intensity ∝ exp(−2θ²/θ_d²), θ_d the 1/e² half-angle, so
// each axis angle is N(0, θ_d/2). Top-hat: uniform in solid angle inside the cone half-angle θ_d.
enum class BeamProfile { kGaussian, kTopHat };

struct SourceConfig {
    Meters wavelength{1064e-9};
    Joules pulse_energy{10e-6};
    BeamProfile beam = BeamProfile::kGaussian;
    Radians divergence{0.5e-3};
    double exit_aperture_radius_m = 0.0;  // origins spread uniformly over this disk (0 = point)
    double prf_hz = 20000.0;
    PulseProfile pulse;
    glm::dvec3 position_instr{0.0};         // m, instrument frame
    glm::dquat q_instr_from_src{1, 0, 0, 0};  // beam axis = src +z

    double photons_per_pulse() const {
        return pulse_energy.value() / photon_energy(wavelength).value();
    }
};

SourceConfig read_source(ConfigReader r);

// A beam direction in the source frame from two uniforms in [0, 1).
glm::dvec3 sample_beam_direction_src(BeamProfile profile, double divergence_rad, double u1, double u2);

// Fraction of the beam energy whose direction (source frame, small angles: tan θx, tan θy)
// falls inside the rectangle [x0, x1] × [y0, y1] of tangent coordinates. For tests and the
// atmospheric solver; exact for the Gaussian, numerical (fine grid) for the top-hat.
double beam_fraction_in_rect(BeamProfile profile, double divergence_rad, double x0, double x1,
                             double y0, double y1);

}  // namespace photongate::sim
