#include "products/las_header.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>

#include "products/las_codec.h"
#include "sim/core/check.h"
#include "sim/core/error.h"

namespace photongate::products {
using namespace las_codec;

namespace las_codec {

const char* axis_name(int axis) {
    return axis == 0 ? "x" : axis == 1 ? "y" : "z";
}

namespace {  // helpers of this file only

std::string header_name(int version_minor) {
    return fmt::format("LAS 1.{}", version_minor);
}

uint16_t min_header_size(int version_minor) {
    return version_minor <= 2 ? kHeaderSize12 : version_minor == 3 ? kHeaderSize13 : kHeaderSize14;
}

// Reads the header block; checks every size and offset against the file size.
}  // namespace

LasHeader parse_header(std::FILE* f, uint64_t file_size, const std::string& name) {
    if (file_size < kHeaderSize12)
        throw InputError(name, fmt::format("header: the file is {} bytes, shorter than the {}-byte "
                                           "LAS public header block (truncated header)",
                                           file_size, kHeaderSize12));
    std::array<uint8_t, kHeaderSize14> b{};
    if (!read_at(f, 0, b.data(), size_t(std::min<uint64_t>(file_size, b.size()))))
        throw InputError(name, "header: cannot read the public header block");
    if (std::memcmp(b.data(), "LASF", 4) != 0)
        throw InputError(name, "file_signature is not 'LASF': not a LAS file");
    LasHeader h;
    h.version_major = b[24];
    h.version_minor = b[25];
    if (h.version_major != 1 || h.version_minor > 4)
        throw InputError(name, fmt::format("version_major.version_minor = {}.{}: only LAS 1.0-1.4 "
                                           "is supported",
                                           h.version_major, h.version_minor));
    const uint16_t needed = min_header_size(h.version_minor);
    if (file_size < needed)
        throw InputError(name, fmt::format("header: the file is {} bytes, shorter than the {}-byte "
                                           "{} header (truncated header)",
                                           file_size, needed, header_name(h.version_minor)));
    h.file_source_id = load<uint16_t>(&b[4]);
    h.global_encoding = load<uint16_t>(&b[6]);
    std::memcpy(h.project_guid.data(), &b[8], 16);
    h.system_identifier = load_string(&b[26], 32);
    h.generating_software = load_string(&b[58], 32);
    h.creation_day_of_year = load<uint16_t>(&b[90]);
    h.creation_year = load<uint16_t>(&b[92]);
    h.header_size = load<uint16_t>(&b[94]);
    h.offset_to_point_data = load<uint32_t>(&b[96]);
    h.number_of_vlrs = load<uint32_t>(&b[100]);
    const uint8_t format_byte = b[104];
    h.point_record_length = load<uint16_t>(&b[105]);
    h.legacy_point_count = load<uint32_t>(&b[107]);
    for (int i = 0; i < 5; ++i) h.points_by_return[i] = load<uint32_t>(&b[111 + 4 * i]);
    for (int a = 0; a < 3; ++a) {
        h.scale[a] = load<double>(&b[131 + 8 * a]);
        h.offset[a] = load<double>(&b[155 + 8 * a]);
        h.max[a] = load<double>(&b[179 + 16 * a]);
        h.min[a] = load<double>(&b[187 + 16 * a]);
    }
    if (h.version_minor >= 3) h.waveform_data_start = load<uint64_t>(&b[227]);
    h.point_count = h.legacy_point_count;
    if (h.version_minor >= 4) {
        h.first_evlr_offset = load<uint64_t>(&b[235]);
        h.number_of_evlrs = load<uint32_t>(&b[243]);
        const uint64_t count = load<uint64_t>(&b[247]);
        if (count != 0 && h.legacy_point_count != 0 && count != h.legacy_point_count)
            throw InputError(name, fmt::format("legacy_number_of_point_records = {} disagrees with "
                                               "number_of_point_records = {}",
                                               h.legacy_point_count, count));
        if (count != 0) {
            h.point_count = count;
            for (int i = 0; i < 15; ++i) h.points_by_return[i] = load<uint64_t>(&b[255 + 8 * i]);
        }
    }

    if (h.header_size < needed)
        throw InputError(name, fmt::format("header_size = {} bytes, {} needs at least {}",
                                           h.header_size, header_name(h.version_minor), needed));
    if (h.offset_to_point_data > file_size)
        throw InputError(name, fmt::format("offset_to_point_data = {} bytes is beyond the end of "
                                           "the file ({} bytes)",
                                           h.offset_to_point_data, file_size));
    if (h.offset_to_point_data < h.header_size)
        throw InputError(name, fmt::format("offset_to_point_data = {} bytes lies inside the header "
                                           "(header_size = {} bytes)",
                                           h.offset_to_point_data, h.header_size));
    if (format_byte & 0xC0u)
        throw InputError(name, fmt::format("point_data_format = {}: {}", format_byte, kLazMessage));
    h.point_format = format_byte;
    if (h.point_format > kLasMaxPointFormat)
        throw InputError(name,
                         fmt::format("point_data_format = {} is unknown (LAS 1.4 defines 0-{})",
                                     h.point_format, kLasMaxPointFormat));
    const uint16_t format_size = las_point_format_size(h.point_format);
    if (h.point_record_length < format_size)
        throw InputError(name,
                         fmt::format("point_data_record_length = {} bytes is smaller than the "
                                     "{} bytes point format {} needs",
                                     h.point_record_length, format_size, h.point_format));
    h.extra_bytes_size = uint16_t(h.point_record_length - format_size);
    for (int a = 0; a < 3; ++a)
        if (!std::isfinite(h.scale[a]) || h.scale[a] == 0.0 || !std::isfinite(h.offset[a]))
            throw InputError(name,
                             fmt::format("{0}_scale_factor = {1}, {0}_offset = {2}: the scale "
                                         "must be finite and non-zero, the offset finite",
                                         axis_name(a), h.scale[a], h.offset[a]));
    const uint64_t available = file_size - h.offset_to_point_data;
    if (h.point_count > available / h.point_record_length)
        throw InputError(
            name, fmt::format("number_of_point_records = {} × point_data_record_length "
                              "= {} bytes needs {} bytes after offset_to_point_data = "
                              "{}, the file has only {} (truncated points or a wrong "
                              "point count)",
                              h.point_count, h.point_record_length,
                              double(h.point_count) * h.point_record_length, h.offset_to_point_data,
                              available));
    return h;
}

void parse_vlrs(std::FILE* f, LasHeader& h, const std::string& name) {
    const uint64_t room = h.offset_to_point_data - h.header_size;
    if (uint64_t(h.number_of_vlrs) * kVlrHeaderSize > room)
        throw InputError(name,
                         fmt::format("number_of_variable_length_records = {} needs at least "
                                     "{} bytes between header_size = {} and "
                                     "offset_to_point_data = {}, there are {}",
                                     h.number_of_vlrs, uint64_t(h.number_of_vlrs) * kVlrHeaderSize,
                                     h.header_size, h.offset_to_point_data, room));
    h.vlrs.reserve(h.number_of_vlrs);
    uint64_t pos = h.header_size;
    for (uint32_t i = 0; i < h.number_of_vlrs; ++i) {
        uint8_t v[kVlrHeaderSize];
        if (pos + kVlrHeaderSize > h.offset_to_point_data || !read_at(f, pos, v, sizeof v))
            throw InputError(name, fmt::format("VLR {}: its header at byte {} runs past "
                                               "offset_to_point_data = {}",
                                               i, pos, h.offset_to_point_data));
        LasVlr r;
        r.user_id = load_string(v + 2, 16);
        r.record_id = load<uint16_t>(v + 18);
        r.data_size = load<uint16_t>(v + 20);
        r.description = load_string(v + 22, 32);
        r.data_offset = pos + kVlrHeaderSize;
        if (r.data_offset + r.data_size > h.offset_to_point_data)
            throw InputError(
                name, fmt::format("VLR {} ({} {}): record_length_after_header = {} "
                                  "bytes runs past offset_to_point_data = {}",
                                  i, r.user_id, r.record_id, r.data_size, h.offset_to_point_data));
        r.data.resize(r.data_size);
        if (r.data_size && !read_at(f, r.data_offset, r.data.data(), r.data.size()))
            throw InputError(name, fmt::format("VLR {} ({} {}): cannot read its {} bytes", i,
                                               r.user_id, r.record_id, r.data_size));
        pos = r.data_offset + r.data_size;
        h.vlrs.push_back(std::move(r));
    }
}

void parse_evlrs(std::FILE* f, uint64_t file_size, LasHeader& h, const std::string& name) {
    if (h.version_minor < 4 || h.number_of_evlrs == 0) return;
    const uint64_t points_end =
        uint64_t(h.offset_to_point_data) + h.point_count * h.point_record_length;
    if (h.first_evlr_offset < points_end || h.first_evlr_offset > file_size)
        throw InputError(name, fmt::format("start_of_first_extended_variable_length_record = {} "
                                           "is outside [{}, {}] (after the point data, within the "
                                           "file)",
                                           h.first_evlr_offset, points_end, file_size));
    if (uint64_t(h.number_of_evlrs) * kEvlrHeaderSize > file_size - h.first_evlr_offset)
        throw InputError(
            name, fmt::format("number_of_extended_variable_length_records = {} needs "
                              "at least {} bytes after byte {}, the file has {}",
                              h.number_of_evlrs, uint64_t(h.number_of_evlrs) * kEvlrHeaderSize,
                              h.first_evlr_offset, file_size - h.first_evlr_offset));
    uint64_t pos = h.first_evlr_offset;
    for (uint32_t i = 0; i < h.number_of_evlrs; ++i) {
        uint8_t v[kEvlrHeaderSize];
        if (pos + kEvlrHeaderSize > file_size || !read_at(f, pos, v, sizeof v))
            throw InputError(name,
                             fmt::format("EVLR {}: its header at byte {} runs past the end of "
                                         "the file ({} bytes)",
                                         i, pos, file_size));
        LasVlr r;
        r.extended = true;
        r.user_id = load_string(v + 2, 16);
        r.record_id = load<uint16_t>(v + 18);
        r.data_size = load<uint64_t>(v + 20);
        r.description = load_string(v + 28, 32);
        r.data_offset = pos + kEvlrHeaderSize;
        if (r.data_size > file_size - r.data_offset)
            throw InputError(name, fmt::format("EVLR {} ({} {}): record_length_after_header = {} "
                                               "bytes runs past the end of the file ({} bytes)",
                                               i, r.user_id, r.record_id, r.data_size, file_size));
        if (r.user_id == kProjectionUserId || r.user_id == kSpecUserId) {
            r.data.resize(size_t(r.data_size));
            if (r.data_size && !read_at(f, r.data_offset, r.data.data(), r.data.size()))
                throw InputError(name, fmt::format("EVLR {} ({} {}): cannot read its {} bytes", i,
                                                   r.user_id, r.record_id, r.data_size));
        }
        pos = r.data_offset + r.data_size;
        h.evlrs.push_back(std::move(r));
    }
}

namespace {  // helpers of this file only

std::string_view as_text(const LasVlr& v) {
    return std::string_view(reinterpret_cast<const char*>(v.data.data()), v.data.size());
}

CrsInfo crs_from_key_vlrs(const LasHeader& h, const LasVlr& keys, const std::string& name) {
    std::vector<uint16_t> directory(keys.data.size() / 2);
    std::memcpy(directory.data(), keys.data.data(), directory.size() * 2);
    std::vector<double> doubles;
    if (const LasVlr* d = h.find_vlr(kProjectionUserId, kGeoDoubleParamsRecordId)) {
        doubles.resize(d->data.size() / 8);
        std::memcpy(doubles.data(), d->data.data(), doubles.size() * 8);
    }
    std::string_view ascii;
    if (const LasVlr* a = h.find_vlr(kProjectionUserId, kGeoAsciiParamsRecordId))
        ascii = as_text(*a);
    return crs_from_geotiff_keys(directory, doubles, ascii, name);
}

}  // namespace

void interpret_crs(LasHeader& h, const std::string& name) {
    const LasVlr* keys = h.find_vlr(kProjectionUserId, kGeoKeyDirectoryRecordId);
    if (const LasVlr* wkt = h.find_vlr(kProjectionUserId, kWktRecordId)) {
        h.crs_source = fmt::format("{} {} WKT {}", kProjectionUserId, kWktRecordId,
                                   wkt->extended ? "EVLR" : "VLR");
        h.crs = crs_from_wkt(as_text(*wkt), name, h.crs_source);
        // An ESRI-flavoured WKT often carries no authority code that OSR can match; GeoTIFF keys
        // of the same file may (autzen_trim.las: EPSG:2994). Take their code when they describe
        // a CRS with the same linear unit; never let broken keys spoil a readable WKT.
        if (!h.crs.epsg && keys) {
            try {
                const CrsInfo k = crs_from_key_vlrs(h, *keys, name);
                if (k.epsg && k.horizontal_unit == h.crs.horizontal_unit) {
                    h.crs.epsg = k.epsg;
                    if (!h.crs.horizontal_epsg) h.crs.horizontal_epsg = k.horizontal_epsg;
                    h.crs_source += " (EPSG code from the GeoTIFF keys)";
                }
            } catch (const InputError&) {
            }
        }
        return;
    }
    if (keys) {
        h.crs_source = fmt::format("{} GeoTIFF keys", kProjectionUserId);
        h.crs = crs_from_key_vlrs(h, *keys, name);
        return;
    }
    if (const LasVlr* wkt = h.find_vlr("liblas", kWktRecordId)) {
        h.crs_source = fmt::format("liblas {} WKT VLR", kWktRecordId);
        h.crs = crs_from_wkt(as_text(*wkt), name, h.crs_source);
    }
}

// GeoTIFF keys for LAS 1.2 readers that know no WKT (GeoTIFF 1.0 §6.3 codes).
std::vector<uint16_t> geotiff_keys_for(const CrsInfo& crs) {
    constexpr int kMaxCode = 32766;
    if (!crs.horizontal_epsg || *crs.horizontal_epsg > kMaxCode) return {};
    auto unit_code = [](CrsUnit u) -> uint16_t {
        switch (u) {
            case CrsUnit::kMetre:
                return 9001;
            case CrsUnit::kFoot:
                return 9002;
            case CrsUnit::kUsSurveyFoot:
                return 9003;
            default:
                return 0;
        }
    };
    std::vector<std::array<uint16_t, 4>> keys;
    keys.push_back({1024, 0, 1, uint16_t(crs.projected ? 1 : 2)});  // GTModelTypeGeoKey
    keys.push_back({1025, 0, 1, 1});                                // RasterPixelIsArea
    if (crs.projected) {
        keys.push_back({3072, 0, 1, uint16_t(*crs.horizontal_epsg)});  // ProjectedCSTypeGeoKey
        if (uint16_t u = unit_code(crs.horizontal_unit)) keys.push_back({3076, 0, 1, u});
    } else {
        keys.push_back({2048, 0, 1, uint16_t(*crs.horizontal_epsg)});  // GeographicTypeGeoKey
    }
    if (crs.vertical_epsg && *crs.vertical_epsg <= kMaxCode)
        keys.push_back({4096, 0, 1, uint16_t(*crs.vertical_epsg)});  // VerticalCSTypeGeoKey
    if (!crs.vertical_unit_assumed)
        if (uint16_t u = unit_code(crs.vertical_unit)) keys.push_back({4099, 0, 1, u});
    std::vector<uint16_t> out = {1, 1, 0, uint16_t(keys.size())};
    for (const auto& k : keys) out.insert(out.end(), k.begin(), k.end());
    return out;
}

LasVlr make_vlr(std::string_view user_id, uint16_t record_id, std::string_view description,
                std::vector<uint8_t> data) {
    LasVlr v;
    v.user_id = user_id;
    v.record_id = record_id;
    v.description = description;
    v.data_size = data.size();
    v.data = std::move(data);
    return v;
}

std::vector<uint8_t> encode_header(const LasHeader& h) {
    std::vector<uint8_t> b(h.header_size, 0);
    std::memcpy(b.data(), "LASF", 4);
    store<uint16_t>(&b[4], h.file_source_id);
    store<uint16_t>(&b[6], h.global_encoding);
    std::memcpy(&b[8], h.project_guid.data(), 16);
    b[24] = h.version_major;
    b[25] = h.version_minor;
    store_string(&b[26], 32, h.system_identifier);
    store_string(&b[58], 32, h.generating_software);
    store<uint16_t>(&b[90], h.creation_day_of_year);
    store<uint16_t>(&b[92], h.creation_year);
    store<uint16_t>(&b[94], h.header_size);
    store<uint32_t>(&b[96], h.offset_to_point_data);
    store<uint32_t>(&b[100], h.number_of_vlrs);
    b[104] = h.point_format;
    store<uint16_t>(&b[105], h.point_record_length);
    // Legacy counts: filled when a legacy reader could use them (point formats 0-5, a count that
    // fits in 32 bits); for formats 6-10 the specification requires zeros (LAS 1.4 R15, Public
    // Header Block), whatever other writers do.
    const bool legacy_fits =
        h.point_format < 6 && h.point_count <= std::numeric_limits<uint32_t>::max();
    store<uint32_t>(&b[107], legacy_fits ? uint32_t(h.point_count) : 0u);
    for (int i = 0; i < 5; ++i)
        store<uint32_t>(&b[111 + 4 * i], legacy_fits ? uint32_t(h.points_by_return[i]) : 0u);
    for (int a = 0; a < 3; ++a) {
        store<double>(&b[131 + 8 * a], h.scale[a]);
        store<double>(&b[155 + 8 * a], h.offset[a]);
        store<double>(&b[179 + 16 * a], h.max[a]);
        store<double>(&b[187 + 16 * a], h.min[a]);
    }
    if (h.version_minor >= 3) store<uint64_t>(&b[227], h.waveform_data_start);
    if (h.version_minor >= 4) {
        store<uint64_t>(&b[235], h.first_evlr_offset);
        store<uint32_t>(&b[243], h.number_of_evlrs);
        store<uint64_t>(&b[247], h.point_count);
        for (int i = 0; i < 15; ++i) store<uint64_t>(&b[255 + 8 * i], h.points_by_return[i]);
    }
    return b;
}

}  // namespace las_codec

const ExtraBytesField* LasHeader::extra_field(std::string_view name) const {
    for (const auto& f : extra_fields)
        if (f.name == name) return &f;
    return nullptr;
}

const LasVlr* LasHeader::find_vlr(std::string_view user_id, uint16_t record_id) const {
    for (const auto* list : {&vlrs, &evlrs})
        for (const auto& v : *list)
            if (v.user_id == user_id && v.record_id == record_id) return &v;
    return nullptr;
}
}  // namespace photongate::products
