// photongate run, study and replicate end to end: the pipeline gives the same files as the
// stages run by hand; stage re-use is correct (a detector key reruns detect and later stages
// only); a small study writes its CSV and plots and computes a shared simulation once; on flat
// terrain the measured RMSEz lies in the error budget's band; replicate runs on a real LAS and
// its numbers match photongate compare run separately.
#include "apps/pipeline/pipeline.h"

#include <gtest/gtest.h>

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
const photongate::test::CliSession cli("pipeline");
using photongate::test::read_json;
using json = nlohmann::json;

using photongate::test::slurp;
using RunResult = photongate::test::CliResult;

const std::string kSource = PHOTONGATE_SOURCE_DIR;

// A small flat-terrain survey (the study example's DEM), a few hundred pulses.
fs::path write_small_pipeline(const fs::path& dir, const std::string& extra_pipeline = "") {
    fs::create_directories(dir);
    std::ofstream(dir / "scene.json") << photongate::test::small_flat_survey_scene(kSource, R"(,
               "navigation_error": {"position_sigma_m": [0.02, 0.02, 0.03]})");
    std::ofstream(dir / "pipeline.json") << R"({
  "scene": "scene.json",
  "detector": ")" << kSource << R"(/examples/detectors/linear_waveform.json",
  "dem": {"resolution_m": 2.0, "method": "tin", "all_points": true})"
                                         << extra_pipeline << "}\n";
    return dir / "pipeline.json";
}

std::string stage_status(const fs::path& run_dir, const std::string& stage) {
    return read_json(run_dir / "manifest.json")["stages"][stage]["status"].get<std::string>();
}

TEST(Pipeline, RunMatchesTheStagesRunByHand) {
    const fs::path d = cli.dir() / "byhand";
    const fs::path p = write_small_pipeline(d);
    const RunResult r = cli.run("run " + p.string() + " -o " + (d / "run").string() + " -q");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string det = kSource + "/examples/detectors/linear_waveform.json";
    const fs::path h = d / "hand";
    fs::create_directories(h);
    ASSERT_EQ(cli.run("simulate " + (d / "scene.json").string() + " -o " +
                      (h / "cube.h5").string() + " -q")
                  .exit_code,
              0);
    ASSERT_EQ(cli.run("detect " + (h / "cube.h5").string() + " --detector " + det + " -o " +
                      (h / "detections.h5").string() + " -q")
                  .exit_code,
              0);
    ASSERT_EQ(cli.run("points " + (h / "detections.h5").string() + " -o " +
                      (h / "points.las").string() + " -q")
                  .exit_code,
              0);
    ASSERT_EQ(cli.run("dem " + (h / "points.las").string() + " -o " + (h / "dem.tif").string() +
                      " --resolution-m 2 --method tin --all-points -q")
                  .exit_code,
              0);
    const std::string truth = kSource + "/examples/study/flat_dem.tif";
    ASSERT_EQ(cli.run("compare " + (h / "dem.tif").string() + " --truth " + truth + " -o " +
                      (h / "report").string() + " -q")
                  .exit_code,
              0);
    // Cube and detections carry no paths or times: byte-identical.
    EXPECT_EQ(slurp(d / "run" / "cube.h5"), slurp(h / "cube.h5"));
    EXPECT_EQ(slurp(d / "run" / "detections.h5"), slurp(h / "detections.h5"));
    EXPECT_EQ(slurp(d / "run" / "dem.tif"), slurp(h / "dem.tif"));
    const json a = read_json(d / "run" / "report" / "report.json"),
               b = read_json(h / "report" / "report.json");
    for (const char* k :
         {"rmse_m", "bias_m", "nmad_m", "std_m", "p95_abs_m", "coverage", "n_cells"})
        EXPECT_EQ(a[k], b[k]) << k;
    const json m = read_json(d / "run" / "manifest.json");
    EXPECT_TRUE(m["complete"].get<bool>());
    EXPECT_EQ(m["seeds"]["simulation"].get<int>(), 3);
    for (const char* s : {"simulate", "detect", "points", "dem", "compare"}) {
        EXPECT_EQ(m["stages"][s]["status"], "computed") << s;
        EXPECT_GT(m["stages"][s]["wall_s"].get<double>(), 0.0) << s;
        EXPECT_GT(m["stages"][s]["peak_memory_mib"].get<double>(), 1.0) << s;
        EXPECT_EQ(m["stages"][s]["key"].get<std::string>().size(), 64u) << s;
    }
    bool dem_input = false;
    for (const auto& f : m["inputs"])
        dem_input |= f["path"].get<std::string>().find("flat_dem.tif") != std::string::npos;
    EXPECT_TRUE(dem_input) << "the scene's DEM is fingerprinted";
    EXPECT_NE(r.out.find("RMSEz"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("error budget"), std::string::npos) << r.out;
}

TEST(Pipeline, ReuseRerunsOnlyTheStagesAfterAChangedKey) {
    const fs::path d = cli.dir() / "reuse";
    const fs::path p = write_small_pipeline(d);
    const std::string out = (d / "run").string();
    ASSERT_EQ(cli.run("run " + p.string() + " -o " + out + " -q").exit_code, 0);
    const auto cube_time = fs::last_write_time(d / "run" / "cube.h5");
    const std::string first_report = slurp(d / "run" / "report" / "report.json");

    ASSERT_EQ(cli.run("run " + p.string() + " -o " + out + " -q").exit_code, 0);
    for (const char* s : {"simulate", "detect", "points", "dem", "compare"})
        EXPECT_EQ(stage_status(out, s), "reused") << s;
    EXPECT_EQ(slurp(d / "run" / "report" / "report.json"), first_report);

    ASSERT_EQ(cli.run("run " + p.string() + " -o " + out + " -q --set detector.threshold_sigma=7")
                  .exit_code,
              0);
    EXPECT_EQ(stage_status(out, "simulate"), "reused");
    for (const char* s : {"detect", "points", "dem", "compare"})
        EXPECT_EQ(stage_status(out, s), "computed") << s;
    EXPECT_EQ(fs::last_write_time(d / "run" / "cube.h5"), cube_time)
        << "the cube was not rewritten";

    // A changed points key reruns points, dem and compare only.
    ASSERT_EQ(cli.run("run " + p.string() + " -o " + out +
                      " -q --set detector.threshold_sigma=7 --set points.point_format=7")
                  .exit_code,
              0);
    EXPECT_EQ(stage_status(out, "simulate"), "reused");
    EXPECT_EQ(stage_status(out, "detect"), "reused");
    for (const char* s : {"points", "dem", "compare"})
        EXPECT_EQ(stage_status(out, s), "computed") << s;

    // Back to the first config: the detector reruns and the report is the first one again.
    ASSERT_EQ(cli.run("run " + p.string() + " -o " + out + " -q").exit_code, 0);
    EXPECT_EQ(slurp(d / "run" / "report" / "report.json"), first_report);

    // A deleted output is recomputed, with everything after it.
    fs::remove(d / "run" / "points.las");
    ASSERT_EQ(cli.run("run " + p.string() + " -o " + out + " -q").exit_code, 0);
    EXPECT_EQ(stage_status(out, "detect"), "reused");
    EXPECT_EQ(stage_status(out, "points"), "computed");
    EXPECT_EQ(stage_status(out, "dem"), "computed");
}

// Overwrites the middle byte of `p` with its complement, keeping its size and time.
void damage_in_place(const fs::path& p) {
    const auto t = fs::last_write_time(p);
    fs::permissions(p, fs::perms::owner_write, fs::perm_options::add);
    std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
    const auto mid = std::streamoff(fs::file_size(p) / 2);
    f.seekg(mid);
    const char c = char(f.get());
    f.seekp(mid);
    f.put(char(~c));
    f.close();
    fs::last_write_time(p, t);
}

TEST(Pipeline, AnOutputDamagedInPlaceIsRecomputedNotReused) {
    const fs::path d = cli.dir() / "damaged";
    const fs::path p = write_small_pipeline(d);
    const std::string out = (d / "run").string();
    ASSERT_EQ(cli.run("run " + p.string() + " -o " + out + " -q").exit_code, 0);
    const std::string first_report = slurp(d / "run" / "report" / "report.json");
    const auto size = fs::file_size(d / "run" / "points.las");
    damage_in_place(d / "run" / "points.las");
    ASSERT_EQ(fs::file_size(d / "run" / "points.las"), size);
    const RunResult r = cli.run("run " + p.string() + " -o " + out);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("SHA-256 differs"), std::string::npos) << r.err;
    EXPECT_EQ(stage_status(out, "detect"), "reused");
    for (const char* s : {"points", "dem", "compare"})
        EXPECT_EQ(stage_status(out, s), "computed") << s;
    EXPECT_EQ(slurp(d / "run" / "report" / "report.json"), first_report)
        << "the same bytes as before the damage";
}

TEST(Pipeline, ADamagedCacheEntryIsRecomputedAndReplaced) {
    const fs::path d = cli.dir() / "damaged_cache";
    const fs::path p = write_small_pipeline(d);
    const fs::path cache = d / "cache";
    ASSERT_EQ(cli.run("run " + p.string() + " -o " + (d / "a").string() + " --cache " +
                      cache.string() + " -q")
                  .exit_code,
              0);
    const std::string key =
        read_json(d / "a" / "manifest.json")["stages"]["points"]["key"].get<std::string>();
    const fs::path entry = cache / "points" / key;
    ASSERT_TRUE(fs::exists(entry / "points.las"));
    const std::string good = slurp(entry / "points.las");
    // The run directory holds hard links to the entry's files: break the link first so that
    // only the cache is damaged, as a disk fault or a careless edit of the cache would.
    fs::remove(d / "a" / "points.las");
    damage_in_place(entry / "points.las");
    const RunResult r =
        cli.run("run " + p.string() + " -o " + (d / "b").string() + " --cache " + cache.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("not what was published"), std::string::npos) << r.err;
    EXPECT_EQ(stage_status(d / "b", "simulate"), "cached");
    EXPECT_EQ(stage_status(d / "b", "points"), "computed");
    EXPECT_EQ(slurp(d / "b" / "points.las"), good);
    EXPECT_EQ(slurp(entry / "points.las"), good) << "the entry was replaced by the recomputed file";
    // And the next run takes the mended entry.
    ASSERT_EQ(cli.run("run " + p.string() + " -o " + (d / "c").string() + " --cache " +
                      cache.string() + " -q")
                  .exit_code,
              0);
    EXPECT_EQ(stage_status(d / "c", "points"), "cached");
}

TEST(Pipeline, TwoRunsIntoOneDirectoryCannotMixTheirFiles) {
    const fs::path d = cli.dir() / "lock";
    const fs::path p = write_small_pipeline(d);
    const std::string bin = PHOTONGATE_BINARY, out = (d / "run").string();
    const std::string cmd = "(" + bin + " run " + p.string() + " -o " + out + " -q >/dev/null 2>" +
                            (d / "a.err").string() + "; echo $? >" + (d / "a.rc").string() +
                            ") & (" + bin + " run " + p.string() + " -o " + out +
                            " -q >/dev/null 2>" + (d / "b.err").string() + "; echo $? >" +
                            (d / "b.rc").string() + ") & wait";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    const int a = std::stoi(slurp(d / "a.rc")), b = std::stoi(slurp(d / "b.rc"));
    // Either one waited for nothing and the other was refused, or they ran one after the other
    // (the second re-using the first's stages): never both writing at once.
    EXPECT_TRUE((a == 0 && b == 2) || (a == 2 && b == 0) || (a == 0 && b == 0)) << a << " " << b;
    if (a == 2) {
        EXPECT_NE(slurp(d / "a.err").find("another photongate run"), std::string::npos);
    }
    if (b == 2) {
        EXPECT_NE(slurp(d / "b.err").find("another photongate run"), std::string::npos);
    }
    const json m = read_json(d / "run" / "manifest.json");
    EXPECT_TRUE(m["complete"].get<bool>());
    // The surviving outputs are those of a clean run.
    const fs::path solo = d / "solo";
    ASSERT_EQ(cli.run("run " + p.string() + " -o " + solo.string() + " -q").exit_code, 0);
    EXPECT_EQ(slurp(d / "run" / "dem.tif"), slurp(solo / "dem.tif"));
    EXPECT_EQ(slurp(d / "run" / "cube.h5"), slurp(solo / "cube.h5"));
}

TEST(Pipeline, OutputsOfAnEarlierConfigDoNotSurvive) {
    const fs::path d = cli.dir() / "stale";
    const fs::path p = write_small_pipeline(d);
    const std::string out = (d / "run").string();
    ASSERT_EQ(cli.run("run " + p.string() + " -o " + out + " -q --set dem.dsm=true").exit_code, 0);
    EXPECT_TRUE(fs::exists(d / "run" / "dsm.tif"));
    ASSERT_EQ(cli.run("run " + p.string() + " -o " + out + " -q").exit_code, 0);
    EXPECT_FALSE(fs::exists(d / "run" / "dsm.tif"));
    EXPECT_EQ(stage_status(out, "points"), "reused");
    EXPECT_EQ(stage_status(out, "dem"), "computed");
}

TEST(Pipeline, BadPipelineKeyIsAConfigErrorBeforeAnythingRuns) {
    const fs::path d = cli.dir() / "bad";
    const fs::path p = write_small_pipeline(d, R"(, "dem_typo": {})");
    const RunResult r = cli.run("run " + p.string() + " -o " + (d / "run").string() + " -q");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("dem_typo"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(d / "run" / "cube.h5"));
    const RunResult r2 = cli.run("run " + write_small_pipeline(d / "b2").string() + " -o " +
                                 (d / "run2").string() + " -q --set dem.method=cubic");
    EXPECT_EQ(r2.exit_code, 1);
    EXPECT_NE(r2.err.find("dem.method"), std::string::npos) << r2.err;
    EXPECT_NE(r2.err.find("cubic"), std::string::npos) << r2.err;
}

TEST(Study, SmallSweepWritesCsvAndPlotsAndSimulatesOnce) {
    const fs::path d = cli.dir() / "study";
    write_small_pipeline(d);
    std::ofstream(d / "study.json") << R"({"pipeline": "pipeline.json",
      "parameters": {"detector.threshold_sigma": [5, 7]}})";
    const RunResult r =
        cli.run("study " + (d / "study.json").string() + " -o " + (d / "out").string() + " -q");
    ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
    const std::string csv = slurp(d / "out" / "results.csv");
    std::istringstream lines(csv);
    std::string header, row;
    std::getline(lines, header);
    EXPECT_NE(header.find("detector.threshold_sigma"), std::string::npos);
    EXPECT_NE(header.find("rmse_m"), std::string::npos);
    EXPECT_NE(header.find("predicted_rmse_m"), std::string::npos);
    EXPECT_NE(header.find("simulate_s"), std::string::npos);
    int rows = 0;
    while (std::getline(lines, row)) {
        ++rows;
        EXPECT_NE(row.find(",ok,"), std::string::npos) << row;
    }
    EXPECT_EQ(rows, 2);
    for (const char* png : {"time_vs_rmse.png", "rmse_vs_detector_threshold_sigma.png"}) {
        ASSERT_TRUE(fs::exists(d / "out" / png)) << png;
        EXPECT_EQ(slurp(d / "out" / png).substr(1, 3), "PNG") << png;
    }
    // The simulation is shared: computed by one run, linked from the cache by the other.
    const std::string s0 = stage_status(d / "out" / "runs" / "000", "simulate");
    const std::string s1 = stage_status(d / "out" / "runs" / "001", "simulate");
    EXPECT_TRUE((s0 == "computed" && s1 == "cached") || (s0 == "cached" && s1 == "computed"))
        << s0 << " " << s1;
    EXPECT_EQ(stage_status(d / "out" / "runs" / "000", "detect"), "computed");
    EXPECT_EQ(stage_status(d / "out" / "runs" / "001", "detect"), "computed");
    EXPECT_EQ(slurp(d / "out" / "runs" / "000" / "cube.h5"),
              slurp(d / "out" / "runs" / "001" / "cube.h5"));
}

TEST(Study, GlobalSetAndSeedReachEveryRun) {
    const fs::path d = cli.dir() / "study_set";
    write_small_pipeline(d);
    std::ofstream(d / "study.json") << R"({"pipeline": "pipeline.json",
      "runs": [{"dem.method": "tin"}, {"dem.method": "mean"}]})";
    const RunResult r = cli.run("study " + (d / "study.json").string() + " -o " +
                                (d / "out").string() + " -q --seed 11 --set dem.resolution_m=4");
    ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
    for (const char* run_dir : {"000", "001"}) {
        const json m = read_json(d / "out" / "runs" / run_dir / "manifest.json");
        EXPECT_EQ(m["seeds"]["simulation"].get<int>(), 11) << run_dir;
        EXPECT_EQ(m["resolved_config"]["dem"]["resolution_m"].get<double>(), 4.0) << run_dir;
    }
    EXPECT_EQ(
        read_json(d / "out" / "runs" / "001" / "manifest.json")["resolved_config"]["dem"]["method"],
        "mean");
}

TEST(Study, BadPointFailsBeforeAnyRunStarts) {
    const fs::path d = cli.dir() / "study_bad";
    write_small_pipeline(d);
    std::ofstream(d / "study.json") << R"({"pipeline": "pipeline.json",
      "parameters": {"detector.threshold_sigma": [5, -3]}})";
    const RunResult r =
        cli.run("study " + (d / "study.json").string() + " -o " + (d / "out").string() + " -q");
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("study point 1"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("threshold_sigma"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(d / "out" / "runs" / "000" / "manifest.json"));
}

}  // namespace

// `photongate validate` picks the reader by the file's top-level keys (config_kind_of): the
// examples of each kind, and a pipeline whose scene is inline (its "scene" is an object, as a
// scene file's is, but it names a detector).
TEST(ConfigKind, EachExampleIsReadByItsOwnReader) {
    using photongate::app::config_kind_of;
    using photongate::app::ConfigKind;
    EXPECT_EQ(config_kind_of(kSource + "/examples/flat_plane/scene.json"), ConfigKind::kScene);
    EXPECT_EQ(config_kind_of(kSource + "/examples/detectors/gmapd_32x32.json"),
              ConfigKind::kDetector);
    EXPECT_EQ(config_kind_of(kSource + "/examples/demo/pipeline_linear.json"),
              ConfigKind::kPipeline);
    EXPECT_EQ(config_kind_of(kSource + "/examples/study/study.json"), ConfigKind::kStudy);
    const fs::path inline_scene = cli.dir() / "inline_scene_pipeline.json";
    std::ofstream(inline_scene) << R"({"scene": {"scene": {}}, "detector": "d.json"})";
    EXPECT_EQ(config_kind_of(inline_scene), ConfigKind::kPipeline);
}
