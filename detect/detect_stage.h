// The detect stage: cube → detections file, streaming pulse by pulse (memory independent of
// the number of pulses), pulses in parallel, deterministic for a seed and any thread count.
#pragma once

#include <filesystem>
#include <string>

#include "detect/detect_records.h"
#include "detect/detector.h"
#include "sim/core/progress.h"

namespace photongate::detect {

struct DetectOptions {
    std::filesystem::path cube, output;
    int threads = 0;  // 0 = all cores
};

struct DetectStats {
    uint64_t pulses = 0, pixels = 0, detections = 0;
    uint64_t by_label[kLabelCount] = {};
    uint64_t pixel_pulses_with_signal = 0, pixel_pulses_with_signal_detected = 0;
    uint64_t histograms = 0, waveforms = 0;
    double gate_s = 0.0;  // gate duration per pulse
    double wall_s = 0.0;
};

DetectStats run_detect(const DetectorConfig& cfg, const std::string& detector_json, const DetectOptions& opt,
                       Progress& progress);

}  // namespace photongate::detect
