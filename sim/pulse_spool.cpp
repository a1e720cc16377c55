#include "sim/pulse_spool.h"

#include <fmt/format.h>
#include <zlib.h>

#include <cstring>
#include <type_traits>

#include "sim/core/error.h"

namespace photongate::sim {
namespace {

constexpr char kBegin[8] = {'P', 'G', 'S', 'P', 'O', 'O', 'L', '2'};
constexpr char kEnd[8] = {'P', 'G', 'S', 'P', 'E', 'N', 'D', '1'};
constexpr char kPulse[8] = {'P', 'G', 'P', 'U', 'L', 'S', 'E', '2'};
static_assert(std::is_trivially_copyable_v<PulseRecord>);

// Counts one pulse can hold: more is corruption, not a pulse.
constexpr uint64_t kMaxSpans = uint64_t(1) << 32, kMaxValues = uint64_t(1) << 36;
constexpr size_t kFixed = sizeof(PulseRecord) + 3 * sizeof(uint64_t) + 2 * sizeof(double);

uint32_t crc_of(const char* data, size_t bytes) {
    return uint32_t(crc32_z(crc32_z(0, Z_NULL, 0), reinterpret_cast<const Bytef*>(data), bytes));
}

void put_bytes(std::vector<char>& out, const void* data, size_t bytes) {
    const char* p = static_cast<const char*>(data);
    out.insert(out.end(), p, p + bytes);
}

// Decodes a payload whose CRC matched; false when its counts do not add up.
bool decode_payload(const std::vector<char>& payload, PulseOutput& o) {
    if (payload.size() < kFixed) return false;
    const char* p = payload.data();
    auto get = [&p](void* data, size_t bytes) {
        if (bytes) std::memcpy(data, p, bytes);
        p += bytes;
    };
    uint64_t counts[3];
    get(&o.record, sizeof o.record);
    get(counts, sizeof counts);
    if (counts[0] > kMaxSpans || counts[1] > kMaxValues || counts[2] > kMaxSpans) return false;
    const uint64_t bytes = kFixed + counts[0] * 4 * sizeof(uint32_t) + counts[1] * sizeof(float) +
                           counts[2] * sizeof(float);
    if (bytes != payload.size()) return false;
    SpanBuffer& s = o.spans;
    get(&s.total_counts, sizeof s.total_counts);
    get(&s.weighted_time_s, sizeof s.weighted_time_s);
    for (auto* v : {&s.row, &s.col, &s.first_bin, &s.length}) {
        v->resize(counts[0]);
        get(v->data(), v->size() * sizeof(uint32_t));
    }
    uint64_t in_spans = 0;
    for (uint32_t n : s.length) in_spans += n;
    if (in_spans != counts[1]) return false;
    s.values.resize(counts[1]);
    get(s.values.data(), s.values.size() * sizeof(float));
    o.background_rate_hz.resize(counts[2]);
    get(o.background_rate_hz.data(), o.background_rate_hz.size() * sizeof(float));
    return true;
}

}  // namespace

void append_pulse_frame(const PulseOutput& o, std::vector<char>& out) {
    const SpanBuffer& s = o.spans;
    const uint64_t counts[3] = {s.row.size(), s.values.size(), o.background_rate_hz.size()};
    const size_t head = out.size();
    put_bytes(out, kPulse, sizeof kPulse);
    const uint64_t no_length = 0;
    const uint32_t no_crc = 0;
    put_bytes(out, &no_length, sizeof no_length);  // both filled in below
    put_bytes(out, &no_crc, sizeof no_crc);
    const size_t start = out.size();
    put_bytes(out, &o.record, sizeof o.record);
    put_bytes(out, counts, sizeof counts);
    put_bytes(out, &s.total_counts, sizeof s.total_counts);
    put_bytes(out, &s.weighted_time_s, sizeof s.weighted_time_s);
    for (const auto* v : {&s.row, &s.col, &s.first_bin, &s.length})
        put_bytes(out, v->data(), v->size() * sizeof(uint32_t));
    put_bytes(out, s.values.data(), s.values.size() * sizeof(float));
    put_bytes(out, o.background_rate_hz.data(), o.background_rate_hz.size() * sizeof(float));
    const uint64_t length = out.size() - start;
    const uint32_t crc = crc_of(out.data() + start, length);
    std::memcpy(out.data() + head + sizeof kPulse, &length, sizeof length);
    std::memcpy(out.data() + head + sizeof kPulse + sizeof length, &crc, sizeof crc);
}

FrameRead read_pulse_frame(std::FILE* f, PulseOutput& o, std::vector<char>& payload,
                           uint64_t* end_count) {
    char tag[8];
    if (std::fread(tag, 1, sizeof tag, f) != sizeof tag) return FrameRead::kTorn;
    if (std::memcmp(tag, kEnd, sizeof tag) == 0) {
        uint64_t n = 0;
        if (std::fread(&n, 1, sizeof n, f) != sizeof n) return FrameRead::kTorn;
        if (end_count) *end_count = n;
        return FrameRead::kEnd;
    }
    if (std::memcmp(tag, kPulse, sizeof tag) != 0) return FrameRead::kTorn;
    uint64_t length = 0;
    uint32_t crc = 0;
    if (std::fread(&length, 1, sizeof length, f) != sizeof length ||
        std::fread(&crc, 1, sizeof crc, f) != sizeof crc)
        return FrameRead::kTorn;
    // The largest payload the count bounds allow; a longer one is a damaged length.
    if (length < kFixed || length > kFixed + kMaxSpans * 24 + kMaxValues * 4)
        return FrameRead::kTorn;
    // Read in pieces of at most 64 MiB, so a damaged length costs what the file holds, not what
    // it claims.
    payload.clear();
    for (uint64_t left = length; left > 0;) {
        const size_t piece = size_t(std::min<uint64_t>(left, uint64_t(64) << 20));
        const size_t at = payload.size();
        payload.resize(at + piece);
        if (std::fread(payload.data() + at, 1, piece, f) != piece) return FrameRead::kTorn;
        left -= piece;
    }
    if (crc_of(payload.data(), payload.size()) != crc) return FrameRead::kTorn;
    return decode_payload(payload, o) ? FrameRead::kPulse : FrameRead::kTorn;
}

SpoolSink::SpoolSink(std::filesystem::path path)
    : path_(std::move(path)), partial_(path_.string() + ".partial") {}

SpoolSink::~SpoolSink() {
    if (!file_) return;
    std::fclose(file_);
    std::error_code ec;
    std::filesystem::remove(partial_, ec);
}

void SpoolSink::begin(const CubeHeader& header, const std::vector<glm::dvec3>& los_rx, size_t) {
    header_ = header;
    los_rx_ = los_rx;
    file_ = std::fopen(partial_.c_str(), "wb");
    if (!file_)
        throw InputError(partial_.string(),
                         std::string("cannot create the spool file: ") + std::strerror(errno));
    std::setvbuf(file_, nullptr, _IOFBF, size_t(1) << 20);
    put(kBegin, sizeof kBegin);
}

void SpoolSink::put(const void* data, size_t bytes) {
    if (bytes && std::fwrite(data, 1, bytes, file_) != bytes)
        throw InputError(partial_.string(),
                         std::string("cannot write the spool file: ") + std::strerror(errno));
}

void SpoolSink::consume(size_t, const PulseOutput& o) {
    frame_.clear();
    append_pulse_frame(o, frame_);
    put(frame_.data(), frame_.size());
    ++pulses_;
    spans_ += o.spans.row.size();
    values_ += o.spans.values.size();
}

void SpoolSink::finish() {
    put(kEnd, sizeof kEnd);
    put(&pulses_, sizeof pulses_);
    const bool ok = std::fflush(file_) == 0;
    std::fclose(file_);
    file_ = nullptr;
    std::error_code ec;
    if (ok) std::filesystem::rename(partial_, path_, ec);
    if (!ok || ec) {
        std::filesystem::remove(partial_, ec);
        throw InputError(path_.string(), "cannot finish the spool file");
    }
}

SpoolReader::SpoolReader(const std::filesystem::path& path) : path_(path) {
    file_ = std::fopen(path.c_str(), "rb");
    if (!file_)
        throw InputError(path.string(),
                         std::string("cannot open the spool file: ") + std::strerror(errno));
    std::setvbuf(file_, nullptr, _IOFBF, size_t(1) << 20);
    char magic[8];
    if (std::fread(magic, 1, sizeof magic, file_) != sizeof magic ||
        std::memcmp(magic, kBegin, sizeof magic) != 0)
        throw InputError(path.string(), "not a photongate spool file");
}

SpoolReader::~SpoolReader() {
    if (file_) std::fclose(file_);
}

bool SpoolReader::next(PulseOutput& o) {
    if (done_) return false;
    uint64_t n = 0;
    switch (read_pulse_frame(file_, o, payload_, &n)) {
        case FrameRead::kPulse:
            ++read_;
            return true;
        case FrameRead::kEnd:
            if (n != read_)
                throw InputError(path_.string(),
                                 fmt::format("spool file ends after {} of {} pulses", read_, n));
            done_ = true;
            return false;
        case FrameRead::kTorn:
            break;
    }
    throw InputError(path_.string(),
                     fmt::format("spool file truncated or corrupt after {} pulses", read_));
}

}  // namespace photongate::sim
