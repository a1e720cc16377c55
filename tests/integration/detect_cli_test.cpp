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
#include "tests/support/cli_support.h"

namespace {

namespace fs = std::filesystem;

using photongate::test::slurp;
using Result = photongate::test::CliResult;

fs::path dir() { return photongate::test::cli_scratch_dir("detect"); }
Result run(const std::string& args) { return photongate::test::run_cli(args, dir()); }

const std::string kSrc = PHOTONGATE_SOURCE_DIR;

const fs::path& cube() {
    static const fs::path c = [] {
        const fs::path p = dir() / "cube.h5";
        const Result r = run("simulate " + kSrc + "/examples/flat_plane/scene.json --photons 30000 --set tasks[0].pulses=6 -q --overwrite -o " + p.string());
        EXPECT_EQ(r.exit_code, 0) << r.err;
        return p;
    }();
    return c;
}

TEST(DetectCli, GeigerPresetIsDeterministicAcrossThreads) {
    const fs::path a = dir() / "g1.h5", b = dir() / "g2.h5";
    const std::string det = " --detector " + kSrc + "/examples/detectors/gmapd_32x32.json -q --overwrite";
    ASSERT_EQ(run("detect " + cube().string() + det + " --threads 1 -o " + a.string()).exit_code, 0);
    ASSERT_EQ(run("detect " + cube().string() + det + " --threads 2 -o " + b.string()).exit_code, 0);
    EXPECT_TRUE(slurp(a) == slurp(b));
    photongate::detect::DetectionsReader r(a);
    EXPECT_EQ(r.mode(), "geiger");
    EXPECT_EQ(r.pulses().size(), 6u);
    // The georeferencing columns alone (what `points` reads) equal the full table's.
    const photongate::detect::DetectionsReader g(a, photongate::detect::PulseColumns::kGeoreferencing);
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
        EXPECT_LT(d.time_s, r.cube_header().gate_start_s + r.cube_header().n_bins * r.cube_header().gate_delta_s);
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
    const Result info = run("info --json " + a.string());
    ASSERT_EQ(info.exit_code, 0) << info.err;
    const auto j = nlohmann::json::parse(info.out);
    EXPECT_EQ(j["mode"], "geiger");
    EXPECT_GT(j["detection_probability"].get<double>(), 0.0);
    EXPECT_EQ(j["counts_by_label"]["signal"].get<int>(), n);
}

TEST(DetectCli, LinearPresetRunsAndLabelsSignal) {
    const fs::path a = dir() / "l1.h5";
    const Result r = run("detect " + cube().string() + " --detector " + kSrc +
                         "/examples/detectors/linear_waveform.json -q --overwrite -o " + a.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    photongate::detect::DetectionsReader d(a);
    EXPECT_EQ(d.mode(), "linear");
    int signal = 0;
    for (const auto& x : d.detections()) signal += x.label == photongate::detect::Label::kSignal;
    EXPECT_GT(signal, 0);
}

TEST(DetectCli, AccumulationHistogramsHoldEveryFire) {
    const fs::path a = dir() / "acc.h5";
    const Result r = run("detect " + cube().string() + " --detector " + kSrc +
                         "/examples/detectors/gmapd_32x32.json --set accumulate_pulses=4 --set dead_time_ns=5 -q --overwrite -o " +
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

TEST(DetectCli, BadDetectorFilesAreClearErrors) {
    const fs::path bad = dir() / "bad.json";
    std::ofstream(bad) << R"({"mode": "geiger", "pde": 1.5})";
    Result r = run("detect " + cube().string() + " --detector " + bad.string() + " -o " + (dir() / "x.h5").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("pde = 1.5"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("[0, 1]"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir() / "x.h5"));
    std::ofstream(bad) << R"({"mode": "gieger"})";
    r = run("detect " + cube().string() + " --detector " + bad.string() + " -o " + (dir() / "x.h5").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("did you mean \"geiger\""), std::string::npos) << r.err;
    std::ofstream(bad) << R"({"mode": "linear", "gian": 50})";
    r = run("detect " + cube().string() + " --detector " + bad.string() + " -o " + (dir() / "x.h5").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("did you mean 'gain'"), std::string::npos) << r.err;
    // The calibration keys: a Geiger detector has no walk table; shots within their range.
    std::ofstream(bad) << R"({"mode": "geiger", "calibration": "t0_walk"})";
    r = run("detect " + cube().string() + " --detector " + bad.string() + " -o " + (dir() / "x.h5").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("calibration"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("t0_walk"), std::string::npos) << r.err;
    std::ofstream(bad) << R"({"mode": "linear", "calibration_shots": 10})";
    r = run("detect " + cube().string() + " --detector " + bad.string() + " -o " + (dir() / "x.h5").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("calibration_shots = 10"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("[1024, 1e+07]"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir() / "x.h5"));
    std::ofstream(bad) << R"({"mode": "linear", "calibration": "t0", "calibration_shots": 4096})";
    r = run("detect " + cube().string() + " --detector " + bad.string() + " -o " + (dir() / "x.h5").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("calibration_shots"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("t0_walk"), std::string::npos) << r.err;
    // The peak interpolation does nothing for another discriminator.
    std::ofstream(bad) << R"({"mode": "linear", "discriminator": "threshold", "peak_interpolation": "parabolic"})";
    r = run("detect " + cube().string() + " --detector " + bad.string() + " -o " + (dir() / "x.h5").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("peak_interpolation"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("\"discriminator\": \"peak\""), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir() / "x.h5"));
    // A detections file is not a cube.
    const fs::path g = dir() / "g1.h5";
    if (fs::exists(g)) {
        r = run("detect " + g.string() + " --detector " + kSrc + "/examples/detectors/gmapd_32x32.json -o " + (dir() / "y.h5").string());
        EXPECT_EQ(r.exit_code, 2);
        EXPECT_NE(r.err.find("not a photongate cube"), std::string::npos) << r.err;
    }
}

}  // namespace
