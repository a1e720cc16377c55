#include "sim/core/version.h"

#include <dlfcn.h>
#include <fmt/format.h>
#include <sys/stat.h>

#include <cstring>

#ifndef PHOTONGATE_VERSION
#define PHOTONGATE_VERSION "0.0.0+unknown"
#endif

namespace photongate {

const char* software_version() {
    return PHOTONGATE_VERSION;
}

std::string build_fingerprint() {
    // The file holding this code: the photongate binary, or the Python module. dladdr names a
    // shared object by the path it was loaded from, but the main program by argv[0] (relative,
    // or a bare name found on PATH), so that one is read as /proc/self/exe. The key is the file
    // itself (device, inode, size, modification time), not how it was named.
    struct stat st {
    }, exe{};
    const bool have_exe = ::stat("/proc/self/exe", &exe) == 0;
    Dl_info info{};
    const bool named = dladdr(reinterpret_cast<void*>(&build_fingerprint), &info) != 0 &&
                       info.dli_fname && std::strchr(info.dli_fname, '/') != nullptr &&
                       ::stat(info.dli_fname, &st) == 0;
    if (!named) {
        if (!have_exe) return PHOTONGATE_VERSION;
        st = exe;
    }
    return fmt::format("{} (file {}:{}, {} bytes, modified {}.{:09d})", PHOTONGATE_VERSION,
                       uint64_t(st.st_dev), uint64_t(st.st_ino), uint64_t(st.st_size),
                       int64_t(st.st_mtim.tv_sec), st.st_mtim.tv_nsec);
}

}  // namespace photongate
