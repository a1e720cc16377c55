// The LAS public header block, the VLRs and EVLRs, and the CRS they carry (WKT or GeoTIFF keys,
// interpreted by products/raster_io). Part of products/las_io.h.
#pragma once

#include <array>
#include <cstdint>
#include <glm/vec3.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "products/las_extra_bytes.h"
#include "products/las_point.h"
#include "products/raster_io.h"

namespace photongate::products {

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
}  // namespace photongate::products
