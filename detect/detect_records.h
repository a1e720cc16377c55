// What the detect stage writes: one record per detection, and the detections file (HDF5,
// DESIGN §6): /detections/* per record, /pulses/* copied from the cube, root attributes of the
// cube plus the detector's. products/ may include this header.
#pragma once

#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "detect/range_calibration.h"
#include "sim/core/enum_names.h"
#include "sim/core/interrupt.h"
#include "sim/sim_records.h"

namespace photongate::detect {

inline constexpr const char* kDetectionsFormat = "photongate-detections";
inline constexpr int64_t kDetectionsFormatVersion = 1;

// What caused a detection (the truth label). Values are fixed by DESIGN §6; kThermal is
// photongate's addition for linear-mode threshold crossings caused by amplifier noise alone.
enum class Label : uint8_t {
    kSignal = 0,
    kBackground = 1,
    kDark = 2,
    kCrosstalk = 3,
    kAfterpulse = 4,
    kThermal = 5
};
inline constexpr int kLabelCount = 6;
inline constexpr EnumNames<Label, kLabelCount> kLabelNames{
    {"signal", "background", "dark", "crosstalk", "afterpulse", "thermal"}};
inline const char* label_name(Label l) {
    return kLabelNames.name(l);
}

// One detection. Aggregate; times relative to the pulse's emission.
struct Detection {
    uint32_t pulse = 0, row = 0, col = 0;
    double time_s = 0.0;  // after emission (pulse peak), s
    float amplitude =
        0.0f;  // Geiger: 1 (an avalanche); linear: peak height above baseline, electrons
    uint8_t return_number = 1;  // 1-based, in time order within its pixel and pulse
    uint8_t return_count = 1;   // detections of its pixel in this pulse
    Label label = Label::kSignal;
    // Linear: time over threshold, from the interpolated leading to the interpolated trailing
    // crossing of the threshold, s (the walk table's width term). NaN = unknown: Geiger mode, a
    // run cut by the gate, a file written before the column.
    float width_s = std::numeric_limits<float>::quiet_NaN();
};

// Writes a detections file pulse by pulse (PATH.partial, renamed by finish(); deleted if the
// writer is destroyed unfinished). Not thread-safe.
class DetectionsWriter {
  public:
    // `los_rx` is the cube's pixel line-of-sight table (copied for georeferencing).
    DetectionsWriter(const std::filesystem::path& path, const sim::CubeHeader& cube,
                     const std::vector<glm::dvec3>& los_rx, const std::string& mode,
                     const std::string& detector_json, uint64_t seed);
    ~DetectionsWriter();
    DetectionsWriter(const DetectionsWriter&) = delete;
    DetectionsWriter& operator=(const DetectionsWriter&) = delete;
    // `record.index` must be the next pulse.
    void write_pulse(sim::PulseRecord record, std::span<const Detection> detections,
                     std::span<const float> background_rate_hz);
    // Multi-pulse accumulation: one histogram [rows][cols][n_bins] of fire counts per group.
    void write_histogram(uint64_t first_pulse, uint64_t pulses,
                         std::span<const uint32_t> histogram);
    // Optional full waveforms (linear mode): one row of samples per (pulse, pixel).
    void write_waveform(uint32_t pulse, uint32_t row, uint32_t col, double start_s, double period_s,
                        std::span<const float> samples);
    // How many pixel-pulses had expected signal, and how many of those got a signal detection
    // (for the detection probability in `photongate info`). Accumulated; written by finish().
    void add_signal_counts(uint64_t with_signal, uint64_t detected) {
        with_signal_ += with_signal, detected_ += detected;
    }
    // The receiver's range calibration (/calibration), once.
    void write_calibration(const RangeCalibration& c);
    void finish();
    uint64_t detections_written() const { return detections_; }

  private:
    void flush();
    struct Impl;
    std::unique_ptr<Impl> impl_;
    std::filesystem::path final_path_, partial_path_;
    PartialFile partial_guard_{partial_path_};  // removed if the process is interrupted
    sim::CubeHeader cube_;
    uint64_t pulses_ = 0, detections_ = 0, groups_ = 0, with_signal_ = 0, detected_ = 0;
    bool finished_ = false;
};

// Which /pulses/* columns DetectionsReader loads into pulses().
enum class PulseColumns {
    kAll,
    // emission_time_s, mount_angles_rad, reported_position_enu, reported_q_enu_from_body,
    // flight_line, span_start, span_count: what georeferencing with the reported trajectory and
    // a LAS point need. The other PulseRecord fields keep their defaults (a third of the
    // table's bytes to inflate).
    kGeoreferencing,
};

// Reads a detections file (all records at once; they are small). Not thread-safe. Or holds
// detections made in memory (the survey, which writes no file): the same content, appended
// pulse by pulse in order, with the pulses' background rates.
class DetectionsReader {
  public:
    explicit DetectionsReader(const std::filesystem::path& path,
                              PulseColumns columns = PulseColumns::kAll);
    DetectionsReader(sim::CubeHeader cube, std::string mode, std::string detector_json,
                     std::vector<glm::dvec3> los_rx, RangeCalibration calibration);
    ~DetectionsReader();
    // In memory: pulse r (r.index must be the next one) and its detections, as the writer would
    // store them (span_start / span_count point into detections()).
    void append(sim::PulseRecord r, std::span<const Detection> detections,
                std::span<const float> background, uint64_t with_signal,
                uint64_t with_signal_detected);
    // In memory: room for this many pulses (their records, backgrounds and about one
    // detection each), so appending does not move what is already held. When the detections
    // outgrow that, room is made for all the pulses at the mean count so far (plus 1/8, once 64
    // pulses have been seen), or twice the room, whichever is more: few moves, each of which
    // copies everything held (a Geiger array gives hundreds of detections a pulse).
    void reserve(uint64_t pulses);
    bool in_memory() const { return in_memory_; }
    // In memory: rows·cols passive background rates per pulse, pulse-major (empty for files).
    const std::vector<float>& background_rate_hz() const { return background_; }
    const sim::CubeHeader& cube_header() const { return cube_; }
    const std::string& mode() const { return mode_; }
    const std::string& detector_json() const { return detector_json_; }
    const std::vector<sim::PulseRecord>& pulses() const { return pulses_; }
    const std::vector<Detection>& detections() const { return detections_; }
    // Pixel line of sight in the receiver frame (rows·cols unit vectors, row-major).
    const std::vector<glm::dvec3>& los_rx() const { return los_rx_; }
    // Expected signal photons per (pulse, pixel) had any signal: how many pixel-pulses could
    // detect signal (for the detection probability), stored by the writer.
    uint64_t pixel_pulses_with_signal() const { return with_signal_; }
    uint64_t pixel_pulses_with_signal_detected() const { return with_signal_detected_; }
    // The receiver's range calibration; "none" for files written before it existed.
    const RangeCalibration& calibration() const { return calibration_; }

  private:
    sim::CubeHeader cube_;
    std::string mode_, detector_json_;
    std::vector<sim::PulseRecord> pulses_;
    std::vector<Detection> detections_;
    std::vector<glm::dvec3> los_rx_;
    uint64_t with_signal_ = 0, with_signal_detected_ = 0;
    RangeCalibration calibration_;
    bool in_memory_ = false;
    uint64_t reserved_pulses_ = 0;
    std::vector<float> background_;
};

}  // namespace photongate::detect
