// What the simulate stage hands to later stages: the per-pulse record and the cube file
// (DESIGN §5). The cube schema table below is the single description of the file: the writer,
// the reader, `photongate info` and docs/cube.md follow it. detect/ and products/ may include
// this header (and sim/core) but nothing else of sim/.
#pragma once

#include <cstdint>
#include <filesystem>
#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "sim/core/h5.h"

namespace photongate::sim {

class PrecompressedChunks;
class ChunkFileWriter;

inline constexpr const char* kCubeFormat = "photongate-cube";
inline constexpr int64_t kCubeFormatVersion = 1;

// One emitted pulse: when, and where everything was (true poses, ENU).
struct PulseRecord {
    uint64_t index = 0;                      // 0-based over the whole run
    uint32_t task = 0;                       // which task window
    double emission_time_s = 0.0;            // trajectory time axis (e.g. GPS seconds of week)
    double gate_start_s = 0.0;               // after emission
    glm::dvec3 platform_position_enu{0};     // body origin, m (true)
    glm::dquat q_enu_from_body{1, 0, 0, 0};  // true attitude
    glm::dvec3 reported_position_enu{0};     // what the GNSS/INS reports (georeferencing uses it)
    glm::dquat reported_q_enu_from_body{1, 0, 0, 0};
    int32_t flight_line = -1;           // generated flight line, −1 if none
    glm::dvec3 mount_angles_rad{0};     // about body x, y, z (scan_pattern.h)
    glm::dvec3 source_position_enu{0};  // m
    glm::dquat q_enu_from_src{1, 0, 0, 0};
    glm::dvec3 receiver_position_enu{0};  // m
    glm::dquat q_enu_from_rx{1, 0, 0, 0};
    double total_counts = 0.0;  // Σ of the pulse's cube values (photons)
    // The pulse's rows of the file's record table: spans in a cube, detections in a
    // detections file.
    uint64_t span_start = 0, span_count = 0;
};

// Writes the per-pulse table (/pulses/*, names in cube_schema()) of a cube or a detections
// file in pulse order, chunk by chunk (chunked_column.h: compressed on the TBB workers, the
// same bytes for any thread count). Not thread-safe. Its columns are numbered from
// `column_base` for PrecompressedChunks.
class PulseTableWriter {
  public:
    PulseTableWriter();
    PulseTableWriter(h5::Location group, uint32_t rows, uint32_t cols,
                     const PrecompressedChunks* pre = nullptr, int column_base = 0);
    // An MPI rank's share starting at pulse `first_pulse`: compresses the chunks that lie
    // wholly inside it into `chunks` (for the merging writer's PrecompressedChunks).
    PulseTableWriter(ChunkFileWriter& chunks, uint32_t rows, uint32_t cols, uint64_t first_pulse,
                     int column_base);
    ~PulseTableWriter();
    PulseTableWriter(PulseTableWriter&&) noexcept;
    PulseTableWriter& operator=(PulseTableWriter&&) noexcept;
    void append(const PulseRecord& r, std::span<const float> background_rate_hz);
    // Writes the last chunks; once, after the last pulse.
    void finish();

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Checks a record's geometry as read from a file (positions finite, rotation quaternions of
// norm 1 within 1e-3) and a pixel line of sight (finite, norm 1 within 1e-3): garbage there
// would georeference every point to nowhere. Throws InputError naming the file and record.
void check_pulse_geometry(const std::string& file, const PulseRecord& r);
void check_line_of_sight(const std::string& file, size_t pixel, const glm::dvec3& los);

// Checks that every /pulses/* dataset of a file has n_pulses rows of the schema's width.
void check_pulse_table(const h5::Location& file, uint64_t n_pulses);
// Rows [first, first + count) of /pulses/* (after check_pulse_table), each record's geometry
// checked (check_pulse_geometry).
std::vector<PulseRecord> read_pulse_rows(const h5::Location& file, uint64_t first, uint64_t count);
// Reads /pulses/* of a file with n_pulses pulses, checking every dataset's length.
std::vector<PulseRecord> read_pulse_table(const h5::Location& file, uint64_t n_pulses);

// One row of the cube schema: a dataset or attribute, its type, unit, frame and meaning.
struct CubeField {
    const char* path;
    const char* type;
    const char* unit;
    const char* meaning;
};
// The cube schema (DESIGN §5 names plus photongate's additions).
const std::vector<CubeField>& cube_schema();

// Root attributes of a cube.
struct CubeHeader {
    int64_t format_version = kCubeFormatVersion;
    uint32_t rows = 0, cols = 0, n_bins = 0;
    uint64_t n_pulses = 0;
    double gate_start_s = 0, gate_stop_s = 0, gate_delta_s = 0;
    double wavelength_m = 0;
    std::string pulse_shape;
    double pulse_fwhm_s = 0, pulse_sigma_s = 0;
    // The emitted pulse's normalised cumulative energy at pulse_cdf_t_s (after its peak, s;
    // increasing), linear in between, 0 before and 1 after: the T0 reference of the receiver
    // calibration (detect/range_calibration.h). Empty in cubes written before it existed.
    std::vector<double> pulse_cdf_t_s, pulse_cdf;
    double ifov_x_rad = 0, ifov_y_rad = 0;
    double aperture_diameter_m = 0, optics_transmission = 0;
    double pulse_energy_j = 0, photons_per_pulse_emitted = 0;
    double divergence_rad = 0;
    std::string beam_profile;
    double origin_lat_deg = 0, origin_lon_deg = 0, origin_h_m = 0;
    std::string crs_wkt;
    std::string gate_mode;  // "fixed" or "range_tracking"
    std::string motion;     // "static", "flight_lines" or "trajectory"
    std::string mount;      // "static", "sinusoidal", "triangle", "conical"
    glm::dvec3 lever_arm_body_m{0};
    glm::dquat q_body_from_boresight{1, 0, 0, 0};
    glm::dvec3 source_position_instr_m{0}, receiver_position_instr_m{0};
    glm::dquat q_instr_from_src{1, 0, 0, 0}, q_instr_from_rx{1, 0, 0, 0};
    uint64_t seed = 0, photons_per_pulse_modeled = 0;
    std::string config_json;
    std::string software_version;
};

// Writes the root attributes shared by cube and detections files (shape, gate, source,
// receiver, mounting, origin, CRS, seed, resolved config); n_pulses is written as 0.
void write_common_attributes(h5::Location& file, const CubeHeader& header);
// Reads the root attributes shared by cube and detections files (the format name and
// version are the caller's to check).
CubeHeader read_common_attributes(const h5::Location& file);

// The sparse spans of one pulse, with values contiguous.
struct PulseSpans {
    std::vector<uint32_t> row, col, first_bin, length;
    std::vector<uint64_t> offset;  // into values (local to this pulse)
    std::vector<float> values;
};

// Reads a cube file. Opening checks the format and every fixed dataset; an inconsistent or
// truncated file is an InputError. Not thread-safe (one reader per thread).
// How a CubeReader holds the pulse table: all of it (pulses()), or streamed, a block of
// records at a time (record()), so that a reader going through the cube once (the detect
// stage) holds memory that does not grow with the number of pulses. Opening checks the whole
// table either way.
enum class PulseTable { kInMemory, kStreamed };

class CubeReader {
  public:
    explicit CubeReader(const std::filesystem::path& path,
                        PulseTable table = PulseTable::kInMemory);
    ~CubeReader();
    CubeReader(CubeReader&&) noexcept;
    const CubeHeader& header() const { return header_; }
    uint64_t pulse_count() const { return n_pulses_; }
    // Every record; kInMemory only (checked).
    const std::vector<PulseRecord>& pulses() const;
    // One record; with kStreamed the reference holds until the next record() or read_pulse().
    const PulseRecord& record(uint64_t pulse) const;
    // /pulses/background_rate_hz for one pulse: rows·cols photons/s.
    std::vector<float> background_rate_hz(uint64_t pulse) const;
    void read_pulse(uint64_t pulse, PulseSpans& out) const;
    // Pixel line of sight in the receiver frame (rows·cols unit vectors).
    const std::vector<glm::dvec3>& los_rx() const { return los_rx_; }
    const std::string& path() const { return path_; }

  private:
    void load_block(uint64_t pulse) const;  // the block of consecutive pulses from `pulse`
    struct Impl;
    std::unique_ptr<Impl> impl_;
    CubeHeader header_;
    PulseTable table_ = PulseTable::kInMemory;
    uint64_t n_pulses_ = 0;
    // kInMemory: every record; kStreamed: records [records_first_, + size) of the table.
    mutable std::vector<PulseRecord> pulses_;
    mutable uint64_t records_first_ = 0;
    std::vector<glm::dvec3> los_rx_;
    std::string path_;
};

}  // namespace photongate::sim
