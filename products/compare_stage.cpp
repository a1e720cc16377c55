#include "products/compare_stage.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "products/error_plots.h"
#include "products/raster_io_raster.h"
#include "sim/core/error.h"
#include "sim/core/text_file.h"

namespace photongate::products {

CompareResult run_compare(const CompareOptions& opt) {
    namespace fs = std::filesystem;
    const fs::path& dir = opt.output_dir;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw InputError(dir.string(), "cannot create the output directory: " + ec.message());
    // A stale report.json must not survive a failed run next to new pictures.
    fs::remove(dir / "report.json", ec);
    for (const char* stem : {"error_map", "error_histogram"})  // vector figures from an earlier run
        for (FigureFormat f : {FigureFormat::kSvg, FigureFormat::kPdf})
            if (std::find(opt.figures.begin(), opt.figures.end(), f) == opt.figures.end())
                fs::remove((dir / stem).replace_extension(figure_format_name(f)), ec);

    const Raster truth = read_raster(opt.truth);
    const Raster dem = read_raster(opt.dem);
    const bool same = same_grid(dem, truth);
    Raster warped = warp_to_grid(dem, truth);

    // Heights to metres with each raster's own vertical unit.
    const double dem_scale = vertical_scale_to_m(dem);
    const double truth_scale = vertical_scale_to_m(truth);
    std::vector<double> truth_m(truth.values);
    for (double& v : truth_m) v *= truth_scale;
    for (double& v : warped.values) v *= dem_scale;

    AccuracyOptions aopt;
    const auto cell = cell_size_m(truth);
    aopt.cell_dx_m = cell[0];
    aopt.cell_dy_m = cell[1];
    aopt.density_pts_m2 = opt.density_pts_m2;
    CompareResult out;
    out.report = compare_grids(warped.values, truth_m, truth.width, truth.height, aopt);
    const AccuracyReport& rep = out.report;
    if (rep.overall.n_cells == 0)
        throw InputError(
            opt.dem.string(),
            fmt::format("no cell has a value in both this DEM and the truth {} (no overlap, "
                        "or every cell is nodata): nothing to compare",
                        opt.truth.string()));

    Raster error = warped;  // on the truth grid, in the truth CRS
    error.crs = truth.crs;
    for (size_t i = 0; i < error.values.size(); ++i) error.values[i] -= truth_m[i];
    write_geotiff_f32(error, (dir / "error_map.tif").string());

    const double limit = error_colour_limit_m(rep.overall.p95_abs_m);
    const std::string title =
        fmt::format("DEM − truth: RMSEz {:.3f} m, bias {:+.3f} m, {} cells", rep.overall.rmse_m,
                    rep.overall.bias_m, rep.overall.n_cells);
    render_error_map(error.values, error.width, error.height, limit, title)
        .save_all(dir / "error_map", opt.figures);
    const double hist_limit =
        std::isfinite(rep.overall.max_m)
            ? std::max(1e-3,
                       std::min(std::max(std::abs(rep.overall.min_m), std::abs(rep.overall.max_m)),
                                3 * limit))
            : 1e-3;
    const std::string hist_title =
        fmt::format("{} cells: RMSEz {:.3f} m, NMAD {:.3f} m, bias {:+.3f} m", rep.overall.n_cells,
                    rep.overall.rmse_m, rep.overall.nmad_m, rep.overall.bias_m);
    render_error_histogram(error.values, hist_limit, hist_title)
        .save_all(dir / "error_histogram", opt.figures);

    nlohmann::ordered_json j = nlohmann::ordered_json::parse(rep.to_json());
    j["dem"] = opt.dem.string();
    j["truth"] = opt.truth.string();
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
    out.report_json = j.dump(2) + "\n";
    write_text_atomic(dir / "report.json", out.report_json);
    return out;
}

}  // namespace photongate::products
