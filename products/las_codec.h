// The byte-level LAS codec shared by products/las_*.cpp (not part of the API): the record and
// header sizes and ids of R15, little-endian loads and stores, and the parsers and encoders one
// concept's file provides to another's.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "products/las_header.h"
#include "products/las_point.h"
#include "products/raster_io.h"

namespace photongate::products::las_codec {

static_assert(std::endian::native == std::endian::little,
              "the LAS codec assumes a little-endian host");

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
inline const std::string kLazMessage = "LAZ compression marks remain after decompression";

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
inline std::string load_string(const uint8_t* p, size_t width) {
    const auto* c = reinterpret_cast<const char*>(p);
    return std::string(c, std::find(c, c + width, '\0'));
}
inline void store_string(uint8_t* p, size_t width, std::string_view s) {
    std::memcpy(p, s.data(), std::min(width, s.size()));
}

inline bool read_at(std::FILE* f, uint64_t pos, void* out, size_t n) {
    if (fseeko(f, off_t(pos), SEEK_SET) != 0) return false;
    return std::fread(out, 1, n, f) == n;
}

// las_extra_bytes.cpp
std::vector<ExtraBytesField> parse_extra_bytes(const LasVlr& vlr, uint16_t extra_bytes_size,
                                               const std::string& name);
void encode_extra_bytes_descriptor(const ExtraBytesField& f, uint8_t* d);
// las_point.cpp
void decode_wave_packet(const uint8_t* r, LasWavePacket& w);
void encode_wave_packet(const LasWavePacket& w, uint8_t* r);
void decode_point(const uint8_t* r, int format, const glm::dvec3& scale, const glm::dvec3& offset,
                  LasPoint& p);
// las_header.cpp
const char* axis_name(int axis);
LasHeader parse_header(std::FILE* f, uint64_t file_size, const std::string& name);
void parse_vlrs(std::FILE* f, LasHeader& h, const std::string& name);
void parse_evlrs(std::FILE* f, uint64_t file_size, LasHeader& h, const std::string& name);
void interpret_crs(LasHeader& h, const std::string& name);
std::vector<uint16_t> geotiff_keys_for(const CrsInfo& crs);
LasVlr make_vlr(std::string_view user_id, uint16_t record_id, std::string_view description,
                std::vector<uint8_t> data);
std::vector<uint8_t> encode_header(const LasHeader& h);

}  // namespace photongate::products::las_codec
