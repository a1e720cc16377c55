#include "sim/core/journal.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>

#include "sim/core/error.h"
#include "sim/core/log.h"

namespace photongate {
namespace {

constexpr char kMagic[8] = {'P', 'G', 'J', 'R', 'N', 'L', '0', '1'};
constexpr char kHeader[9] = "PGJHEAD1";
constexpr uint64_t kMaxHeader = uint64_t(1) << 30;  // a resolved config is kilobytes
constexpr size_t kFrameHead = 8 + sizeof(uint64_t) + sizeof(uint32_t);

uint32_t crc_of(const char* data, size_t bytes) {
    return uint32_t(crc32_z(crc32_z(0, Z_NULL, 0), reinterpret_cast<const Bytef*>(data), bytes));
}

void put_string(std::vector<char>& out, const std::string& s) {
    const uint64_t n = s.size();
    put_bytes(out, &n, sizeof n);
    put_bytes(out, s.data(), s.size());
}

bool get_string(PayloadReader& in, std::string& s) {
    uint64_t n = 0;
    in.get(n);
    if (!in.ok() || n > in.left()) return false;
    s.resize(n);
    in.get(s.data(), n);
    return in.ok();
}

std::vector<char> header_bytes(const JournalKey& key) {
    std::vector<char> out(kMagic, kMagic + sizeof kMagic);
    const size_t head = begin_frame(out, kHeader);
    put_bytes(out, &key.records, sizeof key.records);
    put_string(out, key.software_version);
    put_string(out, key.inputs);
    end_frame(out, head);
    return out;
}

// The key of an existing journal; nullopt when even its header is torn (a run killed at once).
std::optional<JournalKey> read_header(std::FILE* f) {
    char magic[8], tag[8];
    std::vector<char> payload;
    if (std::fread(magic, 1, 8, f) != 8 || std::memcmp(magic, kMagic, 8) != 0 ||
        read_frame(f, tag, payload, kMaxHeader) != FrameRead::kFrame ||
        std::memcmp(tag, kHeader, 8) != 0)
        return std::nullopt;
    JournalKey key;
    PayloadReader in(payload);
    in.get(key.records);
    if (!get_string(in, key.software_version) || !get_string(in, key.inputs) || !in.done())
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

std::string files_identity(const std::vector<std::filesystem::path>& files) {
    std::string out;
    for (const std::filesystem::path& f : files) {
        struct stat st {};
        if (::stat(f.c_str(), &st) != 0) {
            out += fmt::format("{} (missing)\n", f.string());
            continue;
        }
        out += fmt::format("{} ({}:{}, {} bytes, modified {}.{:09d})\n", f.string(),
                           uint64_t(st.st_dev), uint64_t(st.st_ino), uint64_t(st.st_size),
                           int64_t(st.st_mtim.tv_sec), st.st_mtim.tv_nsec);
    }
    return out;
}

size_t begin_frame(std::vector<char>& out, const char (&tag)[9]) {
    const size_t head = out.size();
    out.resize(head + kFrameHead, 0);
    std::memcpy(out.data() + head, tag, 8);
    return head;
}

void end_frame(std::vector<char>& out, size_t head) {
    const size_t start = head + kFrameHead;
    const uint64_t length = out.size() - start;
    const uint32_t crc = crc_of(out.data() + start, length);
    std::memcpy(out.data() + head + 8, &length, sizeof length);
    std::memcpy(out.data() + head + 8 + sizeof length, &crc, sizeof crc);
}

FrameRead read_frame(std::FILE* f, char (&tag)[8], std::vector<char>& payload,
                     uint64_t max_payload) {
    uint64_t length = 0;
    uint32_t crc = 0;
    if (std::fread(tag, 1, 8, f) != 8 ||
        std::fread(&length, 1, sizeof length, f) != sizeof length ||
        std::fread(&crc, 1, sizeof crc, f) != sizeof crc || length > max_payload)
        return FrameRead::kTorn;
    // In pieces of at most 64 MiB, so a damaged count costs what the file holds, not what it
    // claims.
    payload.clear();
    for (uint64_t left = length; left > 0;) {
        const size_t piece = size_t(std::min<uint64_t>(left, uint64_t(64) << 20));
        const size_t at = payload.size();
        payload.resize(at + piece);
        if (std::fread(payload.data() + at, 1, piece, f) != piece) return FrameRead::kTorn;
        left -= piece;
    }
    return crc_of(payload.data(), payload.size()) == crc ? FrameRead::kFrame : FrameRead::kTorn;
}

ResumeJournal::ResumeJournal(const std::filesystem::path& output, JournalKey key, ResumeMode mode,
                             const char (&tag)[9], const std::string& command)
    : path_(output.string() + ".resume") {
    std::memcpy(tag_, tag, 8);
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
        const bool same_program = old && old->software_version == key.software_version;
        const bool same_inputs = old && old->inputs == key.inputs && old->records == key.records;
        if (!old) {
            note_ = fmt::format(
                "{} holds no complete header (the run stopped at once): starting "
                "from pulse 0",
                path_.string());
        } else if (mode == ResumeMode::kContinueIfSame && !(same_program && same_inputs)) {
            note_ = fmt::format("replaced {}, the journal of other inputs or another program",
                                path_.string());
        } else if (!same_program) {
            throw InputError(
                path_.string(),
                fmt::format("the resume journal was written by photongate {} and this is {}, "
                            "whose results may differ: run without --resume to start over",
                            old->software_version, key.software_version));
        } else if (!same_inputs) {
            throw InputError(path_.string(),
                             "the resume journal is of other inputs (the resolved config or the "
                             "input file differs): run without --resume to start over");
        } else {
            header_end_ = uint64_t(std::ftell(in.f));
            keep = header_end_;
            char got[8];
            std::vector<char> payload;
            while (resumed_ < key.records &&
                   read_frame(in.f, got, payload, UINT64_MAX) == FrameRead::kFrame &&
                   std::memcmp(got, tag_, 8) == 0 && payload.size() >= sizeof resumed_ &&
                   std::memcmp(payload.data(), &resumed_, sizeof resumed_) == 0) {
                ++resumed_;
                keep = uint64_t(std::ftell(in.f));
            }
            note_ = fmt::format("{}: continuing after the {} finished pulse(s) it holds",
                                path_.string(), resumed_);
        }
    } else if (exists) {
        note_ = fmt::format(
            "replaced the resume journal of an earlier run, {} (without --resume "
            "a run starts over)",
            path_.string());
    }
    // The descriptor is closed if this constructor throws (the destructor does not run then),
    // and a journal it created (whose header did not fit: a full disk) is removed.
    struct Closer {
        int& fd;
        const std::filesystem::path& path;
        bool armed = true, created = false;
        ~Closer() {
            if (!armed) return;
            if (fd >= 0) ::close(fd), fd = -1;
            if (created) ::unlink(path.c_str());
        }
    } closer{fd_, path_};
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
        closer.created = true;
        const std::vector<char> head = header_bytes(key);
        write_all(head.data(), head.size());
        header_end_ = head.size();
    }
    closer.armed = false;
    appended_ = resumed_;
    interrupt_note_.emplace(
        fmt::format("the finished pulses are kept in {} ({} continues from "
                    "them)",
                    path_.string(), command));
}

ResumeJournal::~ResumeJournal() {
    if (fd_ < 0) return;
    ::close(fd_);
    if (appended_ == 0) {  // (appended_ counts the resumed records too)
        // Nothing finished to resume from (a run that failed on its first record): a journal
        // kept now would only make the next run ask for --resume or --overwrite.
        ::unlink(path_.c_str());
        return;
    }
    try {
        log::warn("journal",
                  "kept {} with {} finished pulse(s): the same command with --resume "
                  "continues from them",
                  path_.string(), appended_);
    } catch (...) {  // nothing may leave a destructor that runs while an error unwinds
    }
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

void ResumeJournal::replay(
    const std::function<void(const std::vector<char>& payload, uint64_t index)>& each) {
    if (resumed_ == 0) return;
    File in{std::fopen(path_.c_str(), "rb")};
    if (!in.f || std::fseek(in.f, long(header_end_), SEEK_SET) != 0)
        throw InputError(path_.string(),
                         std::string("cannot read the resume journal: ") + std::strerror(errno));
    std::setvbuf(in.f, nullptr, _IOFBF, size_t(1) << 20);
    char got[8];
    std::vector<char> payload;
    for (uint64_t i = 0; i < resumed_; ++i) {
        if (read_frame(in.f, got, payload, UINT64_MAX) != FrameRead::kFrame ||
            std::memcmp(got, tag_, 8) != 0)
            throw InputError(
                path_.string(),
                fmt::format("the resume journal changed while it was read (record {})", i));
        each(payload, i);
    }
}

void ResumeJournal::append(const std::vector<char>& frame) {
    write_all(frame.data(), frame.size());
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

}  // namespace photongate
