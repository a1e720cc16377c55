#include "products/raster_io.h"

#include <cpl_conv.h>
#include <cpl_error.h>
#include <cpl_string.h>
#include <cpl_vsi.h>
#include <fmt/format.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <atomic>
#include <cctype>
#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <vector>

#include "products/raster_io_gdal.h"
#include "sim/core/error.h"
#include "sim/core/units.h"

namespace photongate::products {
namespace {

// GeoTIFF tag numbers and the keys read here (GeoTIFF 1.0 spec §6; OGC 19-008r4).
constexpr uint16_t kGeoKeyDirectoryTag = 34735;
constexpr uint16_t kGeoDoubleParamsTag = 34736;
constexpr uint16_t kGeoAsciiParamsTag = 34737;
constexpr uint16_t kVerticalUnitsGeoKey = 4099;
constexpr uint16_t kUserDefined = 32767;

constexpr double kUsSurveyFoot_m = 1200.0 / 3937.0;
constexpr double kFoot_m = 0.3048;

using gdal::QuietGdal;

std::optional<int> epsg_authority_of(const OGRSpatialReference& srs, const char* node) {
    const char* name = srs.GetAuthorityName(node);
    const char* code = srs.GetAuthorityCode(node);
    if (!name || !code || !EQUAL(name, "EPSG")) return std::nullopt;
    const int value = std::atoi(code);
    return value > 0 ? std::optional<int>(value) : std::nullopt;
}

// The EPSG code of `srs`: its own authority, else GDAL's AutoIdentifyEPSG (UTM, State Plane,
// common geographic CRSs), else the one proj.db candidate that OSR finds equivalent (IsSame) with
// confidence >= 70 %. Null when none or several fit.
std::optional<int> identify_epsg(const OGRSpatialReference& srs) {
    if (auto code = epsg_authority_of(srs, nullptr)) return code;
    OGRSpatialReference copy(srs);
    if (copy.AutoIdentifyEPSG() == OGRERR_NONE)
        if (auto code = epsg_authority_of(copy, nullptr)) return code;
    int n = 0;
    int* confidence = nullptr;
    OGRSpatialReferenceH* matches = srs.FindMatches(nullptr, &n, &confidence);
    std::optional<int> found;
    int equivalent = 0;
    for (int i = 0; i < n; ++i) {
        const OGRSpatialReference* m = OGRSpatialReference::FromHandle(matches[i]);
        if (confidence[i] < 70 || !m->IsSame(&srs)) continue;
        if (auto code = epsg_authority_of(*m, nullptr)) {
            found = code;
            ++equivalent;
        }
    }
    if (matches) OSRFreeSRSArray(matches);
    CPLFree(confidence);
    return equivalent == 1 ? found : std::nullopt;
}

std::optional<double> vertical_unit_size_from_code(uint16_t epsg_unit) {
    switch (epsg_unit) {
        case 9001:
            return 1.0;
        case 9002:
            return kFoot_m;
        case 9003:
            return kUsSurveyFoot_m;
        default:
            return std::nullopt;
    }
}

// Fills a CrsInfo from an OSR CRS. `vertical_unit_key`: VerticalUnitsGeoKey when the CRS came
// from GeoTIFF keys, used only if the CRS itself has no vertical part.
CrsInfo describe(const OGRSpatialReference& srs, std::optional<uint16_t> vertical_unit_key,
                 const std::string& file, std::string_view field) {
    CrsInfo out;
    char* wkt = nullptr;
    if (srs.exportToWkt(&wkt) != OGRERR_NONE || !wkt) {
        CPLFree(wkt);
        throw InputError(file, fmt::format("{}: the CRS cannot be written as OGC WKT1 ({})", field,
                                           QuietGdal::last_message()));
    }
    out.wkt = wkt;
    CPLFree(wkt);

    OGRSpatialReference horizontal(srs);
    if (srs.IsCompound()) horizontal.StripVertical();
    const bool has_horizontal = horizontal.IsProjected() || horizontal.IsGeographic() ||
                                horizontal.IsGeocentric() || horizontal.IsLocal();
    out.projected = horizontal.IsProjected();
    out.geocentric = horizontal.IsGeocentric();
    if (has_horizontal) out.horizontal_epsg = identify_epsg(horizontal);
    out.epsg = srs.IsCompound() ? identify_epsg(srs) : out.horizontal_epsg;

    if (horizontal.IsGeographic()) {
        const double rad = horizontal.GetAngularUnits();
        out.horizontal_unit =
            std::abs(rad - kDegToRad) < 1e-12 ? CrsUnit::kDegree : CrsUnit::kOther;
    } else if (has_horizontal) {
        out.horizontal_unit_m = horizontal.GetLinearUnits();
        out.horizontal_unit = linear_unit_from_size(out.horizontal_unit_m);
    }

    if (srs.IsVertical()) {
        out.vertical_unit_m = srs.GetTargetLinearUnits("VERT_CS");
        out.vertical_unit = linear_unit_from_size(out.vertical_unit_m);
        out.vertical_epsg = epsg_authority_of(srs, "VERT_CS");
    } else if (auto size = vertical_unit_key ? vertical_unit_size_from_code(*vertical_unit_key)
                                             : std::nullopt) {
        out.vertical_unit_m = *size;
        out.vertical_unit = linear_unit_from_size(*size);
    } else if (has_horizontal) {
        out.vertical_unit_assumed = true;
        out.vertical_unit_m = out.horizontal_unit_m > 0.0 ? out.horizontal_unit_m : 1.0;
        out.vertical_unit = linear_unit_from_size(out.vertical_unit_m);
    }
    return out;
}

void ensure_gdal_registered() {
    static std::once_flag once;
    std::call_once(once, [] { GDALAllRegister(); });
}

// A one-pixel little-endian baseline TIFF carrying only the three GeoTIFF tags, so that GDAL's
// GTiff driver (libgeotiff inside) turns the keys into a CRS (TIFF 6.0 §2 for the layout).
std::vector<uint8_t> geokeys_tiff(std::span<const uint16_t> directory,
                                  std::span<const double> doubles, std::string ascii) {
    if (!ascii.empty() && ascii.back() != '\0') ascii.push_back('\0');
    struct Entry {
        uint16_t tag, type;
        uint32_t count;
        std::vector<uint8_t> data;
    };
    auto bytes_of = [](const void* p, size_t n) {
        const auto* b = static_cast<const uint8_t*>(p);
        return std::vector<uint8_t>(b, b + n);
    };
    auto short_entry = [&](uint16_t tag, uint16_t v) { return Entry{tag, 3, 1, bytes_of(&v, 2)}; };
    auto long_entry = [&](uint16_t tag, uint32_t v) { return Entry{tag, 4, 1, bytes_of(&v, 4)}; };
    std::vector<Entry> entries = {short_entry(256, 1),
                                  short_entry(257, 1),
                                  short_entry(258, 8),
                                  short_entry(259, 1),
                                  short_entry(262, 1),
                                  long_entry(273, 0),
                                  short_entry(277, 1),
                                  short_entry(278, 1),
                                  long_entry(279, 1),
                                  Entry{kGeoKeyDirectoryTag, 3, uint32_t(directory.size()),
                                        bytes_of(directory.data(), directory.size_bytes())}};
    if (!doubles.empty())
        entries.push_back(Entry{kGeoDoubleParamsTag, 12, uint32_t(doubles.size()),
                                bytes_of(doubles.data(), doubles.size_bytes())});
    if (!ascii.empty())
        entries.push_back(Entry{kGeoAsciiParamsTag, 2, uint32_t(ascii.size()),
                                bytes_of(ascii.data(), ascii.size())});

    const uint32_t ifd_offset = 8;
    const uint32_t ifd_size = 2 + 12 * uint32_t(entries.size()) + 4;
    std::vector<uint8_t> out(ifd_offset + ifd_size);
    auto put = [&](size_t at, const void* p, size_t n) { std::memcpy(out.data() + at, p, n); };
    out[0] = 'I', out[1] = 'I', out[2] = 42, out[3] = 0;
    put(4, &ifd_offset, 4);
    const uint16_t n_entries = uint16_t(entries.size());
    put(8, &n_entries, 2);
    size_t at = 10;
    std::vector<uint32_t> value_offset_slot(entries.size());
    for (size_t i = 0; i < entries.size(); ++i, at += 12) {
        put(at, &entries[i].tag, 2);
        put(at + 2, &entries[i].type, 2);
        put(at + 4, &entries[i].count, 4);
        if (entries[i].data.size() <= 4) {
            put(at + 8, entries[i].data.data(), entries[i].data.size());
        } else {
            const uint32_t where = uint32_t(out.size());
            put(at + 8, &where, 4);
            out.insert(out.end(), entries[i].data.begin(), entries[i].data.end());
            if (out.size() % 2) out.push_back(0);
        }
        value_offset_slot[i] = uint32_t(at + 8);
    }
    const uint32_t pixel_at = uint32_t(out.size());
    out.push_back(0);
    put(value_offset_slot[5], &pixel_at, 4);  // StripOffsets (tag 273) points at the pixel
    return out;
}

}  // namespace

CrsUnit linear_unit_from_size(double m) {
    auto near = [m](double ref) { return std::abs(m - ref) <= 1e-9 * ref; };
    if (near(1.0)) return CrsUnit::kMetre;
    if (near(kFoot_m)) return CrsUnit::kFoot;
    if (near(kUsSurveyFoot_m)) return CrsUnit::kUsSurveyFoot;
    return CrsUnit::kOther;
}

CrsInfo crs_from_wkt(std::string_view wkt, const std::string& file, std::string_view field) {
    while (!wkt.empty() && (wkt.back() == '\0' || std::isspace(uint8_t(wkt.back()))))
        wkt.remove_suffix(1);
    if (wkt.empty()) return {};
    const std::string text(wkt);
    QuietGdal quiet;
    OGRSpatialReference srs;
    if (srs.importFromWkt(text.c_str()) != OGRERR_NONE)
        throw InputError(file, fmt::format("{}: GDAL/OSR cannot parse the OGC WKT ({})", field,
                                           QuietGdal::last_message()));
    return describe(srs, std::nullopt, file, field);
}

CrsInfo crs_from_definition(std::string_view definition, const std::string& file,
                            std::string_view field) {
    if (definition.empty()) return {};
    const std::string text(definition);
    QuietGdal quiet;
    OGRSpatialReference srs;
    const char* options[] = {"ALLOW_NETWORK_ACCESS=NO", "ALLOW_FILE_ACCESS=NO", nullptr};
    if (srs.SetFromUserInput(text.c_str(), options) != OGRERR_NONE)
        throw InputError(file, fmt::format("{} = '{}': not a CRS GDAL/OSR knows (WKT or EPSG:n "
                                           "expected; {})",
                                           field, text.substr(0, 80), QuietGdal::last_message()));
    return describe(srs, std::nullopt, file, field);
}

CrsInfo crs_from_geotiff_keys(std::span<const uint16_t> dir, std::span<const double> doubles,
                              std::string_view ascii, const std::string& file) {
    const std::string where = "GeoKeyDirectoryTag (LASF_Projection 34735)";
    if (dir.size() < 4)
        throw InputError(
            file, fmt::format("{}: {} values, shorter than its 4-value header", where, dir.size()));
    if (dir[0] != 1)
        throw InputError(file,
                         fmt::format("{}: KeyDirectoryVersion = {}, expected 1", where, dir[0]));
    const size_t n_keys = dir[3];
    if (dir.size() < 4 + 4 * n_keys)
        throw InputError(
            file, fmt::format("{}: NumberOfKeys = {} needs {} values, the record has {}", where,
                              n_keys, 4 + 4 * n_keys, dir.size()));
    std::optional<uint16_t> vertical_units;
    for (size_t k = 0; k < n_keys; ++k) {
        const uint16_t id = dir[4 + 4 * k], location = dir[5 + 4 * k], count = dir[6 + 4 * k],
                       value = dir[7 + 4 * k];
        size_t available = 0;
        if (location == 0) {
            if (id == kVerticalUnitsGeoKey && value != kUserDefined) vertical_units = value;
            continue;
        } else if (location == kGeoDoubleParamsTag) {
            available = doubles.size();
        } else if (location == kGeoAsciiParamsTag) {
            available = ascii.size();
        } else if (location == kGeoKeyDirectoryTag) {
            available = dir.size();
        } else {
            throw InputError(file, fmt::format("{}: key {} refers to TIFF tag {}, which LAS does "
                                               "not store",
                                               where, id, location));
        }
        if (size_t(value) + count > available)
            throw InputError(file, fmt::format("{}: key {} reads {} values at offset {} of tag {}, "
                                               "which has {}",
                                               where, id, count, value, location, available));
    }

    ensure_gdal_registered();
    static std::atomic<uint64_t> serial{0};
    const std::string name = fmt::format("/vsimem/photongate_geokeys_{}.tif", serial++);
    std::vector<uint8_t> tiff = geokeys_tiff(dir, doubles, std::string(ascii));
    QuietGdal quiet;
    VSILFILE* mem = VSIFileFromMemBuffer(name.c_str(), tiff.data(), vsi_l_offset(tiff.size()),
                                         /*bTakeOwnership=*/FALSE);
    if (!mem) throw ExternalError("gdal", "VSIFileFromMemBuffer", QuietGdal::last_message());
    VSIFCloseL(mem);
    struct RemoveMemFile {
        const std::string& name;
        ~RemoveMemFile() { VSIUnlink(name.c_str()); }
    } remove_mem_file{name};
    CPLSetThreadLocalConfigOption("GTIFF_REPORT_COMPD_CS", "YES");
    const char* drivers[] = {"GTiff", nullptr};
    GDALDataset* ds = GDALDataset::FromHandle(
        GDALOpenEx(name.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY, drivers, nullptr, nullptr));
    CPLSetThreadLocalConfigOption("GTIFF_REPORT_COMPD_CS", nullptr);
    if (!ds)
        throw InputError(file, fmt::format("{}: GDAL cannot read the GeoTIFF keys ({})", where,
                                           QuietGdal::last_message()));
    std::unique_ptr<GDALDataset, void (*)(GDALDataset*)> dataset(
        ds, [](GDALDataset* d) { GDALClose(d); });
    const OGRSpatialReference* srs = ds->GetSpatialRef();
    if (!srs) return {};
    return describe(*srs, vertical_units, file, where);
}

}  // namespace photongate::products
