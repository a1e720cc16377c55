// Running the photongate binary from integration tests: a per-process scratch directory, the
// command's exit code and captured stdout/stderr, and reading a file whole.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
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
    const std::filesystem::path d = std::filesystem::temp_directory_path() /
                                    ("photongate_" + tag + "_" + std::to_string(::getpid()));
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
    const std::string cmd =
        std::string(PHOTONGATE_BINARY) + " " + args + " >" + out.string() + " 2>" + err.string();
    const int status = std::system(cmd.c_str());
    return {WEXITSTATUS(status), slurp(out), slurp(err)};
}

inline nlohmann::json read_json(const std::filesystem::path& p) {
    return nlohmann::json::parse(slurp(p));
}

// One test file's `photongate`: its scratch directory (cli_scratch_dir), a runner there, and the
// flat-plane cube several files simulate first. `const CliSession cli("detect");` then
// `cli.dir()`, `cli.run(args)`.
class CliSession {
  public:
    explicit CliSession(std::string tag) : tag_(std::move(tag)) {}
    std::filesystem::path dir() const { return cli_scratch_dir(tag_); }
    CliResult run(const std::string& args) const { return run_cli(args, dir()); }
    // examples/flat_plane/scene.json with `pulses` pulses of 30 000 photons, simulated into
    // dir()/cube.h5 on the first call (the later calls' `pulses` must be the same).
    const std::filesystem::path& flat_plane_cube(int pulses) const {
        if (!cube_) {
            cube_ = dir() / "cube.h5";
            const CliResult r =
                run(std::string("simulate ") + PHOTONGATE_SOURCE_DIR +
                    "/examples/flat_plane/scene.json --photons 30000 --set "
                    "tasks[0].pulses=" +
                    std::to_string(pulses) + " -q --overwrite -o " + cube_->string());
            if (r.exit_code != 0) std::fprintf(stderr, "flat_plane_cube: %s\n", r.err.c_str());
            cube_pulses_ = pulses;
        }
        if (cube_pulses_ != pulses) {  // one cube a session: a test bug
            std::fprintf(stderr, "flat_plane_cube(%d) after flat_plane_cube(%d)\n", pulses,
                         cube_pulses_);
            std::abort();
        }
        return *cube_;
    }

  private:
    std::string tag_;
    mutable std::optional<std::filesystem::path> cube_;
    mutable int cube_pulses_ = 0;
};

// A small flat-terrain survey (examples/study/flat_dem.tif, 4×4 pixels, two flight lines of a
// few hundred pulses) as scene-file text; `platform_extra` is added to the platform object
// (e.g. `, "navigation_error": {...}`).
inline std::string small_flat_survey_scene(const std::string& source_dir,
                                           const std::string& platform_extra = "") {
    return R"({
  "scene": {"origin": {"lat_deg": 43.0, "lon_deg": -81.0, "h_m": 300.0},
            "geometry": [{"type": "dem", "path": ")" +
           source_dir + R"(/examples/study/flat_dem.tif", "material": "grass"}],
            "materials": {"grass": {"reflectance": 0.45}}},
  "instrument": {"source": {"pulse_energy_uj": 4, "pulse_fwhm_ns": 1.5, "divergence_mrad": 0.5, "prf_hz": 100},
                 "receiver": {"aperture_diameter_m": 0.08, "optics_transmission": 0.7,
                              "focal_plane": {"rows": 4, "cols": 4, "ifov_urad": 150}},
                 "gate": {"mode": "range_tracking", "window_ns": 100, "delta_ns": 0.5}},
  "platform": {"flight_lines": [{"start_enu_m": [-40, 10, 300], "heading_deg": 90, "speed_mps": 40,
                                 "length_m": 80, "count": 2, "spacing_m": 20, "turn_s": 2}],
               "mount": {"type": "sinusoidal", "amplitude_deg": 10, "scan_rate_hz": 2})" +
           platform_extra + R"(},
  "simulation": {"photons_per_pulse": 1500, "seed": 3, "max_bounces": 1}
})";
}

}  // namespace photongate::test
