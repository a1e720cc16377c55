// LAS point clouds (ASPRS LAS 1.4 R15): a streaming reader for LAS 1.0-1.4 and point formats
// 0-10, and a writer for LAS 1.4 (formats 6, 7, 8) and LAS 1.2 (formats 0-3), written by hand
// because Debian 12 packages no LAS library. CRSs (WKT or GeoTIFF keys) are interpreted by
// products/raster_io (GDAL/OSR). LAZ is read through products/laz_io (laz-perf).
//
// Coordinates stay in the file's CRS and units (feet in autzen_trim.las): LasHeader::crs gives
// the horizontal and vertical unit sizes for converting to metres.
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <glm/vec3.hpp>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "products/raster_io.h"
#include "sim/core/interrupt.h"

namespace photongate::products {

inline constexpr int kLasMaxPointFormat = 10;

// Bytes of a point record of `format` without extra bytes (R15 Tables 7-17); 0 if unknown.
uint16_t las_point_format_size(int format);
bool las_format_has_gps_time(int format);
bool las_format_has_rgb(int format);
bool las_format_has_nir(int format);
bool las_format_has_wave_packet(int format);

// The meaning of LasPoint::gps_time_s (global encoding bit 0).
enum class GpsTimeType : uint8_t {
    kWeekSeconds,       // seconds since the start of the GPS week
    kAdjustedStandard,  // GPS time (s since 1980-01-06) minus 1e9 s
};

// The waveform packet fields of point formats 4, 5, 9 and 10 (R15 Table 12), kept as stored.
struct LasWavePacket {
    uint8_t descriptor_index = 0;
    uint64_t data_offset_bytes = 0;  // into the waveform data (header or external file)
    uint32_t data_size_bytes = 0;
    float return_location_ps = 0.0f;        // from the first digitised sample, ps
    float dx = 0.0f, dy = 0.0f, dz = 0.0f;  // parametric line direction, file units per ps
};

// One point record, decoded. Aggregate; no heap memory. Fields a point format does not store
// are zero. The extra bytes of a record travel separately (LasReader::read, LasWriter::write).
struct LasPoint {
    double x = 0.0, y = 0.0, z = 0.0;  // X·scale + offset: CRS coordinates in the file's units
    double gps_time_s = 0.0;           // kind given by LasHeader::gps_time_type()
    // From nadir, positive to the right of the flight direction (LAS convention). Formats 0-5
    // store whole degrees (-90..90), formats 6-10 steps of 0.006 deg (-30000..30000); both
    // convert back to the stored integer exactly.
    double scan_angle_rad = 0.0;
    uint16_t intensity = 0;
    uint16_t red = 0, green = 0, blue = 0, nir = 0;
    uint16_t point_source_id = 0;   // flight line
    uint8_t return_number = 0;      // 1-based; at most 7 (formats 0-5) or 15 (formats 6-10)
    uint8_t number_of_returns = 0;  // same ranges
    uint8_t classification = 0;     // ASPRS class; 0-31 in formats 0-5
    uint8_t user_data = 0;
    uint8_t scanner_channel = 0;  // 0-3, formats 6-10
    bool scan_direction = false;  // true: scanner mirror moving + (left to right)
    bool edge_of_flight_line = false;
    bool synthetic = false, key_point = false, withheld = false;
    bool overlap = false;  // formats 6-10 (older formats mark overlap with class 12)
    LasWavePacket wave;    // formats 4, 5, 9, 10
};

// Data types of an extra-bytes field (R15 Table 24). Deprecated array types 11-30 are read as
// their base type with `elements` = 2 or 3.
enum class ExtraBytesType : uint8_t {
    kUndocumented = 0,
    kUint8,
    kInt8,
    kUint16,
    kInt16,
    kUint32,
    kInt32,
    kUint64,
    kInt64,
    kFloat,
    kDouble,
};

// One field of the per-point extra bytes, as described by the LASF_Spec record 4 VLR.
struct ExtraBytesField {
    std::string name;         // at most 32 characters, e.g. "truth_label"
    std::string description;  // at most 32 characters
    ExtraBytesType type = ExtraBytesType::kUint8;
    uint8_t elements = 1;            // 1; 2 or 3 for deprecated array types
    uint16_t undocumented_size = 0;  // bytes, for kUndocumented only
    std::optional<double> scale;     // value = raw · scale + offset (all elements)
    std::optional<double> offset;
    std::optional<double> no_data;  // raw value meaning "no data"
    uint16_t byte_offset = 0;       // within a point's extra bytes; set by reader and writer

    uint16_t size_bytes() const;
};

// The scaled value of `element` of `field` in one point's extra bytes.
double extra_bytes_value(const ExtraBytesField& field, std::span<const uint8_t> extra,
                         int element = 0);
// Stores `value` (scaled: raw = (value − offset) / scale, rounded for integer types). Returns
// false, leaving `extra` unchanged, if the raw value does not fit the type.
[[nodiscard]] bool set_extra_bytes_value(const ExtraBytesField& field, double value,
                                         std::span<uint8_t> extra, int element = 0);

// A variable-length record (or, `extended`, an EVLR of LAS 1.4) as found in the file.
struct LasVlr {
    std::string user_id;
    uint16_t record_id = 0;
    std::string description;
    bool extended = false;
    uint64_t data_offset = 0;  // file position of its data, bytes
    uint64_t data_size = 0;    // bytes
    // The data. Always loaded for VLRs (at most 64 KiB each); for EVLRs only when the user id is
    // LASF_Projection or LASF_Spec (others may be gigabytes of waveforms).
    std::vector<uint8_t> data;
};

// The public header block and what the VLRs say. Plain data.
struct LasHeader {
    uint8_t version_major = 1, version_minor = 4;
    uint16_t file_source_id = 0;
    uint16_t global_encoding = 0;  // bit 0 GPS time type, bit 4 WKT CRS (LAS 1.4)
    std::array<uint8_t, 16> project_guid{};
    std::string system_identifier, generating_software;
    uint16_t creation_day_of_year = 0, creation_year = 0;  // 0 = not given
    uint16_t header_size = 0;                              // bytes
    uint32_t offset_to_point_data = 0;                     // bytes
    uint32_t number_of_vlrs = 0;
    uint8_t point_format = 0;
    uint16_t point_record_length = 0;  // bytes, ≥ las_point_format_size(point_format)
    uint64_t point_count = 0;          // 64-bit count of LAS 1.4 (legacy count if that is 0)
    uint32_t legacy_point_count = 0;
    std::array<uint64_t, 15> points_by_return{};  // [0] = first returns
    glm::dvec3 scale{0.01}, offset{0.0};          // file units per integer step; file units
    glm::dvec3 min{0.0}, max{0.0};                // bounds from the header, file units
    uint64_t waveform_data_start = 0;             // LAS 1.3+, bytes
    uint64_t first_evlr_offset = 0;               // LAS 1.4, bytes
    uint32_t number_of_evlrs = 0;
    std::vector<LasVlr> vlrs, evlrs;
    // Extra bytes per record (point_record_length − format size) and the fields the extra-bytes
    // VLR describes in them (possibly fewer bytes than extra_bytes_size).
    uint16_t extra_bytes_size = 0;
    std::vector<ExtraBytesField> extra_fields;
    // CRS from (in this order) an LASF_Projection WKT record (VLR or EVLR), LASF_Projection
    // GeoTIFF keys, a liblas WKT VLR. Empty if none. Without a vertical CRS or
    // VerticalUnitsGeoKey, Z is taken to be in the horizontal unit (crs.vertical_unit_assumed).
    CrsInfo crs;
    std::string crs_source;  // "LASF_Projection 2112 WKT", "LASF_Projection GeoTIFF keys", ...

    GpsTimeType gps_time_type() const {
        return (global_encoding & 1u) ? GpsTimeType::kAdjustedStandard : GpsTimeType::kWeekSeconds;
    }
    const ExtraBytesField* extra_field(std::string_view name) const;
    const LasVlr* find_vlr(std::string_view user_id, uint16_t record_id) const;  // VLRs, EVLRs
};

// Streams the points of a LAS file. The constructor reads and checks the header, VLRs, EVLRs
// and CRS against the file size before anything is allocated; any inconsistency is an InputError
// naming the file and the field. Not thread-safe; one reader per thread.
class LasReader {
  public:
    explicit LasReader(const std::filesystem::path& path);
    ~LasReader();
    LasReader(const LasReader&) = delete;
    LasReader& operator=(const LasReader&) = delete;

    const LasHeader& header() const { return header_; }
    // Reads the next point into `p`; false after the last. `extra` is empty or exactly
    // header().extra_bytes_size bytes long and receives the record's extra bytes.
    bool read(LasPoint& p, std::span<uint8_t> extra = {});
    // Reads the remaining points. If `extra` is given it receives their extra bytes, one block
    // of header().extra_bytes_size bytes per point.
    std::vector<LasPoint> read_all(std::vector<uint8_t>* extra = nullptr);
    uint64_t points_read() const { return points_read_; }

  private:
    void fill_buffer();

    std::string name_;
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> file_;
    LasHeader header_;
    std::vector<uint8_t> buffer_;  // whole records
    size_t buffer_pos_ = 0, buffer_end_ = 0;
    uint64_t points_read_ = 0;
};

// How LasWriter lays out a file. Every choice is explicit so two runs give identical bytes.
struct LasWriteOptions {
    uint8_t version_minor = 4;  // 4: LAS 1.4 with formats 6, 7, 8; 2: LAS 1.2 with formats 0-3
    uint8_t point_format = 6;
    // Stored integers are round((v − offset) / scale); each must fit int32, so pick the offset
    // near the data (UTM northings need one at 0.001 m steps).
    glm::dvec3 scale{0.001}, offset{0.0};
    // WKT (any version) or "EPSG:n"; "" = no CRS. Written as an LASF_Projection 2112 OGC WKT1
    // VLR; LAS 1.2 files also get GeoTIFF keys (ProjectedCSTypeGeoKey or GeographicTypeGeoKey)
    // when the horizontal CRS has an EPSG code, for readers that know only keys.
    std::string crs;
    GpsTimeType gps_time_type = GpsTimeType::kWeekSeconds;
    std::string system_identifier = "photongate";
    std::string generating_software = "photongate";
    uint16_t file_source_id = 0;
    uint16_t creation_day_of_year = 0, creation_year = 0;  // 0 = not given
    // Per-point extra fields, laid out in this order (byte_offset is assigned by the writer) and
    // described by a LASF_Spec record 4 VLR.
    std::vector<ExtraBytesField> extra_fields;
    // Further VLRs written as given (user_id ≤ 16 characters, description ≤ 32, data ≤ 65535
    // bytes), after the CRS and extra-bytes records; e.g. photongate's processing record.
    std::vector<LasVlr> extra_vlrs;
};

// Writes a LAS file point by point. The file is written as PATH.partial; finish() fills in the
// counts, returns histogram and bounds and renames it to PATH. A writer destroyed without
// finish() deletes the partial file. Not thread-safe.
// photongate writes LAS only: a name ending in .laz (any case) is refused, so a plain LAS file
// never sits under a LAZ name. Throws InputError.
void check_las_output_name(const std::filesystem::path& path);

class LasWriter {
  public:
    LasWriter(const std::filesystem::path& path, const LasWriteOptions& options);
    ~LasWriter();
    LasWriter(const LasWriter&) = delete;
    LasWriter& operator=(const LasWriter&) = delete;

    // The header as it will be written (extra_fields with their byte offsets, crs, sizes).
    const LasHeader& header() const { return header_; }
    // `extra` is empty (zeros are written) or exactly header().extra_bytes_size bytes. A value
    // that does not fit the format (coordinate outside int32 after scale/offset, return number
    // above 7 in LAS 1.2, ...) is an InputError naming the file, the point and the field.
    void write(const LasPoint& p, std::span<const uint8_t> extra = {});
    void finish();
    uint64_t points_written() const { return header_.point_count; }

  private:
    void flush();
    [[noreturn]] void fail_point(std::string_view field, const std::string& problem) const;

    std::filesystem::path final_path_, partial_path_;
    PartialFile partial_guard_{partial_path_};  // removed if the process is interrupted
    std::string name_;
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> file_;
    LasHeader header_;
    std::vector<uint8_t> buffer_;
    bool any_point_ = false, finished_ = false;
};

}  // namespace photongate::products
