// Geiger-mode first-photon (pile-up) bias correction, optional (off by default). With μ primary
// events per pulse the first fire of a pixel comes early by
//   b(μ) = E[t_first − τ | a fire] − t̄,
// τ the return's true arrival, t̄ the emitted pulse's centroid (the T0 the calibration already
// removed). The model is the detector's own: the emitted pulse (the cube's table) scaled to μ,
// binned on the gate's bins, first-fire moments exact for a rate constant inside each bin
// (detect/first_fire.h), averaged over 16 arrival phases within a bin; its standard deviation
// s(μ) adds the timing jitter.
//
// μ per pixel comes from its detection statistics:
// - Detection probability (the standard method of photon-counting altimetry: Fouché, Appl.
//   Opt. 42, 5388, 2003, for the statistics; the ICESat-2 ATL03 ATBD, Neumann et al. 2019, §7,
//   for a first-photon bias correction built on them): over windows of consecutive pulses,
//   n of N pulses fired, μ = −ln(1 − n/N) − μ_noise, μ_noise = (η f b + d) × the armed gate.
// - Where every pulse of a window fired (n = N, saturation), n/N says only that μ is large;
//   ln 2N is used as a floor. There μ comes from the spread of the pixel's fire times instead:
//   in each pulse the pixel's time less a slope-cancelling combination Σ w_j t_j of neighbours
//   fixed by its place in the array (inside: the mean of its four neighbours; on an edge: the
//   two along the edge, which cancel the slope exactly; at a corner: its two neighbours, which
//   leave half the slope along the diagonal) has variance
//   s_p² + Σ w_j² s_j²; over up to 4096 of the pixel's pulses spread over the file (outliers
//   beyond 5 robust σ — building edges, walls, noise fires — dropped) these variances give every
//   pixel's s by fixed-point iteration (neighbours of different strength have different s), and
//   s(μ) = s is solved for μ (s decreases with μ). Where the spread says less than the floor, the
//   floor is kept. Memory: O(pixels × 4096); windows are streamed.
// Limits, reported: μ varies within a window over changing terrain; the spread estimate is one
// per pixel over the whole file; a return wider than the emitted pulse (slopes, footprint
// spread) has a larger bias and spread; crosstalk fires share their source's time.
#pragma once

#include <cstdint>
#include <vector>

#include "detect/detect_records.h"
#include "products/noise_model.h"

namespace photongate::products {

// b(μ) and s(μ) of a Geiger pixel, tabulated over μ ∈ [1e-3, 1e4]. Thread-safe (const).
class FirstFireModel {
  public:
    FirstFireModel(const detect::EmittedPulse& pulse, double bin_s, double jitter_s);
    double bias_s(double mu) const;   // E[t_first − τ | fire] − t̄
    double sigma_s(double mu) const;  // its standard deviation, jitter included
    // The μ whose s(μ) equals sigma (clamped to the table's range).
    double mu_from_sigma(double sigma_s) const;

  private:
    double interpolate(const std::vector<double>& v, double mu) const;
    std::vector<double> log_mu_, bias_, sigma_;
};

struct FirstPhotonResult {
    std::vector<double> correction_s;  // per detection: time to subtract (≤ 0: fires are early)
    uint64_t windows = 0, saturated_windows = 0, corrected = 0;
    uint64_t saturated_from_spread = 0;  // saturated windows whose μ came from the fire-time spread
    double mean_mu = 0.0;                // over corrected detections
    double mean_correction_s = 0.0;      // over corrected detections
    double mean_uncertainty_s = 0.0;     // binomial error of n/N through b(μ), unsaturated windows
    uint32_t window_pulses = 0;
};

FirstPhotonResult first_photon_correction(const detect::DetectionsReader& det,
                                          const GeigerNoiseParams& rates,
                                          const std::vector<float>& background_rate_hz,
                                          uint32_t window_pulses);

}  // namespace photongate::products
