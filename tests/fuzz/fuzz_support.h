// Shared by the libFuzzer harnesses (docs/reliability.md, "Fuzzing"). Each harness hands the
// fuzzer's bytes to one reader through a file, as the program gets them, and lets only
// photongate::Error escape silently: a refused input is the expected outcome. Anything else
// (another exception, an abort, a sanitizer report, a leak, a timeout, an allocation past
// libFuzzer's -malloc_limit_mb) is a finding.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include "sim/core/error.h"
#include "sim/core/log.h"

namespace photongate::fuzz {

// One scratch file per process (libFuzzer's -fork/-jobs workers are processes), under
// $TMPDIR or /tmp, overwritten by every input.
inline const std::filesystem::path& scratch_path(const char* suffix) {
    static const std::filesystem::path p = [suffix] {
        const char* dir = std::getenv("TMPDIR");
        return std::filesystem::path(dir && *dir ? dir : "/tmp") /
               ("photongate_fuzz_" + std::to_string(getpid()) + suffix);
    }();
    return p;
}

inline const std::filesystem::path& write_input(const uint8_t* data, size_t size,
                                                const char* suffix) {
    const std::filesystem::path& p = scratch_path(suffix);
    std::FILE* f = std::fopen(p.c_str(), "wb");
    if (!f) std::abort();
    if (size && std::fwrite(data, 1, size, f) != size) std::abort();
    std::fclose(f);
    return p;
}

// Runs `body`; a photongate::Error (the input refused with a message) is the expected end.
template <class F>
void expect_refusal_or_success(F&& body) {
    try {
        body();
    } catch (const Error&) {
    }
}

// Quiet: the messages of refused inputs are not findings.
inline void quiet() {
    log::configure(log::Level::kOff);
}

}  // namespace photongate::fuzz
