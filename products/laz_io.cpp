#include "products/laz_io.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "sim/core/error.h"

extern char** environ;

namespace photongate::products {

namespace {

constexpr uint16_t kLaszipRecordId = 22204;
constexpr size_t kVlrHeaderSize = 54;
constexpr size_t kMinHeaderSize = 227;
constexpr size_t kMaxStderrBytes = 2000;  // of the converter's message kept for the error
constexpr int kExitInput = 2;             // laz_to_las.mjs: the input is not readable LAZ

std::mutex converter_mutex;
std::optional<LazConverter> converter_override;

// The executable `program` names: itself if it contains '/', else the first match in `path`.
std::optional<std::filesystem::path> find_program(const std::filesystem::path& program,
                                                  const std::string& path) {
    if (program.string().find('/') != std::string::npos) return program;
    size_t start = 0;
    while (start <= path.size()) {
        const size_t end = std::min(path.find(':', start), path.size());
        const std::filesystem::path dir = path.substr(start, end - start);
        const std::filesystem::path candidate = (dir.empty() ? "." : dir) / program;
        if (::access(candidate.c_str(), X_OK) == 0) return candidate;
        start = end + 1;
    }
    return std::nullopt;
}

struct ChildResult {
    bool timed_out = false;
    int status = 0;       // waitpid status
    std::string stderr_;  // its first kMaxStderrBytes bytes
};

// Runs `argv` (argv[0] = executable path) with stdin and stdout on /dev/null and stderr
// captured, without a shell; kills it after `timeout`. The child is always reaped.
ChildResult run_child(const std::vector<std::string>& argv, Seconds timeout,
                      const std::string& name) {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0)
        throw InputError(name, fmt::format("LAZ: cannot create a pipe: {}", std::strerror(errno)));
    posix_spawn_file_actions_t actions;
    posix_spawnattr_t attr;
    posix_spawn_file_actions_init(&actions);
    posix_spawnattr_init(&attr);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 2);
    sigset_t none, defaults;
    sigemptyset(&none);
    sigemptyset(&defaults);
    sigaddset(&defaults, SIGPIPE);
    sigaddset(&defaults, SIGINT);
    sigaddset(&defaults, SIGTERM);
    posix_spawnattr_setsigmask(&attr, &none);
    posix_spawnattr_setsigdefault(&attr, &defaults);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    pid_t pid = -1;
    const int spawn_error =
        ::posix_spawn(&pid, argv[0].c_str(), &actions, &attr, args.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attr);
    ::close(fds[1]);
    if (spawn_error != 0) {
        ::close(fds[0]);
        throw InputError(name, fmt::format("LAZ input needs Node.js, but '{}' cannot be run: {}",
                                           argv[0], std::strerror(spawn_error)));
    }

    using Clock = std::chrono::steady_clock;
    const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(timeout.value()));
    const auto ms_left = [&] {
        const auto left =
            std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
        return int(std::clamp<int64_t>(left.count(), 0, 1000));
    };
    ChildResult r;
    char buf[4096];
    bool open = true;
    while (open && Clock::now() < deadline) {
        pollfd p{fds[0], POLLIN, 0};
        const int n = ::poll(&p, 1, ms_left());
        if (n < 0 && errno != EINTR) break;
        if (n <= 0) continue;
        const ssize_t got = ::read(fds[0], buf, sizeof buf);
        if (got < 0 && errno == EINTR) continue;
        if (got <= 0)
            open = false;  // EOF (or error): the child closed stderr, normally by exiting
        else if (r.stderr_.size() < kMaxStderrBytes)
            r.stderr_.append(
                buf, size_t(std::min<ssize_t>(got, ssize_t(kMaxStderrBytes - r.stderr_.size()))));
    }
    ::close(fds[0]);
    for (;;) {
        const pid_t w = ::waitpid(pid, &r.status, WNOHANG);
        if (w == pid) break;
        if (w < 0 && errno != EINTR) break;
        if (Clock::now() >= deadline) {
            r.timed_out = true;
            ::kill(pid, SIGKILL);
            while (::waitpid(pid, &r.status, 0) < 0 && errno == EINTR) {
            }
            break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return r;
}

// The converter's one-line reason, without the trailing newline.
std::string reason(std::string text) {
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r' || text.back() == ' '))
        text.pop_back();
    std::replace(text.begin(), text.end(), '\n', ' ');
    return text.empty() ? "no message" : text;
}

}  // namespace

LazConverter default_laz_converter() {
    LazConverter c;
    c.script = PHOTONGATE_LAZ_CONVERTER_SCRIPT;
    c.node_modules = PHOTONGATE_LAZ_NODE_MODULES_DIR;
    return c;
}

LazConverter laz_converter() {
    std::lock_guard lock(converter_mutex);
    return converter_override ? *converter_override : default_laz_converter();
}

void set_laz_converter(const LazConverter& converter) {
    std::lock_guard lock(converter_mutex);
    converter_override = converter;
}

bool is_laz_file(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    uint8_t h[kMinHeaderSize];
    if (!in.read(reinterpret_cast<char*>(h), sizeof h) || std::memcmp(h, "LASF", 4) != 0)
        return false;
    if (h[104] & 0xC0u) return true;
    uint16_t header_size;
    uint32_t point_offset, vlr_count;
    std::memcpy(&header_size, h + 94, 2);
    std::memcpy(&point_offset, h + 96, 4);
    std::memcpy(&vlr_count, h + 100, 4);
    uint64_t at = header_size;
    for (uint32_t i = 0; i < vlr_count && at + kVlrHeaderSize <= point_offset; ++i) {
        uint8_t v[kVlrHeaderSize];
        if (!in.seekg(std::streamoff(at)) || !in.read(reinterpret_cast<char*>(v), sizeof v))
            return false;
        uint16_t record_id, length;
        std::memcpy(&record_id, v + 18, 2);
        std::memcpy(&length, v + 20, 2);
        if (record_id == kLaszipRecordId && std::memcmp(v + 2, "laszip encoded", 15) == 0)
            return true;
        at += kVlrHeaderSize + length;
    }
    return false;
}

DecompressedLaz::DecompressedLaz(const std::filesystem::path& laz, const LazConverter& c) {
    const std::string name = laz.string();
    const std::optional<std::filesystem::path> node = find_program(c.node, c.search_path);
    if (!node)
        throw InputError(name, fmt::format("LAZ input needs Node.js, but '{}' is not in PATH "
                                           "(install it with scripts/install-deps.sh or set "
                                           "PHOTONGATE_NODE)",
                                           c.node.string()));
    std::error_code ec;
    if (!std::filesystem::is_regular_file(c.script, ec))
        throw InputError(name, fmt::format("LAZ converter '{}' does not exist (set "
                                           "PHOTONGATE_LAZ_CONVERTER)",
                                           c.script.string()));
    std::string tmpl =
        (std::filesystem::temp_directory_path(ec) / "photongate_laz_XXXXXX").string();
    if (ec || !::mkdtemp(tmpl.data()))
        throw InputError(name, fmt::format("LAZ: cannot create a temporary directory '{}': {}",
                                           tmpl, ec ? ec.message() : std::strerror(errno)));
    dir_ = tmpl;
    las_ = dir_ / "decompressed.las";
    try {
        convert(laz, c, *node);
    } catch (...) {
        std::filesystem::remove_all(dir_,
                                    ec);  // the destructor does not run for a throwing constructor
        throw;
    }
}

void DecompressedLaz::convert(const std::filesystem::path& laz, const LazConverter& c,
                              const std::filesystem::path& node) const {
    const std::string name = laz.string();
    std::error_code ec;

    const double mib = double(std::filesystem::file_size(laz, ec)) / (1024.0 * 1024.0);
    const Seconds timeout{std::max(c.min_timeout.value(), c.timeout_per_mib.value() * mib)};
    const ChildResult r =
        run_child({node.string(), c.script.string(), "--node-modules", c.node_modules.string(),
                   std::filesystem::absolute(laz, ec).string(), las_.string()},
                  timeout, name);
    if (r.timed_out)
        throw InputError(name, fmt::format("LAZ decompression (laz-perf) did not finish within "
                                           "{:g} s and was stopped",
                                           timeout.value()));
    if (WIFSIGNALED(r.status))
        throw InputError(name,
                         fmt::format("LAZ decompression (laz-perf) was killed by signal {}: {}",
                                     WTERMSIG(r.status), reason(r.stderr_)));
    const int code = WIFEXITED(r.status) ? WEXITSTATUS(r.status) : -1;
    if (code == kExitInput) throw InputError(name, "LAZ: " + reason(r.stderr_));
    if (code != 0)
        throw InputError(name,
                         fmt::format("LAZ decompression failed ({} exited with status {}): {}",
                                     c.script.filename().string(), code, reason(r.stderr_)));
    if (!std::filesystem::is_regular_file(las_, ec))
        throw InputError(name, "LAZ decompression reported success but wrote no file");
}

DecompressedLaz::~DecompressedLaz() {
    std::error_code ec;
    if (!dir_.empty()) std::filesystem::remove_all(dir_, ec);
}

}  // namespace photongate::products
