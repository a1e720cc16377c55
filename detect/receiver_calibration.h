// The receiver calibration procedure (range_calibration.h says what it measures and why): T0 from
// the emitted pulse and the walk table from calibration-target shots through the configured
// detector.
#pragma once

#include <vector>

#include "detect/detector.h"
#include "detect/range_calibration.h"
#include "sim/sim_records.h"

namespace photongate::detect {

// Builds the calibration the detector's `calibration` key asks for, for the cube's pulse and
// bins. Deterministic for a detector seed.
RangeCalibration calibrate(const DetectorConfig& cfg, const sim::CubeHeader& cube);

}  // namespace photongate::detect
