// `photongate run`: the stages in order (simulate → detect → points → dem → compare), each
// reading the previous stage's file, with a run manifest and re-use of up-to-date outputs.
//
// Stage keys. Every stage has a key: SHA-256 over the photongate binary, the stage name, the
// stage's resolved config, the fingerprints (SHA-256) of the files that config reads (DEMs,
// meshes, trajectories, the truth DEM) and the key of the stage before it. The stages are
// deterministic for a config and seed, whatever the thread count, so equal keys mean equal
// outputs: a stage whose key matches the manifest in OUTDIR (and whose outputs are still there,
// same size, time and SHA-256) is re-used; with a cache directory (a study's), a stage computed by
// any run with the same key is linked in from there. A stage that has to run first deletes its own
// and every later stage's outputs, so OUTDIR never mixes outputs of different configs.
//
// The pipeline file (DESIGN §1; paths relative to it):
//   {"scene": "scene.json" | {...}, "detector": "det.json" | {...}, "seed": 7,
//    "points": {...}, "dem": {...}, "compare": {...}}
// docs/pipeline.md lists the keys. `--set scene.K=V` and `--set detector.K=V` reach into the
// scene and detector documents, other keys into the pipeline file itself.
#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "apps/pipeline/error_budget.h"
#include "products/points_stage.h"
#include "sim/core/config.h"

namespace photongate::app {

// Reads a "points" section (pipeline file, or photongate survey --points): every key of
// docs/pipeline.md's points table; paths are left empty.
products::PointsOptions read_points_section(std::optional<ConfigReader> r);
// Reads a "dem" section (pipeline file, or photongate dem's flags) into `o` (paths left empty);
// `dsm`: the section's dsm key (the pipeline also writes dsm.tif; photongate dem writes a DSM).
void read_dem_section(std::optional<ConfigReader> r, products::DemOptions& o, bool& dsm);

enum class StageId { kSimulate, kDetect, kPoints, kDem, kCompare };
inline constexpr int kStageCount = 5;
inline constexpr EnumNames<StageId, kStageCount> kStageNames{
    {"simulate", "detect", "points", "dem", "compare"}};
inline const char* stage_name(StageId s) {
    return kStageNames.name(s);
}

// Which reader a config file is for, from its top-level keys: a study file names its
// "pipeline"; a pipeline file its "detector", or its scene by a path (a scene file's "scene" is
// an object); a detector file has a "mode"; anything else is a scene file.
enum class ConfigKind { kScene, kDetector, kPipeline, kStudy };
ConfigKind config_kind_of(const std::filesystem::path& file);

struct PipelineInputs;  // the loaded, validated documents and configs

// A loaded pipeline: every document parsed, every key read and checked, every stage key known,
// before anything runs.
class Pipeline {
  public:
    // `sets`: --set assignments; `seed`: --seed (overrides the pipeline's "seed").
    static Pipeline load(const std::filesystem::path& file, const std::vector<std::string>& sets,
                         std::optional<int64_t> seed);
    Pipeline(Pipeline&&) noexcept;
    Pipeline& operator=(Pipeline&&) noexcept;
    ~Pipeline();

    const std::string& key(StageId s) const;
    bool has_compare() const;  // false when no truth DEM is given or implied
    uint64_t photons_per_pulse() const;
    uint64_t pulses() const;
    // {"simulation_seed": .., "detector_seed": ..}, resolved configs, inputs with fingerprints.
    std::string describe_json() const;
    const PipelineInputs& inputs() const { return *in_; }

  private:
    Pipeline();
    std::unique_ptr<PipelineInputs> in_;
};

struct RunOptions {
    std::filesystem::path output_dir;
    std::optional<std::filesystem::path> cache_dir;  // shared stage cache (photongate study)
    int threads = 0;
    bool force = false;    // recompute every stage
    bool progress = true;  // progress bars on a terminal
    std::string command_line;
};

struct StageRecord {
    StageId stage;
    std::string key;
    std::string status;   // "computed", "reused", "cached" (linked from the cache), "skipped"
    double wall_s = 0.0;  // of the computation (for re-used stages, of the original one)
    double peak_memory_mib = 0.0;
    std::string throughput;            // e.g. "1.9e+06 photons/s, 160 pulses/s"
    std::vector<std::string> outputs;  // relative to the output directory
};

struct RunSummary {
    std::vector<StageRecord> stages;
    std::optional<std::string> report_json;  // compare's report.json, when compare ran
    double density_pts_m2 = 0.0;             // first returns (not noise) per m² of DEM coverage
    std::optional<ErrorBudget> budget;       // flat-terrain error budget (after the dem stage)
};

// Runs (or re-uses) every stage into opt.output_dir and writes OUTDIR/manifest.json after each
// stage. Throws on the first failing stage; the manifest then lists only finished stages.
RunSummary run_pipeline(const Pipeline& p, const RunOptions& opt);

// A JSON file (manifest, report, cache entry), or nullopt if it is missing or not JSON.
std::optional<nlohmann::ordered_json> read_json_file(const std::filesystem::path& path);

}  // namespace photongate::app
