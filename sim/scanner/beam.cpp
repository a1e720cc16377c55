#include "sim/scanner/beam.h"

#include <cmath>
#include <glm/geometric.hpp>

#include "sim/core/frames.h"
#include "sim/core/sampling.h"

namespace photongate::sim {

SourceConfig read_source(ConfigReader r) {
    SourceConfig s;
    s.wavelength = r.meters("wavelength_nm", 1064.0, Range::closed(200, 20000), "laser wavelength");
    s.pulse_energy =
        r.joules("pulse_energy_uj", std::nullopt, Range::open_closed(0, 1e9), "energy per pulse");
    s.pulse = read_pulse_profile(r);
    const std::string beam = r.choice("beam_profile", "gaussian", {"gaussian", "top_hat"},
                                      "far-field angular profile of the beam");
    s.beam = beam == "gaussian" ? BeamProfile::kGaussian : BeamProfile::kTopHat;
    s.divergence = r.radians("divergence_mrad", std::nullopt, Range::open_closed(0, 500),
                             "1/e² half-angle (gaussian) or cone half-angle (top_hat)");
    s.exit_aperture_radius_m = r.meters("exit_aperture_radius_m", 0.0, Range::closed(0, 10),
                                        "radius of the exit aperture the photons leave from")
                                   .value();
    s.prf_hz = r.si("prf_hz", 20000.0, Range::open_closed(0, 1e8), "pulse repetition frequency");
    s.position_instr = r.vec3("position_instr_m", glm::dvec3(0.0), Range::closed(-100, 100),
                              "source position in the instrument frame");
    s.q_instr_from_src = quat_from_xyz_angles(
        r.vec3("pointing_instr_deg", glm::dvec3(0.0), Range::closed(-180, 180),
               "beam axis rotation about instrument x, y, z (applied in that order)"));
    return s;
}

glm::dvec3 sample_beam_direction_src(BeamProfile profile, double div, double u1, double u2) {
    if (profile == BeamProfile::kGaussian) {
        // Box–Muller: two independent N(0, θ_d/2) axis angles (u1 ∈ [0, 1), so 1 − u1 ∈ (0, 1]).
        const NormalPolar n = box_muller(1.0 - u1, u2);
        const double r = n.radius * 0.5 * div, phi = n.angle;
        const double tx = r * std::cos(phi), ty = r * std::sin(phi);
        return glm::normalize(glm::dvec3(std::tan(tx), std::tan(ty), 1.0));
    }
    const double cos_t = 1.0 - u1 * (1.0 - std::cos(div)), phi = 2.0 * kPi * u2;
    const double sin_t = std::sqrt(std::max(0.0, 1.0 - cos_t * cos_t));
    return {sin_t * std::cos(phi), sin_t * std::sin(phi), cos_t};
}

double beam_pdf_solid_angle_src(BeamProfile profile, double div, const glm::dvec3& d) {
    if (!(d.z > 0.0)) return 0.0;
    if (profile == BeamProfile::kGaussian) {
        const double a = d.x / d.z, b = d.y / d.z;
        const double tx = std::atan(a), ty = std::atan(b);
        const double r2 = tx * tx + ty * ty;
        if (r2 > 16.0 * div * div) return 0.0;
        const double sigma = 0.5 * div;
        const double p_angles = std::exp(-0.5 * r2 / (sigma * sigma)) / (2.0 * kPi * sigma * sigma);
        const double q = 1.0 + a * a + b * b;
        return p_angles * q * std::sqrt(q) / ((1.0 + a * a) * (1.0 + b * b));
    }
    if (d.z < std::cos(div)) return 0.0;
    return 1.0 / (2.0 * kPi * (1.0 - std::cos(div)));
}

double beam_fraction_in_rect(BeamProfile profile, double div, double x0, double x1, double y0,
                             double y1) {
    if (profile == BeamProfile::kGaussian) {
        // Axis angles θ ~ N(0, θ_d/2); the tangent coordinate is tan θ.
        auto frac = [&](double a, double b) {
            const double s = 0.5 * div * std::sqrt(2.0);
            return 0.5 * (std::erf(std::atan(b) / s) - std::erf(std::atan(a) / s));
        };
        return frac(x0, x1) * frac(y0, y1);
    }
    // Top-hat: integrate the uniform solid-angle density over the rectangle on a fine grid.
    const int n = 1024;
    const double tan_d = std::tan(div), omega = 2.0 * kPi * (1.0 - std::cos(div));
    const double ax = std::max(x0, -tan_d), bx = std::min(x1, tan_d);
    const double ay = std::max(y0, -tan_d), by = std::min(y1, tan_d);
    if (ax >= bx || ay >= by) return 0.0;
    const double dx = (bx - ax) / n, dy = (by - ay) / n;
    double sum = 0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const double x = ax + (i + 0.5) * dx, y = ay + (j + 0.5) * dy;
            const double q = 1.0 + x * x + y * y;
            if (x * x + y * y <= tan_d * tan_d)
                sum += dx * dy / (q * std::sqrt(q));  // dΩ = dA cos³θ
        }
    return sum / omega;
}

}  // namespace photongate::sim
