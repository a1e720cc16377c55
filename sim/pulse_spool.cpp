#include "sim/pulse_spool.h"

#include <fmt/format.h>

#include <cstring>
#include <type_traits>

#include "sim/core/error.h"

namespace photongate::sim {
namespace {

constexpr char kBegin[8] = {'P', 'G', 'S', 'P', 'O', 'O', 'L', '2'};
constexpr char kEnd[9] = "PGSPEND2";
static_assert(std::is_trivially_copyable_v<PulseRecord>);

// Counts one pulse can hold: more is corruption, not a pulse.
constexpr uint64_t kMaxSpans = uint64_t(1) << 32, kMaxValues = uint64_t(1) << 36;
constexpr uint64_t kMaxPayload = sizeof(PulseRecord) + 5 * 8 + kMaxSpans * 20 + kMaxValues * 4;

}  // namespace

void append_pulse_frame(const PulseOutput& o, std::vector<char>& out) {
    const SpanBuffer& s = o.spans;
    const uint64_t counts[3] = {s.row.size(), s.values.size(), o.background_rate_hz.size()};
    const size_t head = begin_frame(out, kPulseFrame);
    put_bytes(out, &o.record, sizeof o.record);
    put_bytes(out, counts, sizeof counts);
    put_bytes(out, &s.total_counts, sizeof s.total_counts);
    put_bytes(out, &s.weighted_time_s, sizeof s.weighted_time_s);
    for (const auto* v : {&s.row, &s.col, &s.first_bin, &s.length})
        put_bytes(out, v->data(), v->size() * sizeof(uint32_t));
    put_bytes(out, s.values.data(), s.values.size() * sizeof(float));
    put_bytes(out, o.background_rate_hz.data(), o.background_rate_hz.size() * sizeof(float));
    end_frame(out, head);
}

bool decode_pulse(const std::vector<char>& payload, PulseOutput& o) {
    PayloadReader in(payload);
    uint64_t counts[3] = {};
    in.get(o.record);
    in.get(counts);
    if (!in.ok() || counts[0] > kMaxSpans || counts[1] > kMaxValues || counts[2] > kMaxSpans ||
        in.left() != 2 * sizeof(double) + counts[0] * 4 * sizeof(uint32_t) +
                         (counts[1] + counts[2]) * sizeof(float))
        return false;
    SpanBuffer& s = o.spans;
    in.get(s.total_counts);
    in.get(s.weighted_time_s);
    for (auto* v : {&s.row, &s.col, &s.first_bin, &s.length}) {
        v->resize(counts[0]);
        in.get(v->data(), v->size() * sizeof(uint32_t));
    }
    uint64_t in_spans = 0;
    for (uint32_t n : s.length) in_spans += n;
    if (in_spans != counts[1]) return false;
    s.values.resize(counts[1]);
    in.get(s.values.data(), s.values.size() * sizeof(float));
    o.background_rate_hz.resize(counts[2]);
    in.get(o.background_rate_hz.data(), o.background_rate_hz.size() * sizeof(float));
    return in.done();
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
    frame_.clear();
    const size_t head = begin_frame(frame_, kEnd);
    put_bytes(frame_, &pulses_, sizeof pulses_);
    end_frame(frame_, head);
    put(frame_.data(), frame_.size());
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
    char tag[8];
    if (read_frame(file_, tag, payload_, kMaxPayload) == FrameRead::kFrame) {
        if (std::memcmp(tag, kPulseFrame, 8) == 0 && decode_pulse(payload_, o)) {
            ++read_;
            return true;
        }
        uint64_t n = 0;
        if (std::memcmp(tag, kEnd, 8) == 0 && payload_.size() == sizeof n) {
            std::memcpy(&n, payload_.data(), sizeof n);
            if (n != read_)
                throw InputError(path_.string(),
                                 fmt::format("spool file ends after {} of {} pulses", read_, n));
            done_ = true;
            return false;
        }
    }
    throw InputError(path_.string(),
                     fmt::format("spool file truncated or corrupt after {} pulses", read_));
}

}  // namespace photongate::sim
