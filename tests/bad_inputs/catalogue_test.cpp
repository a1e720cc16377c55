// The bad-input catalogue (issue 13, item 2), part two: one table of malformed inputs across
// the scene and detector configs, trajectory CSV, OBJ, GeoTIFF, cube and detections HDF5, LAS
// and output paths. Each case is made from a good file, run through the command a user would
// run, and must exit non-zero (1 usage/config, 2 input) with a message that names the file, the
// key or record, and the problem; no case may crash, hang or say "internal error". Each runs
// under a 4 GiB address-space limit (prlimit): a case that tried a multi-GB allocation would
// fail with "internal error: out of memory" (a normal small run needs under 2 GiB; sanitizer
// builds reserve terabytes of shadow memory, so there the limit is off).
#include <gtest/gtest.h>

#include <cctype>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tests/bad_inputs/bad_input_support.h"
#include "tests/support/cli_support.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using photongate::test::CliResult;
using photongate::test::slurp;
using namespace photongate::test::bad;

const std::string kLas = kSource + "/tests/data/real/autzen_trim.las";

CliResult run_quiet(const std::string& args) {
#ifdef PHOTONGATE_SANITIZED
    return run(args + " -q");
#else
    static int counter = 0;
    const fs::path out = temp_dir() / ("cat_out" + std::to_string(counter) + ".txt");
    const fs::path err = temp_dir() / ("cat_err" + std::to_string(counter++) + ".txt");
    // Two malloc arenas: glibc reserves 64 MiB of address space for each of up to 8 per core,
    // which on a many-core machine alone would pass the limit.
    const std::string cmd = "MALLOC_ARENA_MAX=2 prlimit --as=4294967296 -- " +
                            std::string(PHOTONGATE_BINARY) + " " + args + " -q >" + out.string() +
                            " 2>" + err.string();
    const int status = std::system(cmd.c_str());
    return {WEXITSTATUS(status), slurp(out), slurp(err)};
#endif
}

// The example scene as JSON to edit (its comments dropped).
json example() {
    return json::parse(slurp(kExample), nullptr, true, /*ignore_comments=*/true);
}

// The example with `edit` applied, written as `name`; returns its path.
std::string scene_with(const std::string& name, const std::function<void(json&)>& edit) {
    json d = example();
    edit(d);
    return write(name + ".json", d.dump(2)).string();
}

std::string scene_with_trajectory(const std::string& name, const std::string& csv) {
    const fs::path t = write(name + ".csv", csv);
    return scene_with(name, [&](json& d) {
        d["platform"] = {{"trajectory", {{"path", t.string()}}}};
    });
}

std::string scene_with_obj(const std::string& name, const std::string& obj) {
    const fs::path o = write(name + ".obj", obj);
    return scene_with(name, [&](json& d) {
        d["scene"]["geometry"][0] = {{"type", "obj"}, {"path", o.string()}, {"material", "soil"}};
    });
}

std::string scene_with_dem(const std::string& name, const fs::path& dem) {
    return scene_with(name, [&](json& d) {
        d["scene"]["geometry"][0] = {{"type", "dem"}, {"path", dem.string()}, {"material", "soil"}};
        // Over examples/study/flat_dem.tif (UTM 17N around 43° N, 81° W), so that a damaged copy
        // fails for its damage, not for lying elsewhere.
        d["scene"]["origin"] = {{"lat_deg", 43.0}, {"lon_deg", -81.0}, {"h_m", 300.0}};
    });
}

// A copy of `src` with `edit` applied to its bytes.
fs::path damaged(const std::string& name, const fs::path& src,
                 const std::function<void(std::string&)>& edit) {
    std::string b = slurp(src);
    edit(b);
    return write(name, b);
}

template <class T>
void put(std::string& b, size_t at, T v) {
    std::memcpy(b.data() + at, &v, sizeof v);
}

fs::path damaged_las(const std::string& name, const std::function<void(std::string&)>& edit) {
    return damaged(name + ".las", kLas, edit);
}

struct BadCase {
    std::string name;
    // Makes the inputs and returns the command's arguments.
    std::function<std::string()> command;
    int exit_code;
    // Substrings the message must hold (the file, the key or record, the problem).
    std::vector<std::string> names;
};

void PrintTo(const BadCase& c, std::ostream* os) {
    *os << c.name;
}

std::vector<BadCase> catalogue() {
    std::vector<BadCase> c;
    auto scene = [&](std::string name, std::function<void(json&)> edit,
                     std::vector<std::string> names) {
        c.push_back(
            {name, [name, edit] { return "validate " + scene_with(name, edit); }, 1, names});
    };
    // ---- scene config: keys, types, ranges, choices, references ----
    scene("UnknownKey", [](json& d) { d["scene"]["fog"] = 1; }, {"scene.fog", "unknown key"});
    scene("WrongType", [](json& d) { d["instrument"]["source"]["pulse_energy_uj"] = "ten"; },
          {"instrument.source.pulse_energy_uj", "must be a number"});
    scene("NegativeDivergence", [](json& d) { d["instrument"]["source"]["divergence_mrad"] = -1; },
          {"instrument.source.divergence_mrad", "= -1", "(0, 500]"});
    scene("UnknownBeamProfile",
          [](json& d) { d["instrument"]["source"]["beam_profile"] = "square"; },
          {"instrument.source.beam_profile", "\"square\"", "gaussian"});
    scene("MissingRequiredKey", [](json& d) { d["instrument"]["source"].erase("pulse_energy_uj"); },
          {"instrument.source.pulse_energy_uj", "required key is missing"});
    scene("NegativePulseCount", [](json& d) { d["tasks"][0]["pulses"] = -3; },
          {"tasks[0].pulses", "= -3"});
    scene("ZeroRows", [](json& d) { d["instrument"]["receiver"]["focal_plane"]["rows"] = 0; },
          {"instrument.receiver.focal_plane.rows", "= 0", "[1, 4096]"});
    scene("GateStopBeforeStart", [](json& d) { d["instrument"]["gate"]["stop_ns"] = 6000; },
          {"instrument.gate.stop_ns", "greater than start_ns"});
    scene("NanAsString", [](json& d) { d["instrument"]["source"]["prf_hz"] = "NaN"; },
          {"instrument.source.prf_hz", "must be a number"});
    scene("UnknownMaterial", [](json& d) { d["scene"]["geometry"][0]["material"] = "rock"; },
          {"scene.geometry[0].material", "\"rock\"", "no such material"});
    scene("VectorOfTwo",
          [](json& d) {
              d["scene"]["geometry"][0]["normal_enu"] = {0, 1};
          },
          {"scene.geometry[0].normal_enu", "list of 3 numbers"});
    scene("GeometryNotAnObject", [](json& d) { d["scene"]["geometry"][0] = "plane"; },
          {"scene.geometry[0]", "must be an object"});
    scene("ZeroNormal",
          [](json& d) {
              d["scene"]["geometry"][0]["normal_enu"] = {0, 0, 0};
          },
          {"scene.geometry[0].normal_enu"});
    scene("ReflectanceAboveOne",
          [](json& d) { d["scene"]["materials"]["soil"]["reflectance"] = 1.5; },
          {"scene.materials.soil.reflectance", "= 1.5"});
    scene("OriginLatitudeOutOfRange", [](json& d) { d["scene"]["origin"]["lat_deg"] = 91; },
          {"scene.origin.lat_deg", "= 91"});
    scene("UnknownGeometryType", [](json& d) { d["scene"]["geometry"][0]["type"] = "sphere"; },
          {"scene.geometry[0].type", "\"sphere\""});
    scene("PlatformTwoKinds", [](json& d) { d["platform"]["flight_lines"] = json::array(); },
          {"platform", "exactly one of"});
    scene("PhotonsBeyondMemory", [](json& d) { d["simulation"]["photons_per_pulse"] = 1e10; },
          {"simulation.photons_per_pulse", "GiB", "at most"});
    scene("PlatformTooHigh",
          [](json& d) {
              d["platform"]["static"]["position_enu_m"] = {0, 0, 2e6};
          },
          {"platform.static.position_enu_m", "[-1e+06, 1e+06] m"});
    c.push_back({"NotJson",
                 [] { return "validate " + write("not.json", "hello").string(); },
                 1,
                 {"not.json:1:1", "malformed JSON"}});
    c.push_back({"ConfigFileMissing",
                 [] { return "validate " + (temp_dir() / "none.json").string(); },
                 2,
                 {"none.json", "no such config file"}});
    c.push_back(
        {"TruncatedJson",
         [] { return "validate " + write("cut.json", slurp(kExample).substr(0, 400)).string(); },
         1,
         {"cut.json", "malformed JSON"}});
    // ---- trajectory CSV ----
    const std::string header = "time_s,lat_deg,lon_deg,h_m,roll_deg,pitch_deg,heading_deg\n";
    auto trajectory = [&](std::string name, std::string csv, std::vector<std::string> names) {
        c.push_back({name, [name, csv] { return "validate " + scene_with_trajectory(name, csv); },
                     2, names});
    };
    trajectory("TrajectoryOneSample", header + "0,43,-77.6,1150,0,0,0\n",
               {"TrajectoryOneSample.csv", "at least 2 samples"});
    trajectory(
        "TrajectoryMissingColumn",
        "time_s,lat_deg,lon_deg,h_m,roll_deg,pitch_deg\n0,43,-77.6,1150,0,0\n1,43,-77.6,1150,0,0\n",
        {"TrajectoryMissingColumn.csv:1", "heading_deg"});
    trajectory("TrajectoryNotANumber", header + "0,43,-77.6,1150,0,0,0\n1,abc,-77.6,1150,0,0,0\n",
               {"TrajectoryNotANumber.csv:3", "lat_deg", "'abc'"});
    trajectory("TrajectoryTimeRepeats", header + "0,43,-77.6,1150,0,0,0\n0,43,-77.6,1150,0,0,0\n",
               {"TrajectoryTimeRepeats.csv:3", "time_s"});
    trajectory("TrajectoryLatitudeOutOfRange",
               header + "0,43,-77.6,1150,0,0,0\n1,95,-77.6,1150,0,0,0\n",
               {"TrajectoryLatitudeOutOfRange.csv:3", "lat_deg = 95"});
    trajectory("TrajectoryNanHeight", header + "0,43,-77.6,nan,0,0,0\n1,43,-77.6,1150,0,0,0\n",
               {"TrajectoryNanHeight.csv:2", "h_m", "'nan'"});
    trajectory("TrajectoryEmpty", "", {"TrajectoryEmpty.csv", "empty trajectory file"});
    c.push_back({"TrajectoryMissing",
                 [] {
                     return "validate " + scene_with("traj_missing", [](json& d) {
                                d["platform"] = {
                                    {"trajectory", {{"path", (temp_dir() / "none.csv").string()}}}};
                            });
                 },
                 1,
                 {"platform.trajectory.path", "none.csv", "no such file"}});
    // ---- OBJ ----
    auto obj = [&](std::string name, std::string text, std::vector<std::string> names) {
        c.push_back(
            {name, [name, text] { return "validate " + scene_with_obj(name, text); }, 2, names});
    };
    obj("ObjFaceIndexOutOfRange", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n",
        {"ObjFaceIndexOutOfRange.obj:4", "face index 7"});
    obj("ObjVertexNotANumber", "v 0 0 x\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        {"ObjVertexNotANumber.obj:1", "'x'"});
    obj("ObjNanVertex", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", {"ObjNanVertex.obj:2", "'nan'"});
    obj("ObjEmpty", "", {"ObjEmpty.obj", "no faces"});
    obj("ObjTwoVertexFace", "v 0 0 0\nv 1 0 0\nf 1 2\n", {"ObjTwoVertexFace.obj:3", "at least 3"});
    obj("ObjVertexBeyond50km", "v 0 0 0\nv 60000 0 0\nv 0 1 0\nf 1 2 3\n",
        {"ObjVertexBeyond50km.obj", "50 km"});
    // ---- GeoTIFF (DEM) ----
    c.push_back(
        {"DemNotARaster",
         [] { return "validate " + scene_with_dem("dem_text", write("dem.tif", "not a raster")); },
         2,
         {"dem.tif", "cannot open as a raster"}});
    c.push_back({"DemTruncated",
                 [] {
                     const std::string good = slurp(kSource + "/examples/study/flat_dem.tif");
                     return "validate " +
                            scene_with_dem("dem_cut",
                                           write("cut_dem.tif", good.substr(0, good.size() / 3)));
                 },
                 2,
                 {"cut_dem.tif", "failed reading rows"}});
    c.push_back(
        {"DemMissing",
         [] { return "validate " + scene_with_dem("dem_missing", temp_dir() / "none.tif"); },
         1,
         {"scene.geometry[0].path", "none.tif", "no such file"}});
    // ---- detector config ----
    c.push_back({"DetectorUnknownKey",
                 [] {
                     json d = json::parse(slurp(kLinear), nullptr, true, /*ignore_comments=*/true);
                     d["bogus"] = 1;
                     return "detect " + good_cube().string() + " --detector " +
                            write("det_bogus.json", d.dump()).string() + " -o " +
                            (temp_dir() / "d1.h5").string();
                 },
                 1,
                 {"det_bogus.json", "bogus", "unknown key"}});
    c.push_back({"DetectorFileMissing",
                 [] {
                     return "detect " + good_cube().string() + " --detector " +
                            (temp_dir() / "none_det.json").string() + " -o " +
                            (temp_dir() / "d2.h5").string();
                 },
                 2,
                 {"none_det.json", "no such config file"}});
    // ---- cube and detections files ----
    auto stage = [&](std::string name, std::string verb, std::function<fs::path()> input, int code,
                     std::vector<std::string> names) {
        c.push_back({name,
                     [verb, input, name] {
                         const std::string out =
                             (temp_dir() / (name + (verb == "points" ? ".las" : ".h5"))).string();
                         return verb + " " + input().string() +
                                (verb == "detect" ? " --detector " + kLinear : std::string()) +
                                " -o " + out;
                     },
                     code, names});
    };
    stage("CubeNotHdf5", "detect", [] { return write("text_cube.h5", "not hdf5"); }, 2,
          {"text_cube.h5", "not an HDF5 file"});
    stage("CubeTruncated", "detect",
          [] {
              return damaged("cut_cube.h5", good_cube(),
                             [](std::string& b) { b.resize(b.size() / 2); });
          },
          2, {"cut_cube.h5", "truncated"});
    stage("CubeMissing", "detect", [] { return temp_dir() / "none_cube.h5"; }, 2,
          {"none_cube.h5", "no such file"});
    stage("DetectionsGivenToDetect", "detect", [] { return good_detections(); }, 2,
          {"good_linear_det.h5", "not a photongate cube"});
    stage("CubeGivenToPoints", "points", [] { return good_cube(); }, 2,
          {"good_cube.h5", "not a photongate detections file"});
    stage("DetectionsTruncated", "points",
          [] {
              return damaged("cut_det.h5", good_detections(),
                             [](std::string& b) { b.resize(b.size() / 2); });
          },
          2, {"cut_det.h5", "truncated"});
    stage("DetectionsNotHdf5", "points",
          [] { return write("text_det.h5", "\x89HDF\r\n\x1a\n but not really"); }, 2,
          {"text_det.h5", "cannot open HDF5 file"});
    // ---- LAS (read by dem) ----
    auto las = [&](std::string name, std::function<void(std::string&)> edit,
                   std::vector<std::string> names) {
        c.push_back({name,
                     [name, edit] {
                         return "dem " + damaged_las(name, edit).string() + " -o " +
                                (temp_dir() / (name + ".tif")).string();
                     },
                     2, names});
    };
    las("LasWrongSignature", [](std::string& b) { b.replace(0, 4, "LASX"); },
        {"LasWrongSignature.las", "not a LAS file"});
    las("LasHeaderTruncated", [](std::string& b) { b.resize(100); },
        {"LasHeaderTruncated.las", "truncated header"});
    las("LasPointsTruncated", [](std::string& b) { b.resize(5000); },
        {"LasPointsTruncated.las", "number_of_point_records", "truncated points"});
    las("LasAbsurdHeaderSize", [](std::string& b) { put<uint16_t>(b, 94, 60000); },
        {"LasAbsurdHeaderSize.las", "header_size = 60000"});
    las("LasPointOffsetBeyondFile", [](std::string& b) { put<uint32_t>(b, 96, 1000000000u); },
        {"LasPointOffsetBeyondFile.las", "offset_to_point_data = 1000000000", "beyond the end"});
    las("LasUnknownPointFormat", [](std::string& b) { put<uint8_t>(b, 104, 42); },
        {"LasUnknownPointFormat.las", "point_data_format = 42"});
    las("LasRecordTooShort", [](std::string& b) { put<uint16_t>(b, 105, 3); },
        {"LasRecordTooShort.las", "point_data_record_length = 3"});
    las("LasZeroScale", [](std::string& b) { put<double>(b, 131, 0.0); },
        {"LasZeroScale.las", "x_scale_factor = 0"});
    las("LasNanScale", [](std::string& b) { put<double>(b, 131, std::nan("")); },
        {"LasNanScale.las", "x_scale_factor = nan"});
    las("LasInfiniteOffset", [](std::string& b) { put<double>(b, 155, 1.0 / 0.0); },
        {"LasInfiniteOffset.las", "x_offset = inf"});
    las("LasAbsurdPointCount", [](std::string& b) { put<uint32_t>(b, 107, 1000000000u); },
        {"LasAbsurdPointCount.las", "number_of_point_records = 1000000000"});
    las("LasAbsurdVlrCount", [](std::string& b) { put<uint32_t>(b, 100, 1000000u); },
        {"LasAbsurdVlrCount.las", "number_of_variable_length_records = 1000000"});
    las("LasUnknownVersion", [](std::string& b) { put<uint8_t>(b, 25, 9); },
        {"LasUnknownVersion.las", "1.9", "1.0-1.4"});
    c.push_back({"LasMissing",
                 [] {
                     return "dem " + (temp_dir() / "none.las").string() + " -o " +
                            (temp_dir() / "none_dem.tif").string();
                 },
                 2,
                 {"none.las", "no such file"}});
    // ---- outputs ----
    c.push_back({"OutputDirectoryMissing",
                 [] {
                     return "simulate " + kExample + " --photons 100 -o " +
                            (temp_dir() / "no_dir" / "x.h5").string();
                 },
                 2,
                 {"no_dir", "does not exist"}});
    c.push_back(
        // sysfs refuses new files even to root (a chmod'ed directory would not stop root):
        // EACCES, or EROFS in a container whose /sys is mounted read-only.
        {"OutputDirectoryNotWritable",
         [] { return "simulate " + kExample + " --photons 100 -o /sys/kernel/x.h5"; },
         2,
         {"/sys/kernel/x.h5", "cannot write"}});
    return c;
}

class Catalogue : public ::testing::TestWithParam<BadCase> {};

TEST_P(Catalogue, FailsWithAMessageNamingTheProblem) {
    const BadCase& b = GetParam();
    const CliResult r = run_quiet(b.command());
    EXPECT_EQ(r.exit_code, b.exit_code) << r.err;
    for (const auto& n : b.names)
        EXPECT_NE(r.err.find(n), std::string::npos) << "missing '" << n << "' in: " << r.err;
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
    EXPECT_LT(r.err.size(), 4000u) << "a message, not a dump";
}

INSTANTIATE_TEST_SUITE_P(BadInputs, Catalogue, ::testing::ValuesIn(catalogue()),
                         [](const ::testing::TestParamInfo<BadCase>& i) { return i.param.name; });

}  // namespace
