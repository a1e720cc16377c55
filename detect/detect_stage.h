// The detect stage: cube → detections file, streaming pulse by pulse (memory independent of
// the number of pulses), pulses in parallel, deterministic for a seed and any thread count.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "detect/apd_geiger.h"
#include "detect/apd_linear.h"
#include "detect/detect_records.h"
#include "detect/detector.h"
#include "detect/range_calibration.h"
#include "sim/core/journal.h"
#include "sim/core/progress.h"

namespace photongate::detect {

struct DetectOptions {
    std::filesystem::path cube, output;
    int threads = 0;  // 0 = all cores
    // Keep the finished pulses in OUTPUT.resume while the run lasts (sim/core/journal.h), so
    // an interrupted run can be resumed; `resume` says what to do with a journal already there.
    bool journal = true;
    ResumeMode resume = ResumeMode::kStartOver;
};

struct DetectStats {
    uint64_t pulses = 0, pixels = 0, detections = 0;
    uint64_t resumed = 0;  // of `pulses`, those taken from a resume journal
    uint64_t by_label[kLabelCount] = {};
    uint64_t pixel_pulses_with_signal = 0, pixel_pulses_with_signal_detected = 0;
    uint64_t histograms = 0, waveforms = 0;
    double gate_s = 0.0;  // gate duration per pulse
    double wall_s = 0.0;
};

// Detects one pulse at a time: the detector model and its range calibration, built once for a
// cube's header. run_detect (cube file → detections file) and the in-memory survey (cube never
// written) both use it. detect() is const and thread-safe for distinct Pulse objects.
class PulseDetector {
  public:
    // One pulse's inputs (record, spans, background) and outputs, reused pulse after pulse.
    struct Pulse {
        sim::PulseRecord record;
        sim::PulseSpans spans;
        std::vector<float> background;
        std::vector<PixelInput> pixels;
        std::vector<Detection> detections;
        std::vector<std::vector<float>> waveforms;  // linear mode with waveform_output
        LinearScratch scratch;                      // linear mode working memory
        GeigerScratch geiger_scratch;               // Geiger mode working memory
        std::vector<uint8_t> hit;                   // pixels with a signal detection
        uint64_t with_signal = 0, detected = 0;     // pixels with signal; of those, detected
    };

    PulseDetector(const DetectorConfig& cfg, const sim::CubeHeader& header);
    ~PulseDetector();
    PulseDetector(const PulseDetector&) = delete;
    PulseDetector& operator=(const PulseDetector&) = delete;

    const RangeCalibration& calibration() const { return calibration_; }
    void detect(Pulse& pulse) const;

  private:
    void build_inputs(Pulse& pulse) const;
    DetectorConfig cfg_;
    sim::CubeHeader header_;
    RangeCalibration calibration_;
    // The model of the configured mode (one alternative per DetectorConfig alternative):
    // detect() dispatches on it with std::visit, so a new mode adds an alternative here and
    // its detect_with overload in detect_stage.cpp.
    std::variant<GeigerApd, LinearApd> model_;
};

DetectStats run_detect(const DetectorConfig& cfg, const std::string& detector_json,
                       const DetectOptions& opt, Progress& progress);

}  // namespace photongate::detect
