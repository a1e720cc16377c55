#include "products/las_point.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "products/las_codec.h"
#include "sim/core/check.h"
#include "sim/core/error.h"
#include "sim/core/units.h"

namespace photongate::products {
using namespace las_codec;

namespace las_codec {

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

}  // namespace las_codec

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

LasFormatLimits las_format_limits(int format) {
    const bool legacy = format <= 5;
    return {uint8_t(legacy ? 7 : 15), uint8_t(legacy ? 31 : 255),
            legacy ? kLegacyScanAngleMaxDeg : kScanAngleMaxDeg};
}
}  // namespace photongate::products
