// Small helpers shared by the unit tests: a self-removing temp directory and checks on the
// messages of config errors.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "sim/core/error.h"

namespace photongate::test {

// A real lidar file: the project's copy (tests/data/real/README.md: the BSD-licensed PDAL
// samples) if it has one, else ../shared/data/real/ next to the checkout (files the project
// cannot carry). Tests skip, naming the path, when neither exists.
inline std::filesystem::path real_data(const std::string& name) {
    const std::filesystem::path source(PHOTONGATE_SOURCE_DIR);
    const std::filesystem::path own = source / "tests" / "data" / "real" / name;
    if (std::filesystem::exists(own)) return own;
    return (source / ".." / "shared" / "data" / "real" / name).lexically_normal();
}

// Skips the test, naming the file, unless every named real file is there (real_data above).
#define PG_REQUIRE_REAL_DATA(...)                                                              \
    do {                                                                                       \
        for (const char* pg_name_ : {__VA_ARGS__})                                             \
            if (!std::filesystem::exists(::photongate::test::real_data(pg_name_)))             \
                GTEST_SKIP() << "no " << ::photongate::test::real_data(pg_name_)               \
                             << " (outside the project: tests/data/real/README.md says which " \
                                "files it carries)";                                           \
    } while (0)

// Running mean and variance (Welford).
struct Moments {
    double n = 0, mean = 0, m2 = 0;
    void add(double x) {
        n += 1;
        const double d = x - mean;
        mean += d / n;
        m2 += d * (x - mean);
    }
    double var() const { return m2 / (n - 1); }
};

// A fresh directory under the system temp dir, removed with everything in it.
class TempDir {
  public:
    explicit TempDir(const std::string& prefix = "photongate_test") {
        std::random_device rd;
        path_ = std::filesystem::temp_directory_path() /
                (prefix + "_" + std::to_string(rd()) + std::to_string(rd()));
        std::filesystem::create_directories(path_);
    }
    ~TempDir() {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    std::filesystem::path write(const std::string& name, const std::string& text) const {
        const std::filesystem::path p = path_ / name;
        std::ofstream(p, std::ios::binary) << text;
        return p;
    }
    std::filesystem::path operator/(const std::string& name) const { return path_ / name; }
    const std::filesystem::path& path() const { return path_; }

  private:
    std::filesystem::path path_;
};

// The what() of the ConfigError that `f` throws, or a test failure if it throws nothing.
inline std::string config_error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const ConfigError& e) {
        return e.what();
    }
    ADD_FAILURE() << "expected a ConfigError";
    return "";
}

// A config rule's message names the file, the key path, the offending value and the range.
inline void expect_names_all(const std::string& msg, const std::vector<std::string>& parts) {
    for (const auto& p : parts)
        EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
}

}  // namespace photongate::test
