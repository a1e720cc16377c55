#include "products/las_reader.h"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>

#include "products/las_codec.h"
#include "products/laz_io.h"
#include "sim/core/check.h"
#include "sim/core/error.h"

namespace photongate::products {
using namespace las_codec;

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
}  // namespace photongate::products
