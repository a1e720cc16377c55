// Writing LAS files point by point (LAS 1.4 formats 6-8, LAS 1.2 formats 0-3). Part of
// products/las_io.h.
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "products/las_header.h"
#include "products/las_point.h"
#include "sim/core/interrupt.h"

namespace photongate::products {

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
    LasFormatLimits limits_{};  // of header_.point_format, checked per point
    std::vector<uint8_t> buffer_;
    bool any_point_ = false, finished_ = false;
};
}  // namespace photongate::products
