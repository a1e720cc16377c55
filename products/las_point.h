// LAS point records (ASPRS LAS 1.4 R15, Tables 7-17): the point formats 0-10 and what each
// stores, the decoded point, and the limits every format puts on a point's fields (one table for
// the writer's checks and the points stage's clamps). Part of products/las_io.h.
#pragma once

#include <cstdint>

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

// What a point format can store (R15 §2.9): return numbers, classes and scan angles beyond these
// do not fit its fields. LasWriter refuses them; the points stage fits its values to them.
struct LasFormatLimits {
    uint8_t max_return_number;   // 7 (formats 0-5: 3-bit fields) or 15 (6-10: 4-bit)
    uint8_t max_classification;  // 31 (5 bits) or 255
    int max_scan_angle_deg;      // 90 (int8 whole degrees) or 180 (int16 steps of 0.006 deg)
};
LasFormatLimits las_format_limits(int format);

}  // namespace photongate::products
