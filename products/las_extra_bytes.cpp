#include "products/las_extra_bytes.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "products/las_codec.h"
#include "sim/core/check.h"
#include "sim/core/error.h"

namespace photongate::products {
using namespace las_codec;

namespace {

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

}  // namespace

namespace las_codec {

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

}  // namespace las_codec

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
}  // namespace photongate::products
