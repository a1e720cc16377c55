// photongate survey: simulate → detect → points in one pass, with no cube and no detections
// file. Each pulse is detected right after it is simulated, on the same worker; the detections
// stay in memory (with the pulse records georeferencing needs) and the points stage writes the
// LAS file from them. For studies that need only the point cloud; `photongate run` keeps every
// stage's file for re-use and for the error budget.
#pragma once

#include <string>

#include "detect/detector.h"
#include "products/points_stage.h"
#include "sim/core/progress.h"
#include "sim/sim_config.h"
#include "sim/sim_stage.h"

namespace photongate::app {

struct SurveyStats {
    sim::SimulateStats simulate;
    uint64_t detections = 0;
    double detect_thread_s = 0;  // detection inside the simulate workers, thread-seconds
    products::PointsStats points;
    double wall_s = 0, simulate_detect_wall_s = 0;
};

// Throws ConfigError for detector options that need a detections file (Geiger accumulation
// histograms, linear waveform output) before anything runs.
SurveyStats run_survey(const sim::SimConfig& sim, const std::string& scene_json,
                       const detect::DetectorConfig& detector, const std::string& detector_json,
                       products::PointsOptions points, int threads, Progress& progress);

}  // namespace photongate::app
