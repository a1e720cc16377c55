// Geiger-mode first-photon (pile-up) bias correction, optional (off by default): the first fire
// of a pixel comes early when several photoelectrons arrive per pulse, by
//   b(μ) = E[t_first | a fire] − t̄ = ∫ t μ p(t) e^{−μ F(t)} dt / (1 − e^{−μ}) − t̄
// for a return of shape p (the emitted pulse as the cube records it, CDF F, centroid t̄) carrying
// μ primary events per pulse. μ comes from each pixel's detection statistics over a window of
// consecutive pulses by Poisson inversion of its fire probability, μ = −ln(1 − n/N) − μ_noise
// (n of N pulses fired, μ_noise = (η f b + d) times the armed gate), the detection-probability
// method of photon-counting altimetry (Fouché, Appl. Opt. 42, 5388, 2003, for the statistics;
// the ICESat-2 ATL03 ATBD, Neumann et al. 2019, §7, for the first-photon bias correction built
// on them). The pixel's first fire of each pulse is moved later by −b(μ).
// Limits, reported: a window where every pulse fired (n = N) only bounds μ from below (μ ≥
// ln 2N is used), so the bias there is under-corrected; μ varies within a window over changing
// terrain; a return wider than the emitted pulse (slopes, footprint spread) has a larger bias.
#pragma once

#include <cstdint>
#include <vector>

#include "detect/detect_records.h"
#include "products/noise_model.h"

namespace photongate::products {

struct FirstPhotonResult {
    std::vector<double> correction_s;  // per detection: time to subtract (≤ 0: fires are early)
    uint64_t windows = 0, saturated_windows = 0, corrected = 0;
    double mean_mu = 0.0;               // over corrected detections
    double mean_correction_s = 0.0;     // over corrected detections
    double mean_uncertainty_s = 0.0;    // binomial error of n/N propagated through b(μ), unsaturated windows
    uint32_t window_pulses = 0;
};

// b(μ) of the file's emitted pulse (s), for tests and the error budget.
double first_photon_bias_s(const detect::EmittedPulse& pulse, double mu);

FirstPhotonResult first_photon_correction(const detect::DetectionsReader& det, const GeigerNoiseParams& rates,
                                          const std::vector<float>& background_rate_hz, uint32_t window_pulses);

}  // namespace photongate::products
