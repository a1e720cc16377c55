#include "products/las_io.h"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>

#include "products/laz_io.h"
#include "sim/core/check.h"
#include "sim/core/error.h"
#include "sim/core/units.h"

namespace photongate::products {

static_assert(std::endian::native == std::endian::little,
              "the LAS codec assumes a little-endian host");

namespace {

// Public header block sizes (R15 §2.4) and record header sizes (§2.5, §2.6).
constexpr uint16_t kHeaderSize12 = 227;
constexpr uint16_t kHeaderSize13 = 235;
constexpr uint16_t kHeaderSize14 = 375;
constexpr uint32_t kVlrHeaderSize = 54;
constexpr uint32_t kEvlrHeaderSize = 60;
constexpr uint32_t kExtraBytesDescriptorSize = 192;
constexpr uint16_t kWktRecordId = 2112;
constexpr uint16_t kGeoKeyDirectoryRecordId = 34735;
constexpr uint16_t kGeoDoubleParamsRecordId = 34736;
constexpr uint16_t kGeoAsciiParamsRecordId = 34737;
constexpr uint16_t kExtraBytesRecordId = 4;
constexpr uint16_t kLaszipRecordId = 22204;
constexpr std::string_view kProjectionUserId = "LASF_Projection";
constexpr std::string_view kSpecUserId = "LASF_Spec";
constexpr double kScanAngleStepDeg = 0.006;  // formats 6-10
constexpr int kLegacyScanAngleMaxDeg = 90;
constexpr int kScanAngleMaxSteps = 30000;  // ±180 deg
constexpr int kScanAngleMaxDeg = 180;
constexpr size_t kIoBufferBytes = 1 << 20;

// LAZ is decompressed (products/laz_io) before this reader sees it; compression marks in what
// it parses mean the decompression left them in place.
const std::string kLazMessage = "LAZ compression marks remain after decompression";

constexpr std::array<uint16_t, kLasMaxPointFormat + 1> kFormatSize = {20, 28, 26, 34, 57, 63,
                                                                      30, 36, 38, 59, 67};

template <class T>
T load(const uint8_t* p) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return v;
}
template <class T>
void store(uint8_t* p, T v) {
    std::memcpy(p, &v, sizeof(T));
}

// A fixed-width char field: up to the first NUL.
std::string load_string(const uint8_t* p, size_t width) {
    const auto* c = reinterpret_cast<const char*>(p);
    return std::string(c, std::find(c, c + width, '\0'));
}
void store_string(uint8_t* p, size_t width, std::string_view s) {
    std::memcpy(p, s.data(), std::min(width, s.size()));
}

bool read_at(std::FILE* f, uint64_t pos, void* out, size_t n) {
    if (fseeko(f, off_t(pos), SEEK_SET) != 0) return false;
    return std::fread(out, 1, n, f) == n;
}

int base_type_size(ExtraBytesType t) {
    switch (t) {
        case ExtraBytesType::kUint8:
        case ExtraBytesType::kInt8:
            return 1;
        case ExtraBytesType::kUint16:
        case ExtraBytesType::kInt16:
            return 2;
        case ExtraBytesType::kUint32:
        case ExtraBytesType::kInt32:
        case ExtraBytesType::kFloat:
            return 4;
        case ExtraBytesType::kUint64:
        case ExtraBytesType::kInt64:
        case ExtraBytesType::kDouble:
            return 8;
        case ExtraBytesType::kUndocumented:
            return 0;
    }
    return 0;
}
bool is_signed(ExtraBytesType t) {
    return t == ExtraBytesType::kInt8 || t == ExtraBytesType::kInt16 ||
           t == ExtraBytesType::kInt32 || t == ExtraBytesType::kInt64;
}
bool is_float(ExtraBytesType t) {
    return t == ExtraBytesType::kFloat || t == ExtraBytesType::kDouble;
}

// The "anytype" slots of the descriptor hold uint64, int64 or double by the field's type.
double load_anytype(const uint8_t* p, ExtraBytesType t) {
    if (is_float(t)) return load<double>(p);
    if (is_signed(t)) return double(load<int64_t>(p));
    return double(load<uint64_t>(p));
}
void store_anytype(uint8_t* p, ExtraBytesType t, double v) {
    if (is_float(t))
        store<double>(p, v);
    else if (is_signed(t))
        store<int64_t>(p, int64_t(v));
    else
        store<uint64_t>(p, uint64_t(v));
}

// Extra-bytes descriptors (R15 Table 23): reserved[2], data_type, options, name[32], unused[4],
// no_data, min, max, scale, offset (each 8 bytes + 16 deprecated), description[32].
std::vector<ExtraBytesField> parse_extra_bytes(const LasVlr& vlr, uint16_t extra_bytes_size,
                                               const std::string& name) {
    const std::string where = fmt::format("LASF_Spec {} (extra bytes) record", kExtraBytesRecordId);
    if (vlr.data.size() % kExtraBytesDescriptorSize != 0)
        throw InputError(name, fmt::format("{}: record_length_after_header = {} bytes is not a "
                                           "multiple of the {}-byte descriptor",
                                           where, vlr.data.size(), kExtraBytesDescriptorSize));
    std::vector<ExtraBytesField> fields;
    uint32_t offset = 0;
    for (size_t at = 0; at < vlr.data.size(); at += kExtraBytesDescriptorSize) {
        const uint8_t* d = vlr.data.data() + at;
        ExtraBytesField f;
        const uint8_t code = d[2], options = d[3];
        f.name = load_string(d + 4, 32);
        f.description = load_string(d + 160, 32);
        if (code == 0) {
            f.type = ExtraBytesType::kUndocumented;
            f.undocumented_size = options;
            if (options == 0)
                throw InputError(name, fmt::format("{}: field '{}' has data_type 0 and options = 0 "
                                                   "(the size of undocumented bytes must be > 0)",
                                                   where, f.name));
        } else if (code <= 30) {
            f.type = ExtraBytesType((code - 1) % 10 + 1);
            f.elements = uint8_t((code - 1) / 10 + 1);
            if (options & 1u) f.no_data = load_anytype(d + 40, f.type);
            if (options & 8u) f.scale = load<double>(d + 112);
            if (options & 16u) f.offset = load<double>(d + 136);
        } else {
            throw InputError(name, fmt::format("{}: field '{}' has data_type = {} (0-30 defined)",
                                               where, f.name, code));
        }
        f.byte_offset = uint16_t(offset);
        offset += f.size_bytes();
        if (offset > extra_bytes_size)
            throw InputError(name,
                             fmt::format("{}: the fields describe {} bytes per point, but "
                                         "point_data_record_length leaves only {} extra bytes",
                                         where, offset, extra_bytes_size));
        fields.push_back(std::move(f));
    }
    return fields;
}

void encode_extra_bytes_descriptor(const ExtraBytesField& f, uint8_t* d) {
    std::memset(d, 0, kExtraBytesDescriptorSize);
    if (f.type == ExtraBytesType::kUndocumented) {
        d[2] = 0;
        d[3] = uint8_t(f.undocumented_size);
    } else {
        d[2] = uint8_t(uint8_t(f.type) + 10 * (f.elements - 1));
        uint8_t options = 0;
        if (f.no_data) options |= 1u, store_anytype(d + 40, f.type, *f.no_data);
        if (f.scale) options |= 8u, store<double>(d + 112, *f.scale);
        if (f.offset) options |= 16u, store<double>(d + 136, *f.offset);
        d[3] = options;
    }
    store_string(d + 4, 32, f.name);
    store_string(d + 160, 32, f.description);
}

void decode_wave_packet(const uint8_t* r, LasWavePacket& w) {
    w.descriptor_index = r[0];
    w.data_offset_bytes = load<uint64_t>(r + 1);
    w.data_size_bytes = load<uint32_t>(r + 9);
    w.return_location_ps = load<float>(r + 13);
    w.dx = load<float>(r + 17);
    w.dy = load<float>(r + 21);
    w.dz = load<float>(r + 25);
}
void encode_wave_packet(const LasWavePacket& w, uint8_t* r) {
    r[0] = w.descriptor_index;
    store<uint64_t>(r + 1, w.data_offset_bytes);
    store<uint32_t>(r + 9, w.data_size_bytes);
    store<float>(r + 13, w.return_location_ps);
    store<float>(r + 17, w.dx);
    store<float>(r + 21, w.dy);
    store<float>(r + 25, w.dz);
}

// Point records (R15 Tables 7-17): formats 0-5 share the legacy 20-byte core, formats 6-10 the
// 30-byte core with 4-bit return fields, a flags byte and a 16-bit scan angle.
void decode_point(const uint8_t* r, int format, const glm::dvec3& scale, const glm::dvec3& offset,
                  LasPoint& p) {
    p = LasPoint{};
    p.x = double(load<int32_t>(r)) * scale.x + offset.x;
    p.y = double(load<int32_t>(r + 4)) * scale.y + offset.y;
    p.z = double(load<int32_t>(r + 8)) * scale.z + offset.z;
    p.intensity = load<uint16_t>(r + 12);
    size_t at = 0;
    if (format <= 5) {
        const uint8_t b = r[14], c = r[15];
        p.return_number = b & 7u;
        p.number_of_returns = (b >> 3) & 7u;
        p.scan_direction = (b >> 6) & 1u;
        p.edge_of_flight_line = (b >> 7) & 1u;
        p.classification = c & 31u;
        p.synthetic = (c >> 5) & 1u;
        p.key_point = (c >> 6) & 1u;
        p.withheld = (c >> 7) & 1u;
        p.scan_angle_rad = double(int8_t(r[16])) * kDegToRad;
        p.user_data = r[17];
        p.point_source_id = load<uint16_t>(r + 18);
        at = 20;
        if (las_format_has_gps_time(format)) p.gps_time_s = load<double>(r + at), at += 8;
    } else {
        const uint8_t b = r[14], f = r[15];
        p.return_number = b & 15u;
        p.number_of_returns = b >> 4;
        p.synthetic = f & 1u;
        p.key_point = (f >> 1) & 1u;
        p.withheld = (f >> 2) & 1u;
        p.overlap = (f >> 3) & 1u;
        p.scanner_channel = (f >> 4) & 3u;
        p.scan_direction = (f >> 6) & 1u;
        p.edge_of_flight_line = (f >> 7) & 1u;
        p.classification = r[16];
        p.user_data = r[17];
        p.scan_angle_rad = double(load<int16_t>(r + 18)) * kScanAngleStepDeg * kDegToRad;
        p.point_source_id = load<uint16_t>(r + 20);
        p.gps_time_s = load<double>(r + 22);
        at = 30;
    }
    if (las_format_has_rgb(format)) {
        p.red = load<uint16_t>(r + at);
        p.green = load<uint16_t>(r + at + 2);
        p.blue = load<uint16_t>(r + at + 4);
        at += 6;
    }
    if (las_format_has_nir(format)) p.nir = load<uint16_t>(r + at), at += 2;
    if (las_format_has_wave_packet(format)) decode_wave_packet(r + at, p.wave);
}

const char* axis_name(int axis) {
    return axis == 0 ? "x" : axis == 1 ? "y" : "z";
}

std::string header_name(int version_minor) {
    return fmt::format("LAS 1.{}", version_minor);
}

uint16_t min_header_size(int version_minor) {
    return version_minor <= 2 ? kHeaderSize12 : version_minor == 3 ? kHeaderSize13 : kHeaderSize14;
}

// Reads the header block; checks every size and offset against the file size.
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

}  // namespace

uint16_t las_point_format_size(int format) {
    return format >= 0 && format <= kLasMaxPointFormat ? kFormatSize[size_t(format)] : 0;
}
bool las_format_has_gps_time(int f) {
    return f == 1 || f >= 3;
}
bool las_format_has_rgb(int f) {
    return f == 2 || f == 3 || f == 5 || f == 7 || f == 8 || f == 10;
}
bool las_format_has_nir(int f) {
    return f == 8 || f == 10;
}
bool las_format_has_wave_packet(int f) {
    return f == 4 || f == 5 || f == 9 || f == 10;
}

uint16_t ExtraBytesField::size_bytes() const {
    if (type == ExtraBytesType::kUndocumented) return undocumented_size;
    return uint16_t(base_type_size(type) * elements);
}

double extra_bytes_value(const ExtraBytesField& f, std::span<const uint8_t> extra, int element) {
    PG_CHECK(f.type != ExtraBytesType::kUndocumented);
    PG_CHECK(element >= 0 && element < f.elements);
    const size_t at = f.byte_offset + size_t(element) * base_type_size(f.type);
    PG_CHECK_OP(at + base_type_size(f.type), <=, extra.size());
    const uint8_t* p = extra.data() + at;
    double raw = 0.0;
    switch (f.type) {
        case ExtraBytesType::kUint8:
            raw = p[0];
            break;
        case ExtraBytesType::kInt8:
            raw = int8_t(p[0]);
            break;
        case ExtraBytesType::kUint16:
            raw = load<uint16_t>(p);
            break;
        case ExtraBytesType::kInt16:
            raw = load<int16_t>(p);
            break;
        case ExtraBytesType::kUint32:
            raw = load<uint32_t>(p);
            break;
        case ExtraBytesType::kInt32:
            raw = load<int32_t>(p);
            break;
        case ExtraBytesType::kUint64:
            raw = double(load<uint64_t>(p));
            break;
        case ExtraBytesType::kInt64:
            raw = double(load<int64_t>(p));
            break;
        case ExtraBytesType::kFloat:
            raw = load<float>(p);
            break;
        case ExtraBytesType::kDouble:
            raw = load<double>(p);
            break;
        case ExtraBytesType::kUndocumented:
            break;
    }
    return raw * f.scale.value_or(1.0) + f.offset.value_or(0.0);
}

bool set_extra_bytes_value(const ExtraBytesField& f, double value, std::span<uint8_t> extra,
                           int element) {
    PG_CHECK(f.type != ExtraBytesType::kUndocumented);
    PG_CHECK(element >= 0 && element < f.elements);
    const size_t at = f.byte_offset + size_t(element) * base_type_size(f.type);
    PG_CHECK_OP(at + base_type_size(f.type), <=, extra.size());
    uint8_t* p = extra.data() + at;
    double raw = (value - f.offset.value_or(0.0)) / f.scale.value_or(1.0);
    if (is_float(f.type)) {
        if (f.type == ExtraBytesType::kFloat)
            store<float>(p, float(raw));
        else
            store<double>(p, raw);
        return true;
    }
    raw = std::round(raw);
    auto fits = [raw](auto lo, auto hi) { return raw >= double(lo) && raw <= double(hi); };
    switch (f.type) {
        case ExtraBytesType::kUint8:
            if (!fits(0, 255)) return false;
            p[0] = uint8_t(raw);
            return true;
        case ExtraBytesType::kInt8:
            if (!fits(-128, 127)) return false;
            p[0] = uint8_t(int8_t(raw));
            return true;
        case ExtraBytesType::kUint16:
            if (!fits(0, 65535)) return false;
            store<uint16_t>(p, uint16_t(raw));
            return true;
        case ExtraBytesType::kInt16:
            if (!fits(-32768, 32767)) return false;
            store<int16_t>(p, int16_t(raw));
            return true;
        case ExtraBytesType::kUint32:
            if (!fits(0, std::numeric_limits<uint32_t>::max())) return false;
            store<uint32_t>(p, uint32_t(raw));
            return true;
        case ExtraBytesType::kInt32:
            if (!fits(std::numeric_limits<int32_t>::min(), std::numeric_limits<int32_t>::max()))
                return false;
            store<int32_t>(p, int32_t(raw));
            return true;
        case ExtraBytesType::kUint64:
            if (!(raw >= 0.0 && raw < 18446744073709551616.0)) return false;
            store<uint64_t>(p, uint64_t(raw));
            return true;
        case ExtraBytesType::kInt64:
            if (!(raw >= -9223372036854775808.0 && raw < 9223372036854775808.0)) return false;
            store<int64_t>(p, int64_t(raw));
            return true;
        default:
            return false;
    }
}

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

LasReader::LasReader(const std::filesystem::path& path)
    : name_(path.string()), file_(nullptr, &std::fclose) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) throw InputError(name_, "no such file");
    // LAZ: read a plain LAS copy, which is deleted as soon as it is open (the open FILE keeps
    // its data); messages still name the LAZ file.
    std::optional<DecompressedLaz> laz;
    if (is_laz_file(path)) laz.emplace(path, laz_converter());
    const std::filesystem::path& source = laz ? laz->las_path() : path;
    const uint64_t file_size = std::filesystem::file_size(source, ec);
    if (ec) throw InputError(name_, "cannot get the file size: " + ec.message());
    file_.reset(std::fopen(source.c_str(), "rb"));
    if (!file_) throw InputError(name_, fmt::format("cannot open: {}", std::strerror(errno)));
    laz.reset();

    header_ = parse_header(file_.get(), file_size, name_);
    parse_vlrs(file_.get(), header_, name_);
    parse_evlrs(file_.get(), file_size, header_, name_);
    if (header_.find_vlr("laszip encoded", kLaszipRecordId))
        throw InputError(
            name_, "VLR 'laszip encoded' " + std::to_string(kLaszipRecordId) + ": " + kLazMessage);
    if (const LasVlr* eb = header_.find_vlr(kSpecUserId, kExtraBytesRecordId))
        header_.extra_fields = parse_extra_bytes(*eb, header_.extra_bytes_size, name_);
    interpret_crs(header_, name_);

    const size_t records = std::max<size_t>(1, kIoBufferBytes / header_.point_record_length);
    buffer_.resize(size_t(std::min<uint64_t>(records, std::max<uint64_t>(header_.point_count, 1))) *
                   header_.point_record_length);
    if (fseeko(file_.get(), off_t(header_.offset_to_point_data), SEEK_SET) != 0)
        throw InputError(name_, "cannot seek to offset_to_point_data");
}

LasReader::~LasReader() = default;

void LasReader::fill_buffer() {
    const uint64_t rl = header_.point_record_length;
    const uint64_t left = header_.point_count - points_read_;
    const size_t n = size_t(std::min<uint64_t>(left, buffer_.size() / rl));
    const size_t got = std::fread(buffer_.data(), 1, n * rl, file_.get());
    if (got != n * rl)
        throw InputError(name_, fmt::format("point {}: the file ends inside the point data "
                                            "(truncated points)",
                                            points_read_ + got / rl));
    buffer_pos_ = 0;
    buffer_end_ = n * rl;
}

bool LasReader::read(LasPoint& p, std::span<uint8_t> extra) {
    if (points_read_ >= header_.point_count) return false;
    PG_DCHECK(extra.empty() || extra.size() == header_.extra_bytes_size);
    if (buffer_pos_ == buffer_end_) fill_buffer();
    const uint8_t* r = buffer_.data() + buffer_pos_;
    decode_point(r, header_.point_format, header_.scale, header_.offset, p);
    if (!extra.empty())
        std::memcpy(extra.data(), r + las_point_format_size(header_.point_format),
                    std::min<size_t>(extra.size(), header_.extra_bytes_size));
    buffer_pos_ += header_.point_record_length;
    ++points_read_;
    return true;
}

std::vector<LasPoint> LasReader::read_all(std::vector<uint8_t>* extra) {
    const uint64_t left = header_.point_count - points_read_;
    std::vector<LasPoint> points(static_cast<size_t>(left));
    const size_t eb = header_.extra_bytes_size;
    if (extra) extra->assign(size_t(left) * eb, 0);
    for (size_t i = 0; i < points.size(); ++i) {
        std::span<uint8_t> e =
            extra && eb ? std::span<uint8_t>(extra->data() + i * eb, eb) : std::span<uint8_t>();
        read(points[i], e);
    }
    return points;
}

void check_las_output_name(const std::filesystem::path& path) {
    std::string ext = path.extension().string();
    for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
    if (ext == ".laz")
        throw InputError(
            path.string(),
            "photongate writes LAS, not LAZ (laz-perf is used for reading only); write "
            "a .las file and compress it with a LAZ tool (e.g. pdal translate or laszip)");
}

LasWriter::LasWriter(const std::filesystem::path& path, const LasWriteOptions& o)
    : final_path_(path),
      partial_path_(path.string() + ".partial"),
      name_(path.string()),
      file_(nullptr, &std::fclose) {
    check_las_output_name(path);
    if (o.version_minor != 2 && o.version_minor != 4)
        throw InputError(name_, fmt::format("version_minor = {}: photongate writes LAS 1.2 or 1.4",
                                            o.version_minor));
    const bool v14 = o.version_minor == 4;
    const bool format_ok = v14 ? (o.point_format >= 6 && o.point_format <= 8) : o.point_format <= 3;
    if (!format_ok)
        throw InputError(name_,
                         fmt::format("point_format = {}: LAS 1.{} output supports formats {}",
                                     o.point_format, o.version_minor, v14 ? "6-8" : "0-3"));
    for (int a = 0; a < 3; ++a)
        if (!(std::isfinite(o.scale[a]) && o.scale[a] > 0.0 && std::isfinite(o.offset[a])))
            throw InputError(name_, fmt::format("{0}_scale_factor = {1}, {0}_offset = {2}: the "
                                                "scale must be finite and > 0, the offset finite",
                                                axis_name(a), o.scale[a], o.offset[a]));
    LasHeader& h = header_;
    h.version_major = 1;
    h.version_minor = o.version_minor;
    h.file_source_id = o.file_source_id;
    h.global_encoding = uint16_t((o.gps_time_type == GpsTimeType::kAdjustedStandard ? 1u : 0u) |
                                 (v14 ? 16u : 0u));  // bit 4: the CRS is WKT (required for 6-10)
    h.system_identifier = o.system_identifier.substr(0, 32);
    h.generating_software = o.generating_software.substr(0, 32);
    h.creation_day_of_year = o.creation_day_of_year;
    h.creation_year = o.creation_year;
    h.header_size = v14 ? kHeaderSize14 : kHeaderSize12;
    h.point_format = o.point_format;
    h.scale = o.scale;
    h.offset = o.offset;

    uint32_t extra_size = 0;
    for (const ExtraBytesField& f0 : o.extra_fields) {
        ExtraBytesField f = f0;
        const bool type_ok = f.type == ExtraBytesType::kUndocumented
                                 ? f.undocumented_size > 0 && f.undocumented_size <= 255
                                 : uint8_t(f.type) <= uint8_t(ExtraBytesType::kDouble) &&
                                       f.elements >= 1 && f.elements <= 3;
        if (f.name.empty() || f.name.size() > 32 || f.description.size() > 32 || !type_ok)
            throw InputError(name_,
                             fmt::format("extra_fields '{}': needs a name of 1-32 characters, "
                                         "a description of at most 32 and a valid type",
                                         f.name));
        if (header_.extra_field(f.name))
            throw InputError(name_,
                             fmt::format("extra_fields '{}': the name is used twice", f.name));
        f.byte_offset = uint16_t(extra_size);
        extra_size += f.size_bytes();
        h.extra_fields.push_back(std::move(f));
    }
    const uint32_t record_length = las_point_format_size(h.point_format) + extra_size;
    if (record_length > std::numeric_limits<uint16_t>::max())
        throw InputError(name_,
                         fmt::format("extra_fields: {} extra bytes make a point record longer "
                                     "than 65535 bytes",
                                     extra_size));
    h.point_record_length = uint16_t(record_length);
    h.extra_bytes_size = uint16_t(extra_size);

    if (!o.crs.empty()) {
        h.crs = crs_from_definition(o.crs, name_, "crs");
        h.crs_source = fmt::format("{} {} WKT VLR", kProjectionUserId, kWktRecordId);
        std::vector<uint8_t> wkt(h.crs.wkt.begin(), h.crs.wkt.end());
        wkt.push_back(0);
        if (wkt.size() > std::numeric_limits<uint16_t>::max())
            throw InputError(
                name_, fmt::format("crs: the WKT is {} bytes, more than a VLR holds", wkt.size()));
        h.vlrs.push_back(
            make_vlr(kProjectionUserId, kWktRecordId, "OGC coordinate system WKT", std::move(wkt)));
        if (!v14) {
            const std::vector<uint16_t> keys = geotiff_keys_for(h.crs);
            if (!keys.empty()) {
                std::vector<uint8_t> data(keys.size() * 2);
                std::memcpy(data.data(), keys.data(), data.size());
                h.vlrs.push_back(make_vlr(kProjectionUserId, kGeoKeyDirectoryRecordId,
                                          "GeoTIFF GeoKeyDirectoryTag", std::move(data)));
            }
        }
    }
    if (!h.extra_fields.empty()) {
        std::vector<uint8_t> data(h.extra_fields.size() * kExtraBytesDescriptorSize);
        for (size_t i = 0; i < h.extra_fields.size(); ++i)
            encode_extra_bytes_descriptor(h.extra_fields[i],
                                          data.data() + i * kExtraBytesDescriptorSize);
        h.vlrs.push_back(
            make_vlr(kSpecUserId, kExtraBytesRecordId, "Extra bytes", std::move(data)));
    }
    for (const LasVlr& v : o.extra_vlrs) {
        if (v.user_id.size() > 16 || v.description.size() > 32 ||
            v.data.size() > std::numeric_limits<uint16_t>::max())
            throw InputError(
                name_,
                fmt::format(
                    "VLR {} {}: user id over 16, description over 32 characters or data over "
                    "65535 bytes ({} bytes)",
                    v.user_id, v.record_id, v.data.size()));
        h.vlrs.push_back(make_vlr(v.user_id, v.record_id, v.description, v.data));
    }
    uint64_t offset = h.header_size;
    for (LasVlr& v : h.vlrs) {
        v.data_offset = offset + kVlrHeaderSize;
        offset = v.data_offset + v.data_size;
    }
    h.number_of_vlrs = uint32_t(h.vlrs.size());
    h.offset_to_point_data = uint32_t(offset);

    std::error_code ec;
    if (path.has_parent_path() && !std::filesystem::is_directory(path.parent_path(), ec))
        throw InputError(name_, "output directory does not exist");
    file_.reset(std::fopen(partial_path_.c_str(), "wb"));
    if (!file_)
        throw InputError(partial_path_.string(),
                         fmt::format("cannot create: {}", std::strerror(errno)));
    buffer_ = encode_header(h);
    for (const LasVlr& v : h.vlrs) {
        uint8_t r[kVlrHeaderSize] = {};
        store_string(r + 2, 16, v.user_id);
        store<uint16_t>(r + 18, v.record_id);
        store<uint16_t>(r + 20, uint16_t(v.data_size));
        store_string(r + 22, 32, v.description);
        buffer_.insert(buffer_.end(), r, r + kVlrHeaderSize);
        buffer_.insert(buffer_.end(), v.data.begin(), v.data.end());
    }
    buffer_.reserve(kIoBufferBytes + h.point_record_length);
}

LasWriter::~LasWriter() {
    if (finished_) return;
    file_.reset();
    std::error_code ec;
    std::filesystem::remove(partial_path_, ec);
}

void LasWriter::fail_point(std::string_view field, const std::string& problem) const {
    throw InputError(name_, fmt::format("point {}: {} {}", header_.point_count, field, problem));
}

void LasWriter::write(const LasPoint& p, std::span<const uint8_t> extra) {
    PG_DCHECK(!finished_);
    PG_DCHECK(extra.empty() || extra.size() == header_.extra_bytes_size);
    LasHeader& h = header_;
    const int format = h.point_format;
    const bool legacy = format <= 5;
    if (legacy && h.point_count >= std::numeric_limits<uint32_t>::max())
        fail_point("number_of_point_records", "would exceed the 32-bit count of LAS 1.2");

    // Everything is checked before the buffer or the header changes; messages are formatted
    // only on failure.
    const double v[3] = {p.x, p.y, p.z};
    int32_t q[3];
    for (int a = 0; a < 3; ++a) {
        const double steps = std::round((v[a] - h.offset[a]) / h.scale[a]);
        if (!(steps >= double(std::numeric_limits<int32_t>::min()) &&
              steps <= double(std::numeric_limits<int32_t>::max())))
            fail_point(axis_name(a), fmt::format("= {} is outside what scale {} and offset {} can "
                                                 "store in int32",
                                                 v[a], h.scale[a], h.offset[a]));
        q[a] = int32_t(steps);
    }
    const int max_return = legacy ? 7 : 15;
    if (p.return_number > max_return)
        fail_point("return_number", fmt::format("= {} does not fit point format {} (0-{})",
                                                p.return_number, format, max_return));
    if (p.number_of_returns > max_return)
        fail_point("number_of_returns", fmt::format("= {} does not fit point format {} (0-{})",
                                                    p.number_of_returns, format, max_return));
    if (legacy && p.classification > 31)
        fail_point("classification", fmt::format("= {} does not fit point format {} (0-31)",
                                                 p.classification, format));
    if (!legacy && p.scanner_channel > 3)
        fail_point("scanner_channel", fmt::format("= {} is outside 0-3", p.scanner_channel));
    const double scan_deg = p.scan_angle_rad / kDegToRad;
    const double scan_stored = std::round(legacy ? scan_deg : scan_deg / kScanAngleStepDeg);
    const int scan_max_deg = legacy ? kLegacyScanAngleMaxDeg : kScanAngleMaxDeg;
    if (!(std::abs(scan_stored) <= (legacy ? kLegacyScanAngleMaxDeg : kScanAngleMaxSteps)))
        fail_point("scan_angle",
                   fmt::format("= {} deg is outside ±{} deg", scan_deg, scan_max_deg));

    const size_t start = buffer_.size();
    buffer_.resize(start + h.point_record_length, 0);  // within the reserved capacity
    uint8_t* r = buffer_.data() + start;
    for (int a = 0; a < 3; ++a) {
        store<int32_t>(r + 4 * a, q[a]);
        const double stored = double(q[a]) * h.scale[a] + h.offset[a];  // as a reader sees it
        h.min[a] = any_point_ ? std::min(h.min[a], stored) : stored;
        h.max[a] = any_point_ ? std::max(h.max[a], stored) : stored;
    }
    store<uint16_t>(r + 12, p.intensity);
    size_t at = 0;
    if (legacy) {
        r[14] = uint8_t(p.return_number | (p.number_of_returns << 3) | (p.scan_direction << 6) |
                        (p.edge_of_flight_line << 7));
        r[15] =
            uint8_t(p.classification | (p.synthetic << 5) | (p.key_point << 6) | (p.withheld << 7));
        r[16] = uint8_t(int8_t(scan_stored));
        r[17] = p.user_data;
        store<uint16_t>(r + 18, p.point_source_id);
        at = 20;
        if (las_format_has_gps_time(format)) store<double>(r + at, p.gps_time_s), at += 8;
    } else {
        r[14] = uint8_t(p.return_number | (p.number_of_returns << 4));
        r[15] = uint8_t(p.synthetic | (p.key_point << 1) | (p.withheld << 2) | (p.overlap << 3) |
                        (p.scanner_channel << 4) | (p.scan_direction << 6) |
                        (p.edge_of_flight_line << 7));
        r[16] = p.classification;
        r[17] = p.user_data;
        store<int16_t>(r + 18, int16_t(scan_stored));
        store<uint16_t>(r + 20, p.point_source_id);
        store<double>(r + 22, p.gps_time_s);
        at = 30;
    }
    if (las_format_has_rgb(format)) {
        store<uint16_t>(r + at, p.red);
        store<uint16_t>(r + at + 2, p.green);
        store<uint16_t>(r + at + 4, p.blue);
        at += 6;
    }
    if (las_format_has_nir(format)) store<uint16_t>(r + at, p.nir), at += 2;
    if (las_format_has_wave_packet(format)) encode_wave_packet(p.wave, r + at);
    if (!extra.empty())
        std::memcpy(r + las_point_format_size(format), extra.data(),
                    std::min<size_t>(extra.size(), h.extra_bytes_size));

    if (p.return_number >= 1 && p.return_number <= (legacy ? 5 : 15))
        ++h.points_by_return[p.return_number - 1];
    ++h.point_count;
    any_point_ = true;
    if (buffer_.size() >= kIoBufferBytes) flush();
}

void LasWriter::flush() {
    if (buffer_.empty()) return;
    if (std::fwrite(buffer_.data(), 1, buffer_.size(), file_.get()) != buffer_.size())
        throw InputError(partial_path_.string(),
                         fmt::format("cannot write: {}", std::strerror(errno)));
    buffer_.clear();
}

void LasWriter::finish() {
    PG_CHECK(!finished_);
    flush();
    const std::vector<uint8_t> header = encode_header(header_);
    if (fseeko(file_.get(), 0, SEEK_SET) != 0 ||
        std::fwrite(header.data(), 1, header.size(), file_.get()) != header.size())
        throw InputError(partial_path_.string(),
                         fmt::format("cannot write the header: {}", std::strerror(errno)));
    if (std::fclose(file_.release()) != 0)
        throw InputError(partial_path_.string(),
                         fmt::format("cannot close: {}", std::strerror(errno)));
    std::error_code ec;
    std::filesystem::rename(partial_path_, final_path_, ec);
    if (ec) throw InputError(name_, "cannot rename the finished file into place: " + ec.message());
    finished_ = true;
}

}  // namespace photongate::products
