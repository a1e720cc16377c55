// Synthetic plane scenes for the physics tests, an in-process runner, and the exact
// radiometric integral of a plane's return (numerical quadrature over the beam),
// which covers nadir, tilted and bi-static geometry with one formula:
//   counts = N0 · T_opt · ∫ p(ω) · e^{−α(|x−s|+|x−rx|)} · f_r(x) · A_rx · cos γ_rx / |x − rx|² dω
// (f_r = ρ/π for the Lambertian)
// over beam directions ω whose surface point x is inside the focal plane's field of view;
// arrival (|x − s| + |x − rx|)/c.
#pragma once

#include <functional>
#include <glm/vec3.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "sim/sim_stage.h"

namespace photongate::test {

struct PlaneScenario {
    double reflectance = 0.3;
    // Another BRDF: the material's JSON object (replaces the Lambertian of `reflectance`) and its
    // f_r(ωi, ωo, n) for the closed form (ωi toward the source, ωo toward the receiver).
    std::string material_json;
    std::function<double(const glm::dvec3&, const glm::dvec3&, const glm::dvec3&)> brdf;
    double range_m = 1000.0;  // platform height above the plane's centre
    double extinction_per_m = 0.0;
    double divergence_mrad = 0.5;
    std::string beam = "gaussian";  // or "top_hat"
    std::string pulse_shape = "gaussian";
    double pulse_fwhm_ns = 1.0;
    double tilt_deg = 0.0;  // plane normal tilted about the north axis, toward east
    glm::dvec3 source_offset_instr_m{0.0};
    int rows = 32, cols = 32;
    double ifov_urad = 50.0;
    double delta_ns = 0.1;
    double energy_uj = 10.0;
    double aperture_m = 0.1;
    double optics = 0.8;
    long photons = 200000;
    std::string estimator = "direct_indirect";  // or "photon_map"
    int pulses = 12;
    uint64_t seed = 7;
    // The plane's centre and the platform's ground point, ENU (the geometry is the same
    // anywhere in the local frame, so the closed forms do not change).
    glm::dvec3 center_enu_m{0.0};
    // Half the gate, ns; 0 = 60 ns + 8 pulse widths around the nadir round trip.
    double gate_half_ns = 0.0;
};
// The gate start the scene of plane_scene_json(s) uses, s after emission.
double plane_gate_start_s(const PlaneScenario& s);

std::string plane_scene_json(const PlaneScenario& s);
// Short form for test output (GoogleTest calls it).
void PrintTo(const PlaneScenario& s, std::ostream* os);

struct PulseTally {
    double total = 0.0, mean_s = 0.0, var_s = 0.0;  // arrival after emission, bin centres
    std::vector<double> pixel;                      // rows·cols counts
};

// Runs the scene in-process (no file) and tallies every pulse.
std::vector<PulseTally> run_pulses(const std::string& scene_json, int threads = 0);
// Runs the scene in-process and hands each pulse's output to `each`, in pulse order (the
// emission time of pulse p is p / prf).
void for_each_pulse(const std::string& scene_json,
                    const std::function<void(const sim::SimConfig&, const sim::PulseOutput&)>& each,
                    int threads = 0);

struct Expected {
    double total = 0.0, mean_s = 0.0, var_s = 0.0;
    double centroid_row = 0.0, centroid_col = 0.0;  // fractional pixel coordinates
};
Expected expected_plane_return(const PlaneScenario& s);

// Photons in one pulse of s (1064 nm).
double n0_of(const PlaneScenario& s);
// The textbook range equation for a flat Lambertian plane at nadir, co-axial:
//   N = N0 · T_opt · exp(−2αR) · (ρ/π) · A_rx / R² · (beam energy inside the field of view).
double range_equation(const PlaneScenario& s);
// Exact variance the capture adds to any return: bin quantisation (Sheppard, Δ²/12; the
// periodic remainder is ~exp(−2π²σ²/Δ²), nil for σ ≥ Δ). The node split adds none.
double binning_variance(const PlaneScenario& s, double pulse_sigma_s);
// The emitted pulse's standard deviation, s (Gaussian or sech²).
double pulse_sigma(const PlaneScenario& s);

// Mean and standard error of x over independent pulses.
struct MeanSe {
    double mean = 0.0, se = 0.0;
};
MeanSe mean_se(const std::vector<double>& x);

// The plane checks' statistics: each pulse is an independent replicate, and a check passes when
// |mean − closed form| < kSigmas·SE plus the reference's own precision.
inline constexpr double kSigmas = 5.0;
// The direct estimator is nearly deterministic from pulse to pulse (its only randomness is the
// sub-pixel jitter), so its SE (~3e-17 s) falls below the precision of the reference itself:
// the radiometric integral's 801² direction grid, cut by the field of view's hard edge, puts
// the mean arrival within ~3e-16 s (0.1 µm of path; measured the same for 2×2, 4×4 and 8×8
// direct samples, and for any bin width and pulse width, so it is the reference's). Time checks
// add a floor of 1e-15 s (0.3 µm) to k·SE.
inline constexpr double kTimeFloorS = 1e-15;
// The same reference's total is within ~7e-5 of exact (measured on the flat plane, where the
// closed form is exact: +6.9e-5, the direct estimator −8e-6 there); checks of a total against
// it add 1e-4 of it to k·SE.
inline double total_floor(double reference_total) {
    return 1e-4 * reference_total;
}

// Over the pulses of a run: the total, the mean arrival and its spread, each as mean ± SE.
struct PlaneSummary {
    MeanSe total, mean_t, sd_t;
};
PlaneSummary summarise(const std::vector<PulseTally>& t);

}  // namespace photongate::test
