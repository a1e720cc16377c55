// Running the photongate binary from integration tests: a per-process scratch directory, the
// command's exit code and captured stdout/stderr, and reading a file whole.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace photongate::test {

struct CliResult {
    int exit_code = -1;
    std::string out, err;
};

inline std::string slurp(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// /tmp/photongate_<tag>_<pid>: emptied on first use, left behind afterwards for inspection.
inline std::filesystem::path cli_scratch_dir(const std::string& tag) {
    const std::filesystem::path d = std::filesystem::temp_directory_path() / ("photongate_" + tag + "_" + std::to_string(::getpid()));
    static thread_local std::string done;
    if (done.find("|" + tag + "|") == std::string::npos) {
        std::filesystem::remove_all(d);
        std::filesystem::create_directories(d);
        done += "|" + tag + "|";
    }
    return d;
}

// `photongate ARGS` (ARGS go through the shell as written), stdout and stderr into `scratch`.
inline CliResult run_cli(const std::string& args, const std::filesystem::path& scratch) {
    static int counter = 0;
    const std::filesystem::path out = scratch / ("out" + std::to_string(counter) + ".txt");
    const std::filesystem::path err = scratch / ("err" + std::to_string(counter++) + ".txt");
    const std::string cmd = std::string(PHOTONGATE_BINARY) + " " + args + " >" + out.string() + " 2>" + err.string();
    const int status = std::system(cmd.c_str());
    return {WEXITSTATUS(status), slurp(out), slurp(err)};
}

}  // namespace photongate::test
