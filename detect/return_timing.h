// The timing of one pixel's return as the configured detector reports it, in expectation: the
// probability that it gives a point, the bias of its time against the surface's round trip after
// the receiver calibration, and the variance of that time. The error budget
// (apps/pipeline/error_budget.h) adds these up over a run's expected returns; they live here,
// next to the models whose statistics they are.
//
// Geiger mode: the first fire's exact moments over the gate (detect/first_fire.h) plus the
// jitter. Linear mode: the detector's own discriminator on the noiseless waveform for the bias
// (constant-fraction walk on a return wider than the impulse response), shot and excess noise
// as the centroid's s_w²·F/N, amplifier noise at the crossing (constant fraction) or on the
// centroid (threshold, peak); with the calibration's by-true-amplitude table, its detection
// probability, residual walk and single-shot spread at that amplitude instead.
#pragma once

#include <optional>
#include <span>
#include <vector>

#include "detect/apd_linear.h"
#include "detect/detector.h"
#include "detect/range_calibration.h"
#include "sim/sim_records.h"

namespace photongate::detect {

struct ReturnTiming {
    double weight = 0;           // probability of a point (Geiger: of a fire in the gate)
    double bias_s = 0;           // reported time − surface round trip, after the calibration
    double var_s2 = 0;           // variance of the reported time
    double detector_var_s2 = 0;  // the part the detector's statistics add to the return's own
                                 // spread (Geiger: first fire − in-gate spread; can be < 0)
    double mean_events = 0;      // Geiger: primary events expected in the gate (μ)
};

// Not thread-safe (reuses its buffers from call to call).
class ReturnTimingModel {
  public:
    ReturnTimingModel(const DetectorConfig& detector, const sim::CubeHeader& h,
                      const RangeCalibration& calibration);
    // `photons` per gate bin of one pixel (the cube's expected counts), `t_surface_s` the
    // surface's round-trip time after the gate start, `spread_s2` the return's own variance in
    // time (bin-centre spread + Δ²/12). nullopt where no point is expected.
    std::optional<ReturnTiming> timing(std::span<const double> photons, double t_surface_s,
                                       double spread_s2);

  private:
    const GeigerConfig* geiger_ = nullptr;
    const LinearConfig* linear_ = nullptr;
    const RangeCalibration& calibration_;
    double delta_s_;
    uint32_t n_bins_;
    std::optional<LinearApd> noiseless_;
    std::vector<float> wave_in_;
    std::vector<double> events_;
    std::vector<Detection> found_;
    LinearStats lstats_;
    LinearScratch scratch_;
};

}  // namespace photongate::detect
