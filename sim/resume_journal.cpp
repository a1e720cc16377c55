#include "sim/resume_journal.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "sim/core/check.h"
#include "sim/core/error.h"
#include "sim/pulse_spool.h"

namespace photongate::sim {
namespace {

constexpr char kMagic[8] = {'P', 'G', 'J', 'R', 'N', 'L', '0', '1'};
constexpr char kHeader[8] = {'P', 'G', 'J', 'H', 'E', 'A', 'D', '1'};
constexpr uint64_t kMaxHeader = uint64_t(1) << 30;  // a resolved scene config is kilobytes

uint32_t crc_of(const std::string& s) {
    return uint32_t(
        crc32_z(crc32_z(0, Z_NULL, 0), reinterpret_cast<const Bytef*>(s.data()), s.size()));
}

void put_string(std::string& out, const std::string& s) {
    const uint64_t n = s.size();
    out.append(reinterpret_cast<const char*>(&n), sizeof n);
    out += s;
}

std::string header_frame(const JournalKey& key) {
    std::string payload;
    payload.append(reinterpret_cast<const char*>(&key.pulses), sizeof key.pulses);
    put_string(payload, key.software_version);
    put_string(payload, key.resolved_config);
    const uint64_t n = payload.size();
    const uint32_t crc = crc_of(payload);
    std::string frame(kMagic, sizeof kMagic);
    frame.append(kHeader, sizeof kHeader);
    frame.append(reinterpret_cast<const char*>(&n), sizeof n);
    frame.append(reinterpret_cast<const char*>(&crc), sizeof crc);
    return frame + payload;
}

// The key of an existing journal; nullopt when even its header is torn (a run killed at once).
std::optional<JournalKey> read_header(std::FILE* f) {
    char magic[8], tag[8];
    uint64_t n = 0;
    uint32_t crc = 0;
    if (std::fread(magic, 1, 8, f) != 8 || std::memcmp(magic, kMagic, 8) != 0 ||
        std::fread(tag, 1, 8, f) != 8 || std::memcmp(tag, kHeader, 8) != 0 ||
        std::fread(&n, 1, sizeof n, f) != sizeof n ||
        std::fread(&crc, 1, sizeof crc, f) != sizeof crc || n > kMaxHeader)
        return std::nullopt;
    std::string payload(n, '\0');
    if (std::fread(payload.data(), 1, n, f) != n || crc_of(payload) != crc) return std::nullopt;
    JournalKey key;
    size_t at = 0;
    auto get_u64 = [&](uint64_t& v) {
        if (payload.size() - at < sizeof v) return false;
        std::memcpy(&v, payload.data() + at, sizeof v);
        at += sizeof v;
        return true;
    };
    auto get_string = [&](std::string& s) {
        uint64_t len = 0;
        if (!get_u64(len) || payload.size() - at < len) return false;
        s.assign(payload.data() + at, len);
        at += len;
        return true;
    };
    if (!get_u64(key.pulses) || !get_string(key.software_version) ||
        !get_string(key.resolved_config) || at != payload.size())
        return std::nullopt;
    return key;
}

struct File {
    std::FILE* f = nullptr;
    ~File() {
        if (f) std::fclose(f);
    }
};

}  // namespace

ResumeJournal::ResumeJournal(const std::filesystem::path& cube, JournalKey key, ResumeMode mode)
    : path_(cube.string() + ".resume") {
    std::error_code ec;
    const bool exists = std::filesystem::exists(path_, ec);
    uint64_t keep = 0;  // bytes of the existing journal to keep (0: start a new one)
    if (mode != ResumeMode::kStartOver && exists) {
        File in{std::fopen(path_.c_str(), "rb")};
        if (!in.f)
            throw InputError(path_.string(), std::string("cannot open the resume journal: ") +
                                                 std::strerror(errno));
        std::setvbuf(in.f, nullptr, _IOFBF, size_t(1) << 20);
        const std::optional<JournalKey> old = read_header(in.f);
        if (!old) {
            note_ = fmt::format(
                "{} holds no complete header (the run stopped at once): starting "
                "from pulse 0",
                path_.string());
        } else if (mode == ResumeMode::kContinueIfSame &&
                   (old->software_version != key.software_version ||
                    old->resolved_config != key.resolved_config || old->pulses != key.pulses)) {
            note_ = fmt::format("replaced {}, the journal of another scene config or program",
                                path_.string());
        } else {
            if (old->software_version != key.software_version)
                throw InputError(
                    path_.string(),
                    fmt::format("the resume journal was written by photongate {} and this is {}, "
                                "whose pulses may differ: run without --resume to start over",
                                old->software_version, key.software_version));
            if (old->resolved_config != key.resolved_config || old->pulses != key.pulses)
                throw InputError(path_.string(),
                                 "the resume journal is of another scene config (the resolved "
                                 "config differs): run without --resume to start over");
            header_end_ = uint64_t(std::ftell(in.f));
            keep = header_end_;
            PulseOutput o;
            std::vector<char> payload;
            while (resumed_ < key.pulses &&
                   read_pulse_frame(in.f, o, payload) == FrameRead::kPulse &&
                   o.record.index == resumed_) {
                ++resumed_;
                keep = uint64_t(std::ftell(in.f));
            }
            note_ = fmt::format("{}: continuing after the {} finished pulse(s) it holds",
                                path_.string(), resumed_);
        }
    } else if (exists) {
        note_ = fmt::format(
            "replaced the resume journal of an earlier run, {} (without --resume "
            "a run starts from pulse 0)",
            path_.string());
    }
    if (keep > 0) {
        fd_ = ::open(path_.c_str(), O_WRONLY | O_CLOEXEC);
        if (fd_ < 0 || ::ftruncate(fd_, off_t(keep)) != 0 ||
            ::lseek(fd_, off_t(keep), SEEK_SET) != off_t(keep))
            throw InputError(path_.string(), std::string("cannot continue the resume journal: ") +
                                                 std::strerror(errno));
    } else {
        fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
        if (fd_ < 0)
            throw InputError(path_.string(), std::string("cannot create the resume journal: ") +
                                                 std::strerror(errno));
        const std::string head = header_frame(key);
        write_all(head.data(), head.size());
        header_end_ = head.size();
    }
    appended_ = resumed_;
    interrupt_note_.emplace(
        fmt::format("the finished pulses are kept in {} (simulate --resume, "
                    "or photongate run again, continues from them)",
                    path_.string()));
}

ResumeJournal::~ResumeJournal() {
    if (fd_ < 0) return;
    ::close(fd_);
    std::error_code ec;
    std::filesystem::remove(path_, ec);
}

void ResumeJournal::write_all(const char* data, size_t bytes) {
    while (bytes > 0) {
        const ssize_t n = ::write(fd_, data, bytes);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0)
            throw InputError(path_.string(), std::string("cannot write the resume journal: ") +
                                                 std::strerror(n < 0 ? errno : ENOSPC));
        data += n, bytes -= size_t(n);
    }
}

void ResumeJournal::replay(PulseSink& sink, Progress& progress) {
    if (resumed_ == 0) return;
    File in{std::fopen(path_.c_str(), "rb")};
    if (!in.f || std::fseek(in.f, long(header_end_), SEEK_SET) != 0)
        throw InputError(path_.string(),
                         std::string("cannot read the resume journal: ") + std::strerror(errno));
    std::setvbuf(in.f, nullptr, _IOFBF, size_t(1) << 20);
    PulseOutput o;
    std::vector<char> payload;
    for (uint64_t i = 0; i < resumed_; ++i) {
        if (read_pulse_frame(in.f, o, payload) != FrameRead::kPulse || o.record.index != i)
            throw InputError(
                path_.string(),
                fmt::format("the resume journal changed while it was read (pulse {})", i));
        sink.process(0, o);
        sink.consume(0, o);
        progress.advance();
    }
}

void ResumeJournal::append(const PulseOutput& out) {
    PG_CHECK(out.record.index == appended_);
    frame_.clear();
    append_pulse_frame(out, frame_);
    write_all(frame_.data(), frame_.size());
    ++appended_;
}

void ResumeJournal::complete() {
    if (fd_ < 0) return;
    ::close(fd_);
    fd_ = -1;
    std::error_code ec;
    std::filesystem::remove(path_, ec);
    interrupt_note_.reset();
}

void JournaledSink::begin(const CubeHeader& header, const std::vector<glm::dvec3>& los_rx,
                          size_t slots) {
    inner_.begin(header, los_rx, slots);
    journal_.replay(inner_, progress_);
}

void JournaledSink::consume(size_t slot, const PulseOutput& out) {
    inner_.consume(slot, out);
    journal_.append(out);
}

void JournaledSink::finish() {
    inner_.finish();
    journal_.complete();
}

}  // namespace photongate::sim
