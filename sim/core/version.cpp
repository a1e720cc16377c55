#include "sim/core/version.h"

#include <dlfcn.h>
#include <fmt/format.h>
#include <sys/stat.h>

#ifndef PHOTONGATE_VERSION
#define PHOTONGATE_VERSION "0.0.0+unknown"
#endif

namespace photongate {

const char* software_version() {
    return PHOTONGATE_VERSION;
}

std::string build_fingerprint() {
    Dl_info info{};
    struct stat st {};
    if (dladdr(reinterpret_cast<void*>(&build_fingerprint), &info) == 0 || !info.dli_fname ||
        ::stat(info.dli_fname, &st) != 0)
        return PHOTONGATE_VERSION;
    return fmt::format("{} ({}, {} bytes, modified {}.{:09d})", PHOTONGATE_VERSION, info.dli_fname,
                       uint64_t(st.st_size), int64_t(st.st_mtim.tv_sec), st.st_mtim.tv_nsec);
}

}  // namespace photongate
