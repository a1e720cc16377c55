// photongate survey: the one-pass chain (no cube, no detections file) gives exactly the points
// of simulate → detect → points run through their files, and rejects detector options that
// need a detections file.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "tests/support/cli_support.h"

namespace {

namespace fs = std::filesystem;
const photongate::test::CliSession cli("survey");
using photongate::test::slurp;

// The point records of a LAS 1.4 file (header fields: offset to point data, record length,
// 64-bit point count).
std::string point_records(const fs::path& p) {
    const std::string b = slurp(p);
    uint32_t off = 0;
    uint16_t rec = 0;
    uint64_t n = 0;
    std::memcpy(&off, b.data() + 96, 4);
    std::memcpy(&rec, b.data() + 105, 2);
    std::memcpy(&n, b.data() + 247, 8);
    EXPECT_EQ(b.size(), off + n * rec) << p;
    return b.substr(off, n * rec);
}

void write_inputs(const fs::path& dir, const std::string& detector) {
    fs::create_directories(dir);
    // A scanning single-pixel linear-mode survey over a tilted plane, 3000 pulses.
    std::ofstream(dir / "scene.json") << R"({
  "scene": {"origin": {"lat_deg": 43.0, "lon_deg": -81.0, "h_m": 300.0},
            "geometry": [{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, 0.34, 0.94],
                          "half_size_m": 600, "material": "ground"}],
            "materials": {"ground": {"brdf": "lambertian", "reflectance": 0.5}}},
  "instrument": {"source": {"pulse_energy_uj": 10, "pulse_fwhm_ns": 4, "divergence_mrad": 0.3, "prf_hz": 100000},
                 "receiver": {"aperture_diameter_m": 0.15, "optics_transmission": 0.8,
                              "focal_plane": {"rows": 1, "cols": 1, "ifov_urad": 600}},
                 "gate": {"mode": "range_tracking", "window_ns": 400, "delta_ns": 0.25}},
  "platform": {"flight_lines": [{"start_enu_m": [-20, 0, 500], "heading_deg": 90, "speed_mps": 50, "length_m": 40}],
               "mount": {"type": "triangle", "amplitude_deg": 20, "scan_rate_hz": 50}},
  "tasks": [{"start_s": 0.0, "pulses": 3000}]
})";
    std::ofstream(dir / "det.json") << detector;
}

TEST(Survey, GivesExactlyThePointsOfTheStagesWithoutTheirFiles) {
    const fs::path dir = cli.dir() / "same";
    write_inputs(
        dir,
        R"({"mode": "linear", "gain": 100, "thermal_noise_electrons": 10, "sample_period_ns": 1,
                          "adc_bits": 0, "threshold_sigma": 8, "discriminator": "peak", "max_returns": 2, "seed": 3})");
    const std::string d = dir.string() + "/";
    ASSERT_EQ(cli.run("simulate " + d + "scene.json -o " + d + "cube.h5 -q --overwrite").exit_code,
              0);
    ASSERT_EQ(cli.run("detect " + d + "cube.h5 --detector " + d + "det.json -o " + d +
                      "det.h5 -q --overwrite")
                  .exit_code,
              0);
    ASSERT_EQ(cli.run("points " + d + "det.h5 -o " + d + "stages.las -q --overwrite").exit_code, 0);
    const auto r = cli.run("survey " + d + "scene.json --detector " + d + "det.json -o " + d +
                           "survey.las --overwrite");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE((r.out + r.err).find("no cube, no detections file"), std::string::npos)
        << r.out << r.err;
    const std::string a = point_records(dir / "stages.las"), b = point_records(dir / "survey.las");
    EXPECT_GT(a.size(), 3000u * 30u);
    EXPECT_TRUE(a == b) << "survey points differ from the stages' (" << a.size() << " vs "
                        << b.size() << " bytes)";
    EXPECT_TRUE(fs::exists(dir / "survey.las.json"));
    // Nothing else was written beside the LAS file and its sidecar.
    int files = 0;
    for (const auto& e : fs::directory_iterator(dir))
        files += e.path().filename().string().rfind("survey", 0) == 0;
    EXPECT_EQ(files, 2);
}

TEST(Survey, DetectorOptionsThatNeedADetectionsFileAreConfigErrors) {
    const fs::path dir = cli.dir() / "bad";
    write_inputs(dir, R"({"mode": "linear", "waveform_output": true})");
    const std::string d = dir.string() + "/";
    const auto r =
        cli.run("survey " + d + "scene.json --detector " + d + "det.json -o " + d + "x.las");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("waveform_output"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "x.las"));
}

}  // namespace
