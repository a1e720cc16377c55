#include "products/las_writer.h"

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
    limits_ = las_format_limits(h.point_format);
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
    const LasFormatLimits& limits = limits_;
    const int max_return = limits.max_return_number;
    if (p.return_number > max_return)
        fail_point("return_number", fmt::format("= {} does not fit point format {} (0-{})",
                                                p.return_number, format, max_return));
    if (p.number_of_returns > max_return)
        fail_point("number_of_returns", fmt::format("= {} does not fit point format {} (0-{})",
                                                    p.number_of_returns, format, max_return));
    if (p.classification > limits.max_classification)
        fail_point("classification",
                   fmt::format("= {} does not fit point format {} (0-{})", p.classification, format,
                               limits.max_classification));
    if (!legacy && p.scanner_channel > 3)
        fail_point("scanner_channel", fmt::format("= {} is outside 0-3", p.scanner_channel));
    const double scan_deg = p.scan_angle_rad / kDegToRad;
    const double scan_stored = std::round(legacy ? scan_deg : scan_deg / kScanAngleStepDeg);
    const int scan_max_deg = limits.max_scan_angle_deg;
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
