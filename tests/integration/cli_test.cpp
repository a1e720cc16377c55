// The photongate binary end to end on tiny scenes: determinism across thread counts, config
// errors that name the key path and range, refusal to overwrite, corrupt inputs, info output.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/support/cli_support.h"

namespace {

namespace fs = std::filesystem;
const photongate::test::CliSession cli("cli");

using photongate::test::slurp;
using RunResult = photongate::test::CliResult;

fs::path write_file(const std::string& name, const std::string& text) {
    const fs::path p = cli.dir() / name;
    std::ofstream(p) << text;
    return p;
}

const std::string kExample = std::string(PHOTONGATE_SOURCE_DIR) + "/examples/flat_plane/scene.json";

std::string example_with(const std::string& from, const std::string& to) {
    std::string s = slurp(kExample);
    const auto pos = s.find(from);
    EXPECT_NE(pos, std::string::npos) << from;
    return s.replace(pos, from.size(), to);
}

TEST(Cli, SimulateIsByteIdenticalForOneAndTwoThreads) {
    const fs::path a = cli.dir() / "t1.h5", b = cli.dir() / "t2.h5";
    const std::string common =
        kExample + " --photons 50000 --set tasks[0].pulses=3 --quiet --overwrite";
    ASSERT_EQ(cli.run("simulate " + common + " --threads 1 -o " + a.string()).exit_code, 0);
    ASSERT_EQ(cli.run("simulate " + common + " --threads 2 -o " + b.string()).exit_code, 0);
    const std::string x = slurp(a), y = slurp(b);
    ASSERT_GT(x.size(), 1000u);
    EXPECT_TRUE(x == y) << "cubes differ between 1 and 2 threads";
}

TEST(Cli, DifferentSeedsGiveDifferentCubes) {
    const fs::path a = cli.dir() / "s1.h5", b = cli.dir() / "s2.h5";
    const std::string common =
        kExample + " --photons 20000 --set tasks[0].pulses=1 --quiet --overwrite";
    ASSERT_EQ(cli.run("simulate " + common + " --seed 1 -o " + a.string()).exit_code, 0);
    ASSERT_EQ(cli.run("simulate " + common + " --seed 2 -o " + b.string()).exit_code, 0);
    EXPECT_FALSE(slurp(a) == slurp(b));
}

// Spaceborne returns (500 km: 3.34 ms after emission) with a picosecond spread: info pools the
// pulses' spreads without the Σw·t² − W·mean² cancellation, which at these times leaves nothing
// of a (20 ps)² variance (eps · mean² ≈ 2.5e-21 s²); against the pooled per-pulse values in
// long double.
TEST(Cli, InfoPoolsThePicosecondSpreadOfSpaceborneReturns) {
    const fs::path scene = write_file("orbit.json", R"({
  "scene": {"origin": {"lat_deg": 43.0, "lon_deg": -77.6, "h_m": 150.0},
            "geometry": [{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, 0, 1], "half_size_m": 200, "material": "m"}],
            "materials": {"m": {"brdf": "lambertian", "reflectance": 0.3}}},
  "instrument": {"source": {"pulse_energy_uj": 50, "pulse_fwhm_ns": 0.05, "divergence_mrad": 0.0175, "prf_hz": 10000},
                 "receiver": {"aperture_diameter_m": 0.8, "focal_plane": {"rows": 2, "cols": 2, "ifov_urad": 20}},
                 "gate": {"start_ns": 3335635, "stop_ns": 3335645, "delta_ns": 0.001}},
  "platform": {"static": {"position_enu_m": [0, 0, 500000]}},
  "tasks": [{"start_s": 0.0, "pulses": 12}],
  "simulation": {"photons_per_pulse": 1000, "seed": 3}
})");
    const fs::path cube = cli.dir() / "orbit.h5";
    const RunResult s =
        cli.run("simulate " + scene.string() + " -q --overwrite -o " + cube.string());
    ASSERT_EQ(s.exit_code, 0) << s.err;
    const RunResult r = cli.run("info --json " + cube.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    long double w = 0, wm = 0, m2 = 0;
    for (const auto& p : j["pulses"])
        w += p["total_counts"].get<double>(),
            wm += (long double)p["total_counts"].get<double>() * p["mean_arrival_s"].get<double>();
    const long double mean = wm / w;
    for (const auto& p : j["pulses"]) {
        const long double d = p["mean_arrival_s"].get<double>() - mean,
                          sd = p["arrival_std_s"].get<double>();
        m2 += p["total_counts"].get<double>() * (sd * sd + d * d);
    }
    const double expect_sd = double(std::sqrt(m2 / w));
    ASSERT_GT(expect_sd, 5e-12);
    ASSERT_LT(expect_sd, 1e-10);
    EXPECT_NEAR(j["mean_arrival_s"].get<double>(), double(mean), 1e-17);
    // The per-pulse values are printed to 17 digits: the pool agrees to float rounding of them.
    EXPECT_NEAR(j["arrival_std_s"].get<double>(), expect_sd, 1e-6 * expect_sd);
}

TEST(Cli, InfoJsonReportsShapeGateAndArrival) {
    const fs::path cube = cli.dir() / "info.h5";
    ASSERT_EQ(
        cli.run("simulate " + kExample +
                " --photons 20000 --set tasks[0].pulses=2 --quiet --overwrite -o " + cube.string())
            .exit_code,
        0);
    const RunResult r = cli.run("info --json " + cube.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["rows"], 32);
    EXPECT_EQ(j["n_bins"], 1500);
    EXPECT_EQ(j["n_pulses"], 2);
    EXPECT_EQ(j["pulses"].size(), 2u);
    EXPECT_NEAR(j["gate"]["delta_s"].get<double>(), 1e-10, 1e-22);
    EXPECT_NEAR(j["mean_arrival_s"].get<double>(), 2 * 1000.0 / 299792458.0, 1e-11);
    const RunResult h = cli.run("info " + cube.string());
    EXPECT_EQ(h.exit_code, 0);
    EXPECT_NE(h.out.find("arrival"), std::string::npos);
}

TEST(Cli, ExistingOutputIsNotReplacedWithoutOverwrite) {
    const fs::path cube = write_file("exists.h5", "precious");
    const RunResult r = cli.run("simulate " + kExample + " -o " + cube.string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("--overwrite"), std::string::npos) << r.err;
    EXPECT_EQ(slurp(cube), "precious");
}

TEST(Cli, OutOfRangeValueNamesFileKeyValueAndRange) {
    const fs::path p = write_file(
        "bad_energy.json", example_with("\"pulse_energy_uj\": 10", "\"pulse_energy_uj\": -5"));
    const RunResult r = cli.run("validate " + p.string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("bad_energy.json"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("instrument.source.pulse_energy_uj = -5"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("(0, 1e+09] uJ"), std::string::npos) << r.err;
}

TEST(Cli, UnknownKeyIsRejectedWithSuggestion) {
    const fs::path p =
        write_file("typo.json", example_with("\"divergence_mrad\"", "\"divergense_mrad\""));
    const RunResult r = cli.run("validate " + p.string());
    EXPECT_EQ(r.exit_code, 1);
    // The required key is reported missing first or the typo as unknown; either names the path.
    EXPECT_NE(r.err.find("instrument.source.diverge"), std::string::npos) << r.err;
    const fs::path q = write_file(
        "typo2.json", example_with("\"seed\": 1", "\"seed\": 1, \"photon_per_pulse\": 5"));
    const RunResult r2 = cli.run("validate " + q.string());
    EXPECT_EQ(r2.exit_code, 1);
    EXPECT_NE(r2.err.find("simulation.photon_per_pulse"), std::string::npos) << r2.err;
    EXPECT_NE(r2.err.find("did you mean 'photons_per_pulse'"), std::string::npos) << r2.err;
}

TEST(Cli, SetOverrideIsCheckedLikeTheFile) {
    const RunResult r = cli.run("validate " + kExample + " --set instrument.gate.delta_ns=0");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("instrument.gate.delta_ns = 0"), std::string::npos) << r.err;
    const RunResult ok =
        cli.run("validate " + kExample + " --set scene.materials.soil.reflectance=0.9");
    EXPECT_EQ(ok.exit_code, 0) << ok.err;
}

TEST(Cli, MalformedJsonGivesLineAndColumn) {
    const fs::path p =
        write_file("broken.json", "{\n  \"scene\": {\n    \"origin\": [1, 2,,]\n  }\n}\n");
    const RunResult r = cli.run("validate " + p.string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("broken.json:3:"), std::string::npos) << r.err;
}

TEST(Cli, MissingGeometryFileIsNamed) {
    const fs::path p = write_file(
        "missing_obj.json",
        example_with("{\"type\": \"plane\",",
                     "{\"type\": \"obj\", \"path\": \"nowhere.obj\"}, {\"type\": \"plane\","));
    const RunResult r = cli.run("validate " + p.string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("scene.geometry[0].path"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("nowhere.obj"), std::string::npos) << r.err;
}

TEST(Cli, CorruptCubeIsAnInputError) {
    const fs::path cube = cli.dir() / "full.h5";
    ASSERT_EQ(
        cli.run("simulate " + kExample +
                " --photons 5000 --set tasks[0].pulses=1 --quiet --overwrite -o " + cube.string())
            .exit_code,
        0);
    const std::string bytes = slurp(cube);
    const fs::path cut = write_file("cut.h5", bytes.substr(0, bytes.size() / 2));
    const RunResult r = cli.run("info " + cut.string());
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("cut.h5"), std::string::npos) << r.err;
    const fs::path junk = write_file("junk.h5", "not an hdf5 file at all");
    const RunResult j = cli.run("info " + junk.string());
    EXPECT_EQ(j.exit_code, 2);
    EXPECT_NE(j.err.find("not an HDF5 file"), std::string::npos) << j.err;
}

TEST(Cli, UnknownFlagIsAUsageError) {
    const RunResult r = cli.run("simulate " + kExample + " -o x.h5 --photonz 3");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("photonz"), std::string::npos) << r.err;
}

}  // namespace
