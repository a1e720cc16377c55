// The LAS files photongate writes, read back by independent public readers (npm, run with
// Node.js: copc for LAS 1.2 and 1.4, @loaders.gl/las for LAS 1.2; tests/support/npm): the same
// points, CRS and fields as our own reader sees.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "products/las_io.h"

namespace {

namespace fs = std::filesystem;
const std::string kSrc = PHOTONGATE_SOURCE_DIR;

fs::path dir() {
    static const fs::path d = [] {
        fs::path p =
            fs::temp_directory_path() / ("photongate_las_indep_" + std::to_string(::getpid()));
        fs::create_directories(p);
        return p;
    }();
    return d;
}

std::string run(const std::string& cmd) {
    const fs::path out = dir() / "stdout.txt";
    const int s =
        std::system((cmd + " >" + out.string() + " 2>" + (dir() / "stderr.txt").string()).c_str());
    EXPECT_EQ(WEXITSTATUS(s), 0) << cmd;
    std::ifstream in(out);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

const fs::path& detections() {
    static const fs::path d = [] {
        const std::string pg = PHOTONGATE_BINARY;
        const fs::path cube = dir() / "cube.h5", det = dir() / "det.h5";
        run(pg + " simulate " + kSrc +
            "/examples/survey/scene.json --photons 300 --set platform.flight_lines[0].length_m=30 "
            "-q --overwrite -o " +
            cube.string());
        run(pg + " detect " + cube.string() + " --detector " + kSrc +
            "/examples/detectors/gmapd_32x32.json --set dead_time_ns=20 -q --overwrite -o " +
            det.string());
        return det;
    }();
    return d;
}

void check_against_node(const std::string& version, int format) {
    ASSERT_TRUE(fs::exists(kSrc + "/tests/support/npm/node_modules/copc"))
        << "npm packages missing: run scripts/install-deps.sh";
    const fs::path las = dir() / ("p" + version + "_" + std::to_string(format) + ".las");
    run(std::string(PHOTONGATE_BINARY) + " points " + detections().string() + " --las-version " +
        version + " --point-format " + std::to_string(format) + " -q --overwrite -o " +
        las.string());
    photongate::products::LasReader ours(las);
    std::vector<uint8_t> extra;
    const auto pts = ours.read_all(&extra);
    ASSERT_GT(pts.size(), 500u);
    const auto j = nlohmann::json::parse(
        run("node " + kSrc + "/tests/support/npm/read_las.mjs " + las.string()));
    EXPECT_EQ(j["version"], version);
    EXPECT_EQ(j["format"], format);
    ASSERT_EQ(j["count"].get<size_t>(), pts.size());
    EXPECT_EQ(j["wkt"].get<std::string>(), ours.header().crs.wkt);
    ASSERT_EQ(j["points"].size(), pts.size());
    const auto* label = ours.header().extra_field("truth_label");
    ASSERT_NE(label, nullptr);
    for (size_t i = 0; i < pts.size(); ++i) {
        const auto& q = j["points"][i];
        const auto& p = pts[i];
        ASSERT_NEAR(q["X"].get<double>(), p.x, 1e-9) << i;
        ASSERT_NEAR(q["Y"].get<double>(), p.y, 1e-9) << i;
        ASSERT_NEAR(q["Z"].get<double>(), p.z, 1e-9) << i;
        ASSERT_EQ(q["Intensity"].get<int>(), p.intensity) << i;
        ASSERT_EQ(q["ReturnNumber"].get<int>(), p.return_number) << i;
        ASSERT_EQ(q["NumberOfReturns"].get<int>(), p.number_of_returns) << i;
        ASSERT_EQ(q["Classification"].get<int>(), p.classification) << i;
        ASSERT_EQ(q["PointSourceId"].get<int>(), p.point_source_id) << i;
        ASSERT_NEAR(q["GpsTime"].get<double>(), p.gps_time_s, 1e-12 * std::max(1.0, p.gps_time_s))
            << i;
        ASSERT_EQ(
            q["truth_label"].get<int>(),
            int(photongate::products::extra_bytes_value(
                *label, std::span<const uint8_t>(extra.data() + i * ours.header().extra_bytes_size,
                                                 ours.header().extra_bytes_size))))
            << i;
    }
    if (version == "1.2") {
        // @loaders.gl/las: positions as float32 (absolute coordinates: ulp 0.5 m at 4.7e6 m).
        ASSERT_TRUE(j.contains("loaders")) << j.value("loaders_error", "");
        EXPECT_EQ(j["loaders"]["count"].get<size_t>(), pts.size());
        const auto& f = j["loaders"]["first"];
        EXPECT_NEAR(f[0].get<double>(), pts.front().x, 0.5);
        EXPECT_NEAR(f[1].get<double>(), pts.front().y, 0.5);
        EXPECT_NEAR(f[2].get<double>(), pts.front().z, 1e-3);
        const auto& l = j["loaders"]["last"];
        EXPECT_NEAR(l[0].get<double>(), pts.back().x, 0.5);
        EXPECT_NEAR(l[1].get<double>(), pts.back().y, 0.5);
    } else {
        // It reads up to LAS 1.3 (STACK.md): it must refuse, not misread, our 1.4 file.
        EXPECT_TRUE(j.contains("loaders_error"));
    }
}

TEST(LasIndependent, Las14Format6ReadsTheSameInCopc) {
    check_against_node("1.4", 6);
}
TEST(LasIndependent, Las14Format7ReadsTheSameInCopc) {
    check_against_node("1.4", 7);
}
TEST(LasIndependent, Las12Format1ReadsTheSameInCopcAndLoadersGl) {
    check_against_node("1.2", 1);
}
TEST(LasIndependent, Las12Format3ReadsTheSameInCopcAndLoadersGl) {
    check_against_node("1.2", 3);
}

}  // namespace

namespace {

TEST(PointsCli, FiltersClassifyAndAreRecordedInTheFile) {
    const fs::path las = dir() / "filtered.las";
    run(std::string(PHOTONGATE_BINARY) + " points " + detections().string() +
        " --denoise-radius 1.5 --denoise-min-neighbors 3 --ground -q --overwrite -o " +
        las.string());
    photongate::products::LasReader r(las);
    const auto* v = r.header().find_vlr("photongate", 1);
    ASSERT_NE(v, nullptr);
    const auto history = nlohmann::json::parse(std::string(v->data.begin(), v->data.end()));
    ASSERT_EQ(history["filters"].size(), 2u);
    EXPECT_EQ(history["filters"][0]["type"], "density_noise");
    EXPECT_EQ(history["filters"][1]["type"], "approximate_progressive_morphological");
    std::map<int, uint64_t> classes;
    for (const auto& p : r.read_all()) ++classes[p.classification];
    EXPECT_GT(classes[2], 0u);
    EXPECT_EQ(classes[7], history["filters"][0]["removed"].get<uint64_t>());
    const auto side = nlohmann::json::parse(std::ifstream(las.string() + ".json"));
    EXPECT_EQ(side["filters"][0]["removed"], history["filters"][0]["removed"]);
}

}  // namespace
