// photongate compare DEM.tif --truth TRUTH.tif -o DIR: the DEM warped onto the truth grid, its
// error statistics (overall and by slope class), the USGS quality level met, and the pictures
// (products/compare_stage.h). Writes DIR/report.json, DIR/error_map.tif, DIR/error_map.png and
// DIR/error_histogram.png.
#include <fmt/format.h>

#include <filesystem>

#include "apps/command.h"
#include "apps/pipeline/report_page.h"
#include "products/compare_stage.h"
#include "sim/core/file_lock.h"
#include "sim/core/log.h"

namespace photongate::app {
namespace {

struct CompareArgs {
    std::string dem, truth, output;
    double density_pts_m2 = -1;  // < 0: unknown
    std::string figures;         // --figures
    std::vector<OptionSpec> options() {
        return {
            {"dem", "DEM GeoTIFF to assess (warped onto the truth grid)", &dem, true},
            {"--truth", "truth DEM GeoTIFF (defines the grid and CRS)", &truth, true},
            {"-o,--output",
             "output directory (report.json, error_map.tif/.png, error_histogram.png)", &output,
             true},
            {"--density-pts-m2",
             "point density of the DEM's source cloud, for the quality level "
             "(default: unknown, judged by RMSEz only)",
             &density_pts_m2, false},
            figures_option(&figures),
        };
    }
};

int run_compare_command(const CompareArgs& a, const GlobalOptions& g) {
    // The output is a directory: one of the input rasters given as -o fails to become one.
    check_output_path((std::filesystem::path(a.output) / "report.json").string(), g.overwrite);
    const FileLock lock = FileLock::for_output(a.output);  // one writer per output
    products::CompareOptions opt{a.dem, a.truth, a.output, std::nullopt};
    if (a.density_pts_m2 >= 0) opt.density_pts_m2 = a.density_pts_m2;
    opt.figures = products::parse_figure_formats(a.figures, "command line", "--figures");
    const products::AccuracyReport rep = products::run_compare(opt).report;
    write_compare_page(a.output);
    fmt::print("RMSEz {:.4f} m  NMAD {:.4f} m  bias {:+.4f} m  coverage {:.4f}  {}  ({} cells)\n",
               rep.overall.rmse_m, rep.overall.nmad_m, rep.overall.bias_m, rep.coverage,
               products::quality_level_name(rep.quality.level), rep.overall.n_cells);
    fmt::print("quality level basis: {}\n", rep.quality.basis);
    fmt::print("report: {}/report.html\n", a.output);
    log::info("compare", "{} vs {} -> {}", a.dem, a.truth, a.output);
    return 0;
}

}  // namespace

CommandSpec compare_command(GlobalOptions& g) {
    return command_spec<CompareArgs>(
        "compare",
        "DEM accuracy against a truth DEM: statistics, slope classes, USGS quality level, maps", g,
        run_compare_command);
}

}  // namespace photongate::app
