// The per-point extra bytes of a LAS file (R15 §2.6.3, the LASF_Spec record 4 VLR): field
// descriptions and their scaled values. Part of products/las_io.h.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>

namespace photongate::products {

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
}  // namespace photongate::products
