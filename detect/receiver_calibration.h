// The receiver calibration procedure (range_calibration.h says what it measures and why): T0 from
// the emitted pulse and the walk table from calibration-target shots through the configured
// detector.
#pragma once

#include <vector>

#include "detect/detector.h"
#include "detect/range_calibration.h"
#include "sim/sim_records.h"

namespace photongate::detect {

// The emitted pulse's cumulative energy at dt after its peak, from the cube's table (a Gaussian
// of the header's σ for cubes without one).
class EmittedPulse {
  public:
    explicit EmittedPulse(const sim::CubeHeader& h);
    double cdf(double dt_s) const;
    double mean_s() const { return mean_; }
    double lo_s() const { return lo_; }
    double hi_s() const { return hi_; }

  private:
    std::vector<double> t_, f_;
    double sigma_ = 0.0, mean_ = 0.0, lo_ = 0.0, hi_ = 0.0;
};

// Builds the calibration the detector's `calibration` key asks for, for the cube's pulse and
// bins. Deterministic for a detector seed.
RangeCalibration calibrate(const DetectorConfig& cfg, const sim::CubeHeader& cube);

}  // namespace photongate::detect
