// The error budget of a DEM over flat terrain: the RMSEz predicted from the bin width, pulse
// width, timing jitter, detector statistics, navigation errors and scan geometry, to print
// beside the measured one (docs/pipeline.md, "Error budget").
//
// It is evaluated on the cube, pixel-pulse by pixel-pulse (a stride of pulses for big cubes):
// - The cube's expected counts m_k of a pixel give its true mean arrival t̄ = Σ m_k t_k / Σ m_k
//   (the surface's 2R/c; docs/physics.md) and the spread s² of its return (pulse width, bin
//   width and the range spread over the pixel footprint that the scan angle causes).
// - Geiger mode: the first fire falls in bin k with P_k = exp(−Σ_{j<k} μ_j)(1 − exp(−μ_k)),
//   μ = pde · fill · m, and inside the bin with density ∝ exp(−μ_k τ/Δ); the fire's mean and
//   variance (conditional on a fire) follow exactly, plus the jitter². Its mean minus t̄ is the
//   first-photon bias. Pixel-pulses are weighted by their fire probability 1 − exp(−Σμ).
// - Linear mode: shot and excess noise scale and jitter the whole return, which a constant
//   fraction (or centroid) cancels in part: their timing variance is taken as the centroid's
//   s_w² F / N (N photoelectrons, F excess noise factor, s_w² = s² + σ_ir², σ_ir the impulse
//   response; s² without the in-bin Δ²/12, as the digitizer puts a bin's charge at its centre);
//   amplifier noise is independent sample to sample and moves the constant-fraction
//   crossing (x = s_w √(2 ln(1/f)) before the peak A) by σ_th² (2/3 + f²) / slope² (2/3 from
//   interpolating between two samples), slope =
//   f A x / s_w² (threshold and peak discriminators: the centroid's σ_th² n_w s_w² / (N G)²).
//   With the calibration's by-true-amplitude table (t0_walk) each pixel-pulse counts with the
//   detection probability of its noiseless peak and adds the mean error the calibration shots
//   of that true amplitude keep after correction (the low-SNR walk of noise-lifted returns);
//   otherwise pixels whose peak is below the threshold are left out. These are approximations. The
//   systematic offset is exact: the detector's own discriminator run on the noiseless waveform
//   (expected_value mode) of each pixel-pulse, less the receiver calibration's correction at
//   its amplitude (detect/range_calibration.h; none with "calibration": "none"), minus t̄: what
//   is left is the walk of a return wider than the calibration target's (footprint range
//   spread) and, in Geiger mode, the first-photon bias beyond the T0 centroid.
// - Range errors map to height by dz = −cos θ dR (flat ground, θ the look angle from nadir).
// - Navigation: up-position σ (white + drift) directly; attitude σ_k (roll, pitch, heading,
//   white + drift) through dz = R ((q e_k) × u)_z; biases as fixed errors.
// - The DEM: the fixed errors, N(0, σ²) ranging errors per point and the white navigation error
//   drawn per pulse as (δup, δroll, δpitch, δheading) are laid on the expected point positions
//   (each pixel-pulse drawn with its detection probability), gridded with the DEM's method and
//   layout in the DEM's CRS, warped onto the truth grid as compare does; the drift's variance
//   adds in full. Band: the drift is one draw per run (χ²₁ 95 % range), and the linear
//   discriminator's noisy offset lies within about a quarter of the noiseless one. Cubes over
//   20 000 pulses and the min method fall back to E[Σw²] = 1/2 with count-weighted biases
//   (`model` says which ran). Geiger accumulation and re-arming (several fires per pulse) are
//   not modelled.
// It does not include terrain slope, interpolation of curved terrain, multipath, residual noise
// points or misclassification: it is a budget for flat terrain.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "detect/detector.h"
#include "detect/range_calibration.h"
#include "products/dem.h"
#include "sim/sim_config.h"

namespace photongate::app {

struct BudgetTerm {
    std::string name;
    double sigma_z_m = 0.0;  // per point, at the survey's mean look angle
};

struct ErrorBudget {
    std::vector<BudgetTerm> terms;  // what each source contributes per point (1σ)
    double point_bias_m = 0.0;      // mean height error of a point (Geiger first photon, biases)
    double area_weighted_bias_m = 0.0;  // the same, weighted by ground area as a TIN weights
    double point_sigma_m = 0.0;         // random height error of a point (all terms)
    double ranging_sigma_m = 0.0;       // of it, the part independent point to point
    double navigation_sigma_m = 0.0;    // of it, the navigation part
    double dem_factor = 0.5;     // variance factor of gridding + resampling for independent errors
    uint64_t gridded_cells = 0;  // cells the Monte Carlo gridding was evaluated on
    double predicted_rmse_m = 0.0;  // centre of the band
    double band_low_m = 0.0, band_high_m = 0.0;
    double mean_look_angle_deg = 0.0, mean_range_m = 0.0;
    uint64_t pixel_pulses = 0, pulses_used = 0;
    std::string model;  // how the DEM figure was computed, or why it was not
    // This run, on its own terrain (with a truth DEM): the navigation errors it realised, the
    // ranging errors and the truth surface under the points, gridded with the DEM's method and
    // resolution; the
    // band spans the linear discriminator's noiseless-vs-noisy offset (× [0.75, 1]).
    double run_rmse_m = 0.0, run_bias_m = 0.0, run_band_low_m = 0.0, run_band_high_m = 0.0;
    uint64_t run_cells = 0, run_ground_points = 0, run_non_ground_points = 0;
    bool modelled() const { return model.rfind("not modelled", 0) != 0; }
    std::string to_json() const;
    std::string to_text() const;
};

// calibration: the receiver calibration the points were corrected with (the detections file's
// /calibration), so the budget's offsets are the calibrated ones by construction.
// first_photon_corrected: the points stage removed the Geiger first-photon bias
// (products/first_photon.h); the budget then takes the correction as exact at each pixel-pulse's
// true μ (what the correction estimates; docs/calibration.md gives its measured error).
// dem_tif: the DEM the run made (its CRS is the gridding's); truth: the grid the DEM is compared
// on (compare warps the DEM onto it bilinearly, which smooths independent errors), or none.
ErrorBudget compute_error_budget(const std::filesystem::path& cube,
                                 const std::filesystem::path& dem_tif, const sim::SimConfig& sim,
                                 const detect::DetectorConfig& detector,
                                 const products::DemOptions& dem,
                                 const std::optional<std::filesystem::path>& truth,
                                 const detect::RangeCalibration& calibration,
                                 bool first_photon_corrected = false);

}  // namespace photongate::app
