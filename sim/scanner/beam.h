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
    glm::dvec3 position_instr{0.0};           // m, instrument frame
    glm::dquat q_instr_from_src{1, 0, 0, 0};  // beam axis = src +z

    double photons_per_pulse() const {
        return pulse_energy.value() / photon_energy(wavelength).value();
    }
};

SourceConfig read_source(ConfigReader r);

// A beam direction in the source frame from two uniforms in [0, 1).
glm::dvec3 sample_beam_direction_src(BeamProfile profile, double divergence_rad, double u1,
                                     double u2);

// Probability density per steradian of the beam direction `dir_src` (unit, source frame): the
// density sample_beam_direction_src() draws from, so N₀·pdf is the radiant intensity in
// photons/sr. Gaussian: the axis angles θx = atan(x/z), θy = atan(y/z) are iid N(0, θ_d/2), and
// dΩ = dθx·dθy·q^{-3/2}·(1 + tan²θx)(1 + tan²θy) with q = 1 + tan²θx + tan²θy; beyond a radial
// angle of 4θ_d (8σ, energy fraction e⁻³² ≈ 1e-14) the density is taken as 0. Top-hat:
// 1/(2π(1 − cos θ_d)) inside the cone.
double beam_pdf_solid_angle_src(BeamProfile profile, double divergence_rad,
                                const glm::dvec3& dir_src);

// Fraction of the beam energy whose direction (source frame, small angles: tan θx, tan θy)
// falls inside the rectangle [x0, x1] × [y0, y1] of tangent coordinates. For tests and the
// atmospheric solver; exact for the Gaussian, numerical (fine grid) for the top-hat.
double beam_fraction_in_rect(BeamProfile profile, double divergence_rad, double x0, double x1,
                             double y0, double y1);

}  // namespace photongate::sim
