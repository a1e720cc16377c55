// photongate run PIPELINE.json -o OUTDIR: every stage in order, re-using the outputs that are up
// to date (apps/pipeline.h), then a short summary of the DEM's accuracy.
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "apps/command.h"
#include "apps/pipeline/pipeline.h"
#include "sim/core/error.h"
#include "sim/core/log.h"

namespace photongate::app {
namespace {

struct RunArgs {
    std::string pipeline, output, cache;
    std::string figures;  // --figures: the pipeline's compare.figures
    bool force = false;
    std::vector<OptionSpec> options() {
        return {
            {"pipeline", "pipeline file (JSON: scene, detector, points, dem, compare)", &pipeline,
             true},
            {"-o,--output",
             "output directory (cube.h5, detections.h5, points.las, dem.tif, report/, "
             "manifest.json)",
             &output, true},
            {"--cache",
             "shared stage cache directory (stages with the same key are linked from there)",
             &cache, false},
            {"--force", "recompute every stage", &force, false},
            figures_option(&figures),
        };
    }
};

std::string fmt_or_null(const nlohmann::json& j, const char* key, const char* spec) {
    if (!j.contains(key) || j[key].is_null()) return "n/a";
    return fmt::format(fmt::runtime(spec), j[key].get<double>());
}

int run_run_command(const RunArgs& a, const GlobalOptions& g) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (fs::exists(a.output, ec) && !fs::is_empty(a.output, ec) &&
        !fs::exists(fs::path(a.output) / "manifest.json", ec) && !g.overwrite)
        throw UsageError(a.output +
                         " exists and is not a photongate run directory (no manifest.json); pass "
                         "--overwrite to use it");
    std::vector<std::string> sets = g.sets;
    if (!a.figures.empty()) sets.push_back("compare.figures=" + a.figures);
    const Pipeline p = Pipeline::load(a.pipeline, sets, g.seed);
    RunOptions opt;
    opt.output_dir = a.output;
    if (!a.cache.empty()) opt.cache_dir = a.cache;
    opt.threads = int(g.threads);
    opt.force = a.force;
    opt.progress = !g.quiet;
    opt.command_line = g.command_line;
    const RunSummary s = run_pipeline(p, opt);
    double total = 0;
    for (const auto& r : s.stages) total += r.status == "computed" ? r.wall_s : 0.0;
    fmt::print("{}: {} pulses, {} photons/pulse; stages:", a.output, p.pulses(),
               p.photons_per_pulse());
    for (const auto& r : s.stages)
        fmt::print(" {} {}{}", stage_name(r.stage), r.status,
                   r.status == "computed" ? fmt::format(" {:.1f} s", r.wall_s) : "");
    fmt::print("\n");
    if (s.budget) fmt::print("{}", s.budget->to_text());
    if (s.report_json) {
        const auto j = nlohmann::json::parse(*s.report_json);
        fmt::print(
            "DEM vs truth: RMSEz {} m, NMAD {} m, bias {} m, coverage {}, density {:.2f} pts/m2, "
            "quality level {}\n",
            fmt_or_null(j, "rmse_m", "{:.4f}"), fmt_or_null(j, "nmad_m", "{:.4f}"),
            fmt_or_null(j, "bias_m", "{:+.4f}"), fmt_or_null(j, "coverage", "{:.4f}"),
            s.density_pts_m2,
            j.contains("quality_level") && j["quality_level"].is_string()
                ? j["quality_level"].get<std::string>()
                : "none");
        fmt::print(
            "report: {0}/report.html ({0}/report/report.json, error_map.png, "
            "error_histogram.png)\n",
            a.output);
    }
    log::info("run", "computed stages took {:.1f} s; manifest {}/manifest.json", total, a.output);
    return 0;
}

}  // namespace

CommandSpec run_command(GlobalOptions& g) {
    return command_spec<RunArgs>("run",
                                 "run the whole pipeline (simulate, detect, points, dem, compare), "
                                 "re-using up-to-date stages",
                                 g, run_run_command);
}

}  // namespace photongate::app
