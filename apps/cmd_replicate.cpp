// photongate replicate REAL.las -o OUTDIR: a simulated survey comparable to a real one, and the
// comparison of the two (apps/replicate.h).
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "apps/command.h"
#include "apps/pipeline/replicate.h"
#include "products/figure.h"
#include "sim/core/error.h"

namespace photongate::app {
namespace {

struct ReplicateArgs {
    std::string las, output, assume_crs, truth_dtm, detector, figures;
    double resolution = 1.0, density_scale = 1.0;
    int64_t photons = 400, max_pulses = 400000;
    bool force = false;
    std::vector<OptionSpec> options() {
        return {
            {"las", "real LAS (or LAZ) file", &las, true},
            {"-o,--output",
             "output directory (real.las, real_dtm/dsm.tif, scene.json, sim/, "
             "replicate_report.json)",
             &output, true},
            {"--assume-crs",
             "CRS of a file that has none (e.g. EPSG:26917); also applied to --truth-dtm",
             &assume_crs, false},
            {"--truth-dtm", "a DTM that came with the file, to check the DTM built from it",
             &truth_dtm, false},
            {"--detector",
             "detector file (default: a built-in linear-mode waveform receiver, 4 returns)",
             &detector, false},
            {"--resolution-m", "DTM/DSM cell size, metres", &resolution, false},
            {"--density-scale", "simulated density as a multiple of the real one (lower is faster)",
             &density_scale, false},
            {"--photons", "photons traced per pulse", &photons, false},
            {"--max-pulses", "refuse surveys with more pulses than this", &max_pulses, false},
            {"--force", "recompute every stage of the simulation", &force, false},
            figures_option(&figures),
        };
    }
};

std::string stat(const nlohmann::json& j, const char* a, const char* b) {
    if (!j.contains(a) || !j[a].contains(b) || !j[a][b].is_number()) return "n/a";
    return fmt::format("{:.3f}", j[a][b].get<double>());
}

int run_replicate_command(const ReplicateArgs& a, const GlobalOptions& g) {
    if (!(a.resolution > 0) || a.resolution > 1000)
        throw UsageError(fmt::format("--resolution-m {}: must be in (0, 1000]", a.resolution));
    if (!(a.density_scale > 0) || a.density_scale > 10)
        throw UsageError(fmt::format("--density-scale {}: must be in (0, 10]", a.density_scale));
    if (a.photons < 10 || a.photons > 10000000)
        throw UsageError(fmt::format("--photons {}: must be in [10, 1e7]", a.photons));
    if (a.max_pulses < 1)
        throw UsageError(fmt::format("--max-pulses {}: must be at least 1", a.max_pulses));
    ReplicateOptions o;
    o.las = a.las;
    o.output_dir = a.output;
    o.assume_crs = a.assume_crs;
    if (!a.truth_dtm.empty()) o.truth_dtm = a.truth_dtm;
    if (!a.detector.empty()) o.detector = a.detector;
    o.resolution_m = a.resolution;
    o.density_scale = a.density_scale;
    o.photons_per_pulse = a.photons;
    o.max_pulses = a.max_pulses;
    if (g.seed) o.seed = uint64_t(*g.seed);
    o.threads = int(g.threads);
    o.progress = !g.quiet;
    o.force = a.force;
    o.figures = products::parse_figure_formats(a.figures, "command line", "--figures");
    const auto j = nlohmann::json::parse(run_replicate(o));
    const auto& d = j["density_pts_m2"];
    fmt::print(
        "{}: density real {:.3f} / simulated {:.3f} pts/m2; first returns real {:.3f} / simulated "
        "{:.3f}\n",
        a.output, d["real"].get<double>(), d["simulated"].get<double>(),
        j["return_number_fractions"][0]["real"].get<double>(),
        j["return_number_fractions"][0]["simulated"].get<double>());
    const auto& c = j["cloud_to_cloud"];
    fmt::print(
        "cloud to cloud real->sim: median {} m, p95 {} m; sim->real: median {} m, p95 {} m\n",
        stat(c, "real_to_simulated", "median_m"), stat(c, "real_to_simulated", "p95_m"),
        stat(c, "simulated_to_real", "median_m"), stat(c, "simulated_to_real", "p95_m"));
    const auto& e = j["dem_difference"];
    if (e.is_object() && e["rmse_m"].is_number())
        fmt::print(
            "simulated DTM vs real DTM: RMSEz {:.3f} m, bias {:+.3f} m, NMAD {:.3f} m, coverage "
            "{:.3f}\n",
            e["rmse_m"].get<double>(), e["bias_m"].get<double>(), e["nmad_m"].get<double>(),
            e["coverage"].get<double>());
    const auto& og = j["dem_difference_open_ground"];
    if (og.is_object() && og.contains("rmse_m"))
        fmt::print("  on open ground ({} cells): RMSEz {:.3f} m, bias {:+.3f} m\n",
                   og["n_cells"].get<int64_t>(), og["rmse_m"].get<double>(),
                   og["bias_m"].get<double>());
    if (j.contains("real_dtm_vs_given_dtm") && j["real_dtm_vs_given_dtm"]["rmse_m"].is_number())
        fmt::print("real DTM (ours) vs the supplied DTM: RMSEz {:.3f} m, bias {:+.3f} m\n",
                   j["real_dtm_vs_given_dtm"]["rmse_m"].get<double>(),
                   j["real_dtm_vs_given_dtm"]["bias_m"].get<double>());
    fmt::print(
        "report: {0}/report.html ({0}/replicate_report.json, return_numbers.png, "
        "c2c_distance_cdf.png, sim/report.html)\n",
        a.output);
    return 0;
}

}  // namespace

CommandSpec replicate_command(GlobalOptions& g) {
    return command_spec<ReplicateArgs>(
        "replicate",
        "simulate a survey comparable to a real LAS file and compare the clouds and DTMs", g,
        run_replicate_command);
}

}  // namespace photongate::app
