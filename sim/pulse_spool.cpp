#include "sim/pulse_spool.h"

#include <fmt/format.h>

#include <cstring>
#include <type_traits>

#include "sim/core/error.h"

namespace photongate::sim {
namespace {

constexpr char kBegin[8] = {'P', 'G', 'S', 'P', 'O', 'O', 'L', '1'};
constexpr char kEnd[8] = {'P', 'G', 'S', 'P', 'E', 'N', 'D', '1'};
constexpr char kPulse[8] = {'P', 'G', 'P', 'U', 'L', 'S', 'E', '1'};
static_assert(std::is_trivially_copyable_v<PulseRecord>);

// Counts a spool can hold for one pulse: more is corruption, not a pulse.
constexpr uint64_t kMaxSpans = uint64_t(1) << 32, kMaxValues = uint64_t(1) << 36;

}  // namespace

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
    const SpanBuffer& s = o.spans;
    const uint64_t counts[3] = {s.row.size(), s.values.size(), o.background_rate_hz.size()};
    put(kPulse, sizeof kPulse);
    put(&o.record, sizeof o.record);
    put(counts, sizeof counts);
    put(&s.total_counts, sizeof s.total_counts);
    put(&s.weighted_time_s, sizeof s.weighted_time_s);
    put(s.row.data(), s.row.size() * sizeof(uint32_t));
    put(s.col.data(), s.col.size() * sizeof(uint32_t));
    put(s.first_bin.data(), s.first_bin.size() * sizeof(uint32_t));
    put(s.length.data(), s.length.size() * sizeof(uint32_t));
    put(s.values.data(), s.values.size() * sizeof(float));
    put(o.background_rate_hz.data(), o.background_rate_hz.size() * sizeof(float));
    ++pulses_;
    spans_ += s.row.size();
    values_ += s.values.size();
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
    get(magic, sizeof magic);
    if (std::memcmp(magic, kBegin, sizeof magic) != 0)
        throw InputError(path.string(), "not a photongate spool file");
}

SpoolReader::~SpoolReader() {
    if (file_) std::fclose(file_);
}

void SpoolReader::get(void* data, size_t bytes) {
    if (bytes && std::fread(data, 1, bytes, file_) != bytes)
        throw InputError(path_.string(),
                         fmt::format("spool file truncated after {} pulses", read_));
}

bool SpoolReader::next(PulseOutput& o) {
    if (done_) return false;
    char tag[8];
    get(tag, sizeof tag);
    if (std::memcmp(tag, kEnd, sizeof tag) == 0) {
        uint64_t n = 0;
        get(&n, sizeof n);
        if (n != read_)
            throw InputError(path_.string(),
                             fmt::format("spool file ends after {} of {} pulses", read_, n));
        done_ = true;
        return false;
    }
    if (std::memcmp(tag, kPulse, sizeof tag) != 0)
        throw InputError(path_.string(), fmt::format("spool file corrupt at pulse {}", read_));
    uint64_t counts[3];
    get(&o.record, sizeof o.record);
    get(counts, sizeof counts);
    if (counts[0] > kMaxSpans || counts[1] > kMaxValues || counts[2] > kMaxSpans)
        throw InputError(path_.string(), fmt::format("spool file corrupt at pulse {}", read_));
    SpanBuffer& s = o.spans;
    get(&s.total_counts, sizeof s.total_counts);
    get(&s.weighted_time_s, sizeof s.weighted_time_s);
    for (auto* v : {&s.row, &s.col, &s.first_bin, &s.length}) {
        v->resize(counts[0]);
        get(v->data(), v->size() * sizeof(uint32_t));
    }
    uint64_t in_spans = 0;
    for (uint32_t n : s.length) in_spans += n;
    if (in_spans != counts[1])
        throw InputError(path_.string(), fmt::format("spool file corrupt at pulse {}", read_));
    s.values.resize(counts[1]);
    get(s.values.data(), s.values.size() * sizeof(float));
    o.background_rate_hz.resize(counts[2]);
    get(o.background_rate_hz.data(), o.background_rate_hz.size() * sizeof(float));
    ++read_;
    return true;
}

}  // namespace photongate::sim
