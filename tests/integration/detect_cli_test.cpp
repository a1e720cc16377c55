// photongate detect end to end: both presets on a simulated cube, determinism across thread
// counts, accumulation histograms, the detections layout read back with h5py-independent C++,
// and bad detector files.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "detect/detect_records.h"
#include "sim/core/h5.h"
#include "sim/sim_records.h"
#include "tests/support/cli_support.h"

namespace {

namespace fs = std::filesystem;
const photongate::test::CliSession cli("detect");

using photongate::test::slurp;
using Result = photongate::test::CliResult;

const std::string kSrc = PHOTONGATE_SOURCE_DIR;

TEST(DetectCli, GeigerPresetIsDeterministicAcrossThreads) {
    const fs::path a = cli.dir() / "g1.h5", b = cli.dir() / "g2.h5";
    const std::string det =
        " --detector " + kSrc + "/examples/detectors/gmapd_32x32.json -q --overwrite";
    ASSERT_EQ(
        cli.run("detect " + cli.flat_plane_cube(6).string() + det + " --threads 1 -o " + a.string())
            .exit_code,
        0);
    ASSERT_EQ(
        cli.run("detect " + cli.flat_plane_cube(6).string() + det + " --threads 2 -o " + b.string())
            .exit_code,
        0);
    EXPECT_TRUE(slurp(a) == slurp(b));
    photongate::detect::DetectionsReader r(a);
    EXPECT_EQ(r.mode(), "geiger");
    EXPECT_EQ(r.pulses().size(), 6u);
    // The georeferencing columns alone (what `points` reads) equal the full table's.
    const photongate::detect::DetectionsReader g(a,
                                                 photongate::detect::PulseColumns::kGeoreferencing);
    ASSERT_EQ(g.pulses().size(), r.pulses().size());
    EXPECT_EQ(g.detections().size(), r.detections().size());
    for (size_t i = 0; i < r.pulses().size(); ++i) {
        const auto &x = r.pulses()[i], &y = g.pulses()[i];
        EXPECT_EQ(y.index, x.index);
        EXPECT_EQ(y.emission_time_s, x.emission_time_s);
        EXPECT_EQ(y.mount_angles_rad, x.mount_angles_rad);
        EXPECT_EQ(y.reported_position_enu, x.reported_position_enu);
        EXPECT_EQ(y.reported_q_enu_from_body, x.reported_q_enu_from_body);
        EXPECT_EQ(y.flight_line, x.flight_line);
        EXPECT_EQ(y.span_start, x.span_start);
        EXPECT_EQ(y.span_count, x.span_count);
    }
    ASSERT_FALSE(r.detections().empty());
    // Framed readout: at most one fire per pixel and pulse; pulses in order.
    for (const auto& d : r.detections()) {
        EXPECT_EQ(d.return_count, 1);
        EXPECT_LT(d.time_s, r.cube_header().gate_start_s +
                                r.cube_header().n_bins * r.cube_header().gate_delta_s);
    }
    // Signal detections lie inside the return (2·1000 m / c ± 5σ of pulse and jitter), and with
    // ~10 primary events per pixel the first one comes early in the pulse (first-photon bias).
    const double t0 = 2000.0 / 299792458.0, width = 5 * std::hypot(1e-9 / 2.3548, 0.35e-9);
    double sum = 0;
    int n = 0;
    for (const auto& d : r.detections())
        if (d.label == photongate::detect::Label::kSignal) {
            EXPECT_NEAR(d.time_s, t0, width);
            sum += d.time_s, ++n;
        }
    EXPECT_LT(sum / n, t0);
    const Result info = cli.run("info --json " + a.string());
    ASSERT_EQ(info.exit_code, 0) << info.err;
    const auto j = nlohmann::json::parse(info.out);
    EXPECT_EQ(j["mode"], "geiger");
    EXPECT_GT(j["detection_probability"].get<double>(), 0.0);
    EXPECT_EQ(j["counts_by_label"]["signal"].get<int>(), n);
}

TEST(DetectCli, LinearPresetRunsAndLabelsSignal) {
    const fs::path a = cli.dir() / "l1.h5";
    const Result r =
        cli.run("detect " + cli.flat_plane_cube(6).string() + " --detector " + kSrc +
                "/examples/detectors/linear_waveform.json -q --overwrite -o " + a.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    photongate::detect::DetectionsReader d(a);
    EXPECT_EQ(d.mode(), "linear");
    int signal = 0;
    for (const auto& x : d.detections()) signal += x.label == photongate::detect::Label::kSignal;
    EXPECT_GT(signal, 0);
}

TEST(DetectCli, AccumulationHistogramsHoldEveryFire) {
    const fs::path a = cli.dir() / "acc.h5";
    const Result r = cli.run("detect " + cli.flat_plane_cube(6).string() + " --detector " + kSrc +
                             "/examples/detectors/gmapd_32x32.json --set accumulate_pulses=4 --set "
                             "dead_time_ns=5 -q --overwrite -o " +
                             a.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    photongate::detect::DetectionsReader d(a);
    const photongate::h5::File f = photongate::h5::File::open(a);
    const auto dims = f.dims("accumulation/histogram");
    ASSERT_EQ(dims.size(), 4u);
    EXPECT_EQ(dims[0], 2u);  // 6 pulses in groups of 4: 4 + 2
    const auto h = f.read<uint32_t>("accumulation/histogram");
    uint64_t total = 0;
    for (uint32_t v : h) total += v;
    uint64_t in_gate = 0;
    const auto& hd = d.cube_header();
    for (const auto& x : d.detections()) {
        const double k = (x.time_s - d.pulses()[x.pulse].gate_start_s) / hd.gate_delta_s;
        in_gate += k >= 0 && k < hd.n_bins;
    }
    EXPECT_EQ(total, in_gate);
    EXPECT_EQ(f.read<uint64_t>("accumulation/pulses"), (std::vector<uint64_t>{4, 2}));
}

// The solar background end to end (issue 12, item 4): a sunlit Lambertian plane, a gate that
// closes before the ground return (so every fire is noise), the cube's per-pixel background
// rates b, and a framed Geiger array (one fire per pixel per pulse, no crosstalk). Each
// pixel-pulse fires with p = 1 − exp(−(η b + d) T) and a fire is labelled background with
// probability η b / (η b + d): both counts are sums of independent Bernoullis, checked to 5σ.
// The rates themselves are the closed form's (tests/physics/sun_test.cpp).
TEST(DetectCli, SunlitGroundFiresAGeigerArrayAtTheCubesBackgroundRate) {
    const fs::path scene = cli.dir() / "sunlit.json", c = cli.dir() / "sunlit.h5",
                   d = cli.dir() / "sunlit_det.h5";
    {
        std::ofstream f(scene);
        f << R"({
  "scene": {"origin": {"lat_deg": 43.0, "lon_deg": -77.6, "h_m": 150.0},
            "geometry": [{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, 0, 1], "half_size_m": 200, "material": "soil"}],
            "materials": {"soil": {"brdf": "lambertian", "reflectance": 0.4}},
            "sun": {"zenith_deg": 30, "azimuth_deg": 150, "irradiance_w_m2_nm": 0.64, "transmission": 0.7}},
  "instrument": {
    "source": {"wavelength_nm": 1064, "pulse_energy_uj": 10, "pulse_fwhm_ns": 1.0, "divergence_mrad": 0.5, "prf_hz": 20000},
    "receiver": {"aperture_diameter_m": 0.1, "optics_transmission": 0.8, "filter_bandwidth_nm": 1.0,
                 "focal_plane": {"rows": 32, "cols": 32, "ifov_urad": 50}},
    "gate": {"start_ns": 2800, "stop_ns": 3300, "delta_ns": 0.5}},
  "platform": {"static": {"position_enu_m": [0, 0, 500], "roll_deg": 0, "pitch_deg": 0, "heading_deg": 0}},
  "tasks": [{"start_s": 0.0, "pulses": 20}],
  "simulation": {"photons_per_pulse": 1000, "seed": 3}
})";
    }
    ASSERT_EQ(cli.run("simulate " + scene.string() + " -q --overwrite -o " + c.string()).exit_code,
              0);
    const double dark_hz = 2e5, pde = 0.3;
    const Result r =
        cli.run("detect " + c.string() + " --detector " + kSrc +
                "/examples/detectors/gmapd_32x32.json --set crosstalk_probability=0 --set "
                "dark_count_rate_hz=" +
                std::to_string(dark_hz) + " -q --overwrite -o " + d.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const photongate::sim::CubeReader cube(c);
    const auto& h = cube.header();
    const double armed_s = h.n_bins * h.gate_delta_s;
    double fires_mean = 0, fires_var = 0, bg_mean = 0, bg_var = 0, b_sum = 0;
    for (uint64_t p = 0; p < cube.pulses().size(); ++p)
        for (const float b : cube.background_rate_hz(p)) {
            b_sum += b;
            const double q = 1.0 - std::exp(-(pde * b + dark_hz) * armed_s);
            const double qb = q * pde * b / (pde * b + dark_hz);
            fires_mean += q;
            fires_var += q * (1 - q);
            bg_mean += qb;
            bg_var += qb * (1 - qb);
        }
    // Sunlit soil at 500 m fills every pixel: ~4e6 photons/s each (the sun test's closed form).
    EXPECT_GT(b_sum / (cube.pulses().size() * h.rows * h.cols), 1e6);
    const photongate::detect::DetectionsReader det(d);
    double fires = 0, background = 0;
    for (const auto& x : det.detections()) {
        fires += 1;
        background += x.label == photongate::detect::Label::kBackground;
        EXPECT_NE(x.label, photongate::detect::Label::kSignal);
    }
    EXPECT_NEAR(fires, fires_mean, 5 * std::sqrt(fires_var));
    EXPECT_NEAR(background, bg_mean, 5 * std::sqrt(bg_var));
    // `photongate info` reports the background.
    const Result info = cli.run("info " + c.string() + " --json");
    ASSERT_EQ(info.exit_code, 0) << info.err;
    const nlohmann::json j = nlohmann::json::parse(info.out);
    EXPECT_NEAR(j["background_rate_hz"]["mean"].get<double>(),
                b_sum / (cube.pulses().size() * h.rows * h.cols),
                1e-3 * b_sum / (cube.pulses().size() * h.rows * h.cols));
    EXPECT_DOUBLE_EQ(j["background_rate_hz"]["lit_fraction"].get<double>(), 1.0);
}

// Multiple returns through a canopy (issue 12, item 5): a single-pixel linear-mode waveform
// through a 10 m turbid canopy (LAI 1) standing 10 m above the ground shows the canopy and the
// ground as separate returns: every pulse's first return lies in the canopy's range interval
// and its last at the ground's range, with the empty 10 m between them below the threshold.
TEST(DetectCli, LinearWaveformThroughACanopyShowsCanopyAndGroundAsSeparateReturns) {
    const fs::path scene = cli.dir() / "canopy.json", c = cli.dir() / "canopy.h5",
                   d = cli.dir() / "canopy_det.h5";
    {
        std::ofstream f(scene);
        f << R"({
  "scene": {"origin": {"lat_deg": 43.0, "lon_deg": -77.6, "h_m": 150.0},
            "geometry": [{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, 0, 1], "half_size_m": 200, "material": "soil"}],
            "materials": {"soil": {"brdf": "lambertian", "reflectance": 0.3}},
            "media": [{"type": "box", "min_enu_m": [-100, -100, 10], "max_enu_m": [100, 100, 20], "leaf_area_density_m2_m3": 0.1,
                       "leaf_angle_distribution": "spherical", "leaf_reflectance": 0.45, "leaf_transmittance": 0.4}]},
  "instrument": {
    "source": {"wavelength_nm": 1064, "pulse_energy_uj": 20, "pulse_fwhm_ns": 3.0, "divergence_mrad": 0.3, "prf_hz": 2000},
    "receiver": {"aperture_diameter_m": 0.1, "optics_transmission": 0.8, "focal_plane": {"rows": 1, "cols": 1, "ifov_urad": 600}},
    "gate": {"start_ns": 3150, "stop_ns": 3380, "delta_ns": 0.25}},
  "platform": {"static": {"position_enu_m": [0, 0, 500], "roll_deg": 0, "pitch_deg": 0, "heading_deg": 0}},
  "tasks": [{"start_s": 0.0, "pulses": 40}],
  "simulation": {"photons_per_pulse": 4000, "seed": 3}
})";
    }
    ASSERT_EQ(cli.run("simulate " + scene.string() + " -q --overwrite -o " + c.string()).exit_code,
              0);
    const Result r =
        cli.run("detect " + c.string() + " --detector " + kSrc +
                "/examples/detectors/linear_waveform.json -q --overwrite -o " + d.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const photongate::detect::DetectionsReader det(d);
    std::vector<std::vector<double>> ranges(det.pulses().size());
    for (const auto& x : det.detections()) ranges[x.pulse].push_back(0.5 * 299792458.0 * x.time_s);
    for (size_t p = 0; p < ranges.size(); ++p) {
        ASSERT_GE(ranges[p].size(), 2u) << "pulse " << p;
        EXPECT_GT(ranges[p].front(), 479.0) << "pulse " << p;  // the canopy: 480–490 m
        EXPECT_LT(ranges[p].front(), 490.0) << "pulse " << p;
        EXPECT_NEAR(ranges[p].back(), 500.0, 0.5) << "pulse " << p;  // the ground
        for (size_t k = 1; k + 1 < ranges[p].size(); ++k)
            EXPECT_LT(ranges[p][k], 491.0) << "pulse " << p;
    }
}

// The forest example (examples/forest: turbid crowns over the hills, the sun up), one second of
// the first flight line over the stand: the cube is the same bytes for one and two threads
// (free paths and leaf sampling draw from each photon's own stream), the sun sets a background
// in every pixel, and the linear receiver finds later returns under the crowns.
TEST(DetectCli, ForestExampleIsThreadDeterministicAndGivesLaterReturns) {
    const std::string scene = kSrc + "/examples/forest/scene.json";
    const std::string common =
        " -q --overwrite --set 'tasks=[{\"start_s\": 0.5, \"pulses\": 150}]'";
    const fs::path a = cli.dir() / "forest1.h5", b = cli.dir() / "forest2.h5",
                   d = cli.dir() / "forest_det.h5";
    ASSERT_EQ(cli.run("simulate " + scene + common + " --threads 1 -o " + a.string()).exit_code, 0);
    ASSERT_EQ(cli.run("simulate " + scene + common + " --threads 2 -o " + b.string()).exit_code, 0);
    EXPECT_TRUE(slurp(a) == slurp(b)) << "forest cubes differ between 1 and 2 threads";
    const photongate::sim::CubeReader cube(a);
    double lit = 0, n = 0;
    for (uint64_t p = 0; p < cube.pulses().size(); ++p)
        for (const float bg : cube.background_rate_hz(p)) lit += bg > 0, n += 1;
    EXPECT_GT(lit / n, 0.5);
    const Result r =
        cli.run("detect " + a.string() + " --detector " + kSrc +
                "/examples/detectors/linear_waveform.json -q --overwrite -o " + d.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const photongate::detect::DetectionsReader det(d);
    double later = 0;
    for (const auto& x : det.detections()) later += x.return_number > 1;
    // Measured 3 % on the first 400 pulses over the stand; bare hills and roofs give none.
    EXPECT_GT(later / det.detections().size(), 0.01);
}

// The fog-bank example (examples/fog_bank: a fog box, a smoke plume as a voxel grid, a tree, the
// sun up): `photongate info` shows the fog's return and the background. Four pulses looking into
// the fog (0.060 s into the scan, 7° south of nadir) with and without the media: the fog spreads
// each pulse's arrival times (its volume return before the ground's) and dims the ground; the sun
// lights every pixel either way.
TEST(DetectCli, FogBankExampleShowsTheFogReturnAndTheBackgroundInInfo) {
    const std::string scene = kSrc + "/examples/fog_bank/scene.json";
    const std::string common =
        " -q --overwrite --set 'tasks=[{\"start_s\": 0.06, \"pulses\": 4}]' --set "
        "simulation.photons_per_pulse=2000";
    const fs::path fog = cli.dir() / "fog.h5", clear = cli.dir() / "clear.h5";
    ASSERT_EQ(cli.run("simulate " + scene + common + " -o " + fog.string()).exit_code, 0);
    ASSERT_EQ(cli.run("simulate " + scene + common + " --set 'scene.media=[]' -o " + clear.string())
                  .exit_code,
              0);
    const Result a = cli.run("info " + fog.string() + " --json"),
                 b = cli.run("info " + clear.string() + " --json");
    ASSERT_EQ(a.exit_code, 0) << a.err;
    ASSERT_EQ(b.exit_code, 0) << b.err;
    const nlohmann::json ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
    ASSERT_EQ(ja["pulses"].size(), 4u);
    for (size_t p = 0; p < 4; ++p) {
        const auto &x = ja["pulses"][p], &y = jb["pulses"][p];
        // Measured: 8.7-9.0 ns against 0.90-0.91 ns, and 0.70 of the clear pulse's counts.
        EXPECT_GT(x["arrival_std_s"].get<double>(), 5.0 * y["arrival_std_s"].get<double>())
            << "pulse " << p;
        EXPECT_LT(x["total_counts"].get<double>(), 0.9 * y["total_counts"].get<double>())
            << "pulse " << p;
    }
    EXPECT_DOUBLE_EQ(ja["background_rate_hz"]["lit_fraction"].get<double>(), 1.0);
    EXPECT_GT(ja["background_rate_hz"]["mean"].get<double>(), 1e6);
}

TEST(DetectCli, BadDetectorFilesAreClearErrors) {
    const fs::path bad = cli.dir() / "bad.json";
    std::ofstream(bad) << R"({"mode": "geiger", "pde": 1.5})";
    Result r = cli.run("detect " + cli.flat_plane_cube(6).string() + " --detector " + bad.string() +
                       " -o " + (cli.dir() / "x.h5").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("pde = 1.5"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("[0, 1]"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(cli.dir() / "x.h5"));
    std::ofstream(bad) << R"({"mode": "gieger"})";
    r = cli.run("detect " + cli.flat_plane_cube(6).string() + " --detector " + bad.string() +
                " -o " + (cli.dir() / "x.h5").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("did you mean \"geiger\""), std::string::npos) << r.err;
    std::ofstream(bad) << R"({"mode": "linear", "gian": 50})";
    r = cli.run("detect " + cli.flat_plane_cube(6).string() + " --detector " + bad.string() +
                " -o " + (cli.dir() / "x.h5").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("did you mean 'gain'"), std::string::npos) << r.err;
    // The calibration keys: a Geiger detector has no walk table; shots within their range.
    std::ofstream(bad) << R"({"mode": "geiger", "calibration": "t0_walk"})";
    r = cli.run("detect " + cli.flat_plane_cube(6).string() + " --detector " + bad.string() +
                " -o " + (cli.dir() / "x.h5").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("calibration"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("t0_walk"), std::string::npos) << r.err;
    std::ofstream(bad) << R"({"mode": "linear", "calibration_shots": 10})";
    r = cli.run("detect " + cli.flat_plane_cube(6).string() + " --detector " + bad.string() +
                " -o " + (cli.dir() / "x.h5").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("calibration_shots = 10"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("[1024, 1e+07]"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(cli.dir() / "x.h5"));
    std::ofstream(bad) << R"({"mode": "linear", "calibration": "t0", "calibration_shots": 4096})";
    r = cli.run("detect " + cli.flat_plane_cube(6).string() + " --detector " + bad.string() +
                " -o " + (cli.dir() / "x.h5").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("calibration_shots"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("t0_walk"), std::string::npos) << r.err;
    // The peak interpolation does nothing for another discriminator.
    std::ofstream(bad)
        << R"({"mode": "linear", "discriminator": "threshold", "peak_interpolation": "parabolic"})";
    r = cli.run("detect " + cli.flat_plane_cube(6).string() + " --detector " + bad.string() +
                " -o " + (cli.dir() / "x.h5").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("peak_interpolation"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("\"discriminator\": \"peak\""), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(cli.dir() / "x.h5"));
    // A detections file is not a cube.
    const fs::path g = cli.dir() / "g1.h5";
    if (fs::exists(g)) {
        r = cli.run("detect " + g.string() + " --detector " + kSrc +
                    "/examples/detectors/gmapd_32x32.json -o " + (cli.dir() / "y.h5").string());
        EXPECT_EQ(r.exit_code, 2);
        EXPECT_NE(r.err.find("not a photongate cube"), std::string::npos) << r.err;
    }
}

}  // namespace
