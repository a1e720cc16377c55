#include <fmt/format.h>

#include <memory>

#include "apps/command.h"
#include "products/dem.h"
#include "sim/core/error.h"
#include "sim/core/file_lock.h"
#include "sim/core/log.h"

namespace photongate::app {
namespace {

struct DemArgs {
    std::string input, output, method = "tin";
    double resolution = 1.0;
    bool all_points = false, dsm = false;
    int64_t fill_cells = 0;
};

int run_dem_command(const DemArgs& a, const GlobalOptions& g) {
    check_output_path(a.output, g.overwrite, {a.input});
    const FileLock lock = FileLock::for_output(a.output);  // one writer per output
    products::DemOptions opt;
    opt.input = a.input;
    opt.output = a.output;
    if (!(a.resolution > 0) || a.resolution > 1e5)
        throw UsageError(
            fmt::format("--resolution-m {}: must be in (0, 1e5] (the LAS file's horizontal unit)",
                        a.resolution));
    opt.resolution = a.resolution;
    if (a.method == "tin")
        opt.method = products::DemMethod::kTin;
    else if (a.method == "mean")
        opt.method = products::DemMethod::kMean;
    else if (a.method == "min")
        opt.method = products::DemMethod::kMin;
    else if (a.method == "idw")
        opt.method = products::DemMethod::kIdw;
    else
        throw UsageError("--method " + a.method + ": must be one of tin, mean, min, idw");
    if (a.fill_cells < 0 || a.fill_cells > 10000)
        throw UsageError(fmt::format("--fill-cells {}: must be in [0, 10000]", a.fill_cells));
    opt.all_points = a.all_points;
    opt.dsm = a.dsm;
    opt.max_fill_cells = int(a.fill_cells);
    const products::DemStats st = products::run_dem(opt);
    log::info("dem", "{} of {} points ({}) -> {} x {} cells at {} ({}, {}), {} nodata cells -> {}",
              st.points_used, st.points_read, st.selection, st.cols, st.rows, a.resolution,
              a.method, st.crs, st.nodata_cells, a.output);
    return 0;
}

}  // namespace

CommandSpec dem_command(GlobalOptions& g) {
    // Owned by the spec (its option targets point into it, its run holds it): each command line
    // parses into fresh defaults, however many run in one process (the Python module).
    const auto a = std::make_shared<DemArgs>();
    CommandSpec c;
    c.name = "dem";
    c.summary = "grid a LAS point cloud into a DEM (ground) or DSM (first returns) GeoTIFF";
    c.options = {
        {"points", "LAS file", &a->input, true},
        {"-o,--output", "GeoTIFF to write (float32, CRS of the LAS file, nodata -9999)", &a->output,
         true},
        {"--resolution-m", "cell size, in the LAS file's horizontal unit", &a->resolution, false},
        {"--method", "tin, mean, min or idw", &a->method, false},
        {"--all-points", "use every point, not only class 2", &a->all_points, false},
        {"--dsm", "surface model from first returns", &a->dsm, false},
        {"--fill-cells", "fill nodata gaps up to this many cells wide (0 = none)", &a->fill_cells,
         false},
    };
    c.run = [a, &g] { return run_dem_command(*a, g); };
    return c;
}

}  // namespace photongate::app
