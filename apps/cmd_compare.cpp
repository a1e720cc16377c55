// photongate compare DEM.tif --truth TRUTH.tif -o DIR: the DEM warped onto the truth grid, its
// error statistics (overall and by slope class), the USGS quality level met, and the pictures.
// Writes DIR/report.json, DIR/error_map.tif, DIR/error_map.png and DIR/error_histogram.png.
#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>

#include "apps/command.h"
#include "products/accuracy.h"
#include "products/error_plots.h"
#include "products/raster_io_raster.h"
#include "sim/core/error.h"
#include "sim/core/log.h"

namespace photongate::app {
namespace {

struct CompareArgs {
    std::string dem, truth, output;
    double density_pts_m2 = -1;  // < 0: unknown
};

void write_text_file(const std::string& path, const std::string& text) {
    const std::string partial = path + ".partial";
    {
        std::ofstream f(partial, std::ios::binary | std::ios::trunc);
        f << text;
        if (!f.flush()) throw InputError(partial, "cannot write");
    }
    std::error_code ec;
    std::filesystem::rename(partial, path, ec);
    if (ec) throw InputError(path, "cannot rename " + partial + " into place: " + ec.message());
}

int run_compare_command(const CompareArgs& a, const GlobalOptions& g) {
    namespace fs = std::filesystem;
    const fs::path dir(a.output);
    const std::string report_path = (dir / "report.json").string();
    check_output_path(report_path, g.overwrite);
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw InputError(a.output, "cannot create the output directory: " + ec.message());

    const products::Raster truth = products::read_raster(a.truth);
    const products::Raster dem = products::read_raster(a.dem);
    const bool same = products::same_grid(dem, truth);
    products::Raster warped = products::warp_to_grid(dem, truth);

    // Heights to metres with each raster's own vertical unit.
    const double dem_scale = products::vertical_scale_to_m(dem);
    const double truth_scale = products::vertical_scale_to_m(truth);
    std::vector<double> truth_m(truth.values);
    for (double& v : truth_m) v *= truth_scale;
    for (double& v : warped.values) v *= dem_scale;

    products::AccuracyOptions opt;
    const auto cell = products::cell_size_m(truth);
    opt.cell_dx_m = cell[0];
    opt.cell_dy_m = cell[1];
    if (a.density_pts_m2 >= 0) opt.density_pts_m2 = a.density_pts_m2;
    const products::AccuracyReport rep =
        products::compare_grids(warped.values, truth_m, truth.width, truth.height, opt);

    products::Raster error = warped;  // on the truth grid, in the truth CRS
    error.crs = truth.crs;
    for (size_t i = 0; i < error.values.size(); ++i) error.values[i] -= truth_m[i];
    products::write_geotiff_f32(error, (dir / "error_map.tif").string());

    const double limit = products::error_colour_limit_m(rep.overall.p95_abs_m);
    const std::string title =
        fmt::format("DEM - truth (m): rmse {:.3f} m, bias {:+.3f} m, N {}", rep.overall.rmse_m,
                    rep.overall.bias_m, rep.overall.n_cells);
    products::write_png(
        products::render_error_map(error.values, error.width, error.height, limit, title),
        (dir / "error_map.png").string());
    const double hist_limit =
        std::isfinite(rep.overall.max_m)
            ? std::max(1e-3,
                       std::min(std::max(std::abs(rep.overall.min_m), std::abs(rep.overall.max_m)),
                                3 * limit))
            : 1e-3;
    const std::string hist_title =
        fmt::format("N {}, rmse {:.3f} m, nmad {:.3f} m, bias {:+.3f} m", rep.overall.n_cells,
                    rep.overall.rmse_m, rep.overall.nmad_m, rep.overall.bias_m);
    products::write_png(products::render_error_histogram(error.values, hist_limit, hist_title),
                        (dir / "error_histogram.png").string());

    nlohmann::ordered_json j = nlohmann::ordered_json::parse(rep.to_json());
    j["dem"] = a.dem;
    j["truth"] = a.truth;
    j["grid"] = {
        {"width", truth.width},
        {"height", truth.height},
        {"cell_dx_m", cell[0]},
        {"cell_dy_m", cell[1]},
        {"crs_epsg",
         truth.crs.epsg ? nlohmann::ordered_json(*truth.crs.epsg) : nlohmann::ordered_json()},
        {"resampling", same ? "none (same grid)" : "bilinear (GDAL warper)"},
        {"crs_policy", truth.crs.empty() ? "neither raster has a CRS: same local CRS assumed"
                                         : "DEM reprojected to the truth CRS"}};
    write_text_file(report_path, j.dump(2) + "\n");

    fmt::print("RMSEz {:.4f} m  NMAD {:.4f} m  bias {:+.4f} m  coverage {:.4f}  {}  ({} cells)\n",
               rep.overall.rmse_m, rep.overall.nmad_m, rep.overall.bias_m, rep.coverage,
               products::quality_level_name(rep.quality.level), rep.overall.n_cells);
    fmt::print("quality level basis: {}\n", rep.quality.basis);
    log::info("compare", "{} vs {} -> {}", a.dem, a.truth, a.output);
    return 0;
}

}  // namespace

CommandSpec compare_command(GlobalOptions& g) {
    static CompareArgs a;
    CommandSpec c;
    c.name = "compare";
    c.summary =
        "DEM accuracy against a truth DEM: statistics, slope classes, USGS quality level, maps";
    c.options = {
        {"dem", "DEM GeoTIFF to assess (warped onto the truth grid)", &a.dem, true},
        {"--truth", "truth DEM GeoTIFF (defines the grid and CRS)", &a.truth, true},
        {"-o,--output", "output directory (report.json, error_map.tif/.png, error_histogram.png)",
         &a.output, true},
        {"--density-pts-m2",
         "point density of the DEM's source cloud, for the quality level "
         "(default: unknown, judged by RMSEz only)",
         &a.density_pts_m2, false},
    };
    c.run = [&g] { return run_compare_command(a, g); };
    return c;
}

}  // namespace photongate::app
