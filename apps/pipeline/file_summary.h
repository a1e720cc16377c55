// What `photongate info` says about a file, as data: a cube's shape, gate, counts, arrival
// times, track, footprint and background; a detections file's labels, detection probability,
// false-alarm rate and range calibration; a LAS file's header, CRS, bounds, classes and returns.
// Each summary is computed by one streamed pass over the file (memory does not grow with its
// pulses or points) and rendered as JSON or as text; the command only picks and prints.
#pragma once

#include <cstdint>
#include <functional>
#include <glm/vec3.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "detect/range_calibration.h"
#include "products/las_io.h"
#include "sim/core/moments.h"
#include "sim/sim_records.h"

namespace photongate::app {

// Count-weighted arrival statistics of one pulse's spans (bin centres; mean relative to the
// emission, `gate_start_s` being the pulse's gate start). Pooled in bin units with
// WeightedMoments, so a narrow return far from the emission keeps its spread.
struct ArrivalStats {
    double total = 0, mean_s = 0, std_s = 0;
};
ArrivalStats arrival_stats(const sim::PulseSpans& s, double gate_start_s, double delta_s);

// One pulse as the cube summary sees it.
struct CubePulse {
    uint64_t index = 0;
    double emission_time_s = 0;
    ArrivalStats arrival;
    uint64_t spans = 0;
};
nlohmann::json to_json(const CubePulse& p);

struct CubeSummary {
    std::string path;
    sim::CubeHeader header;
    uint64_t pulses = 0, spans = 0, values = 0;
    WeightedMoments arrival;  // every pulse's return pooled
    double t_begin_s = 0, t_end_s = 0;
    int32_t flight_lines = 0;
    glm::dvec3 platform_min_enu{1e300}, platform_max_enu{-1e300};
    double gate_start_min_s = 1e300, gate_start_max_s = -1e300;
    // Each pulse's count-weighted return placed along the receiver's optical axis at c·t/2
    // (co-axial approximation); absent when no pulse has counts.
    std::optional<std::pair<glm::dvec3, glm::dvec3>> footprint_enu;
    // Passive (solar) background per pixel-pulse.
    double background_mean_hz = 0, background_max_hz = 0;
    uint64_t background_lit = 0, background_n = 0;
    // Σ total·variance of each pulse's own arrival (the pooled spread also holds the spread of
    // the pulses' means, which a scan over relief makes large).
    double within_variance_weighted = 0;
    // Whether the bins resolve the returns' spread: the emitted pulse is at least two bins wide
    // (σ ≥ Δ/2: the bin-centre variance is σ² + Δ²/12 to under 1 %), or the returns themselves
    // spread over more than a bin each (a pulse-weighted within-pulse spread ≥ Δ: footprints on
    // slopes). Otherwise a return falls in one or two bins and its bin-centre spread (0 to Δ/2,
    // as the return straddles a bin edge or not) says only that it is narrower than a bin.
    bool arrival_spread_resolved() const;
    bool pulse_spread_resolved(const CubePulse& p) const;
};
// Reads the cube pulse by pulse; `each` (optional) sees every pulse in order as it is read.
CubeSummary summarize_cube(const std::string& path,
                           const std::function<void(const CubePulse&)>& each = {});
// The summary's object, without the per-pulse list.
nlohmann::json to_json(const CubeSummary& s);
// The text description; `listed` are the pulses to tabulate (the first ones: the rest are
// counted in a last line).
std::string to_text(const CubeSummary& s, const std::vector<CubePulse>& listed);

struct DetectionsSummary {
    std::string path, mode, detector_json;
    sim::CubeHeader header;
    uint64_t detections = 0, max_returns = 0;
    std::vector<std::pair<std::string, uint64_t>> by_label;  // every label, in label order
    uint64_t noise = 0;                                      // detections not labelled signal
    uint64_t pixel_pulses_with_signal = 0;
    double detection_probability = 0, false_alarm_rate_hz = 0;
    detect::RangeCalibration calibration;
};
DetectionsSummary summarize_detections(const std::string& path);
nlohmann::json to_json(const DetectionsSummary& s);
std::string to_text(const DetectionsSummary& s);

// A LAS (or LAZ) file's header and one pass over its points.
struct LasSummary {
    std::string path;
    products::LasHeader header;
    uint64_t points_read = 0;
    glm::dvec3 min{0.0}, max{0.0};  // of the points read, in file units
    std::map<int, uint64_t> classes, returns;
};
LasSummary summarize_las(const std::string& path);
nlohmann::json to_json(const LasSummary& s);
std::string to_text(const LasSummary& s);

}  // namespace photongate::app
