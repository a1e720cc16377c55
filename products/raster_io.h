// The products stage's one GDAL/OSR wrapper (STYLE §1). So far it interprets coordinate
// reference systems for the LAS reader and writer: OGC WKT or GeoTIFF keys in, a CrsInfo
// (normalised WKT, EPSG codes, linear units) out. No GDAL type appears in this header.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "sim/core/enum_names.h"

namespace photongate::products {

// A CRS's unit along one axis group. Only these three linear units occur in the lidar data we
// read; any other linear unit is kOther (its size is still in CrsInfo::*_unit_m).
enum class CrsUnit : uint8_t { kUnknown, kMetre, kFoot, kUsSurveyFoot, kDegree, kOther };
// Foot is the international foot (0.3048 m), US survey foot 1200/3937 m.
inline constexpr EnumNames<CrsUnit, 6> kCrsUnitNames{
    {"unknown", "metre", "foot", "us_survey_foot", "degree", "other"}};
inline const char* crs_unit_name(CrsUnit unit) {
    return kCrsUnitNames.name(unit);
}
// The unit of a linear unit size in metres: 1 → kMetre, 0.3048 → kFoot, 1200/3937 →
// kUsSurveyFoot (relative tolerance 1e-9), anything else → kOther.
CrsUnit linear_unit_from_size(double metres_per_unit);

// What photongate needs to know about a CRS. Plain data; copyable; no GDAL types.
struct CrsInfo {
    std::string wkt;                     // OGC WKT1 as exported by OSR; "" = no CRS
    std::optional<int> epsg;             // EPSG code of the whole CRS, if OSR identifies one
    std::optional<int> horizontal_epsg;  // of the projected or geographic part
    std::optional<int> vertical_epsg;    // of the vertical part of a compound CRS
    bool projected = false;              // the horizontal part is a projected CRS
    bool geocentric = false;             // an Earth-centred X, Y, Z CRS (EPSG:4978)
    CrsUnit horizontal_unit = CrsUnit::kUnknown;
    double horizontal_unit_m = 0.0;  // metres per horizontal unit; 0 if not linear
    CrsUnit vertical_unit = CrsUnit::kUnknown;
    double vertical_unit_m = 0.0;  // metres per vertical unit; 0 if unknown
    // True when the CRS has no vertical part (nor a GeoTIFF VerticalUnitsGeoKey), so the
    // vertical unit was taken to be the horizontal linear unit (metre for a geographic CRS).
    // LAS files such as autzen_trim.las store Z in the horizontal unit without saying so.
    bool vertical_unit_assumed = false;

    bool empty() const { return wkt.empty(); }
};

// Parses OGC WKT (version 1, ESRI flavour or 2) read from `file`. Never opens files or the
// network. Throws InputError naming `file` and `field` when OSR cannot parse it.
CrsInfo crs_from_wkt(std::string_view wkt, const std::string& file, std::string_view field);

// Parses a CRS given by the user or a config: WKT or an authority code such as "EPSG:26910"
// (no file or network access). Throws InputError naming `file` and `field` if invalid.
CrsInfo crs_from_definition(std::string_view definition, const std::string& file,
                            std::string_view field);

// Builds the CRS described by GeoTIFF keys (GeoKeyDirectoryTag 34735, GeoDoubleParamsTag 34736,
// GeoAsciiParamsTag 34737, as stored in LAS VLRs) with GDAL's own GeoTIFF key reader, so
// user-defined projections (e.g. autzen_trim.las's Lambert conformal conic in feet) are handled
// exactly as in a GeoTIFF. VerticalUnitsGeoKey (4099) gives the vertical unit when the keys have
// no vertical CRS. Throws InputError naming `file` and the key when the keys are inconsistent.
// An empty CrsInfo means the keys describe no CRS GDAL knows.
CrsInfo crs_from_geotiff_keys(std::span<const uint16_t> directory, std::span<const double> doubles,
                              std::string_view ascii, const std::string& file);

}  // namespace photongate::products
