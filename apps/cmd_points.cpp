#include <fmt/format.h>

#include "apps/command.h"
#include "products/points_stage.h"
#include "sim/core/error.h"
#include "sim/core/log.h"
#include "sim/core/progress.h"

namespace photongate::app {
namespace {

struct PointsArgs {
    std::string detections, output, crs, las_version = "1.4";
    int64_t point_format = -1;
    bool signal_only = false;
};

int run_points_command(const PointsArgs& a, const GlobalOptions& g) {
    check_output_path(a.output, g.overwrite);
    products::PointsOptions opt;
    opt.detections = a.detections;
    opt.output = a.output;
    opt.crs = a.crs;
    opt.signal_only = a.signal_only;
    if (a.las_version == "1.4") {
        opt.las_minor = 4;
        opt.point_format = a.point_format < 0 ? 6 : int(a.point_format);
        if (opt.point_format < 6 || opt.point_format > 8)
            throw UsageError(fmt::format("--point-format {}: LAS 1.4 output takes formats 6, 7 or 8", a.point_format));
    } else if (a.las_version == "1.2") {
        opt.las_minor = 2;
        opt.point_format = a.point_format < 0 ? 1 : int(a.point_format);
        if (opt.point_format != 1 && opt.point_format != 3)
            throw UsageError(fmt::format("--point-format {}: LAS 1.2 output takes formats 1 or 3", a.point_format));
    } else {
        throw UsageError("--las-version " + a.las_version + ": must be 1.4 or 1.2");
    }
    Progress progress("points", "detections", 0, false);
    const products::PointsStats st = products::run_points(opt, progress);
    log::info("points", "{} points of {} detections -> {} ({}, LAS {}, format {}); sidecar {}.json; wall {:.2f} s",
              st.points, st.detections, a.output, st.crs_name, a.las_version, opt.point_format, a.output, st.wall_s);
    return 0;
}

}  // namespace

CommandSpec points_command(GlobalOptions& g) {
    static PointsArgs a;
    CommandSpec c;
    c.name = "points";
    c.summary = "georeference detections with the reported trajectory into a LAS point cloud";
    c.options = {
        {"detections", "detections file from photongate detect", &a.detections, true},
        {"-o,--output", "LAS file to write", &a.output, true},
        {"--crs", "output CRS, e.g. EPSG:32617 (default: the scene DEM's CRS, else the UTM zone of the origin)", &a.crs, false},
        {"--las-version", "1.4 (formats 6-8) or 1.2 (formats 1, 3)", &a.las_version, false},
        {"--point-format", "LAS point format (default 6 for 1.4, 1 for 1.2)", &a.point_format, false},
        {"--signal-only", "keep only detections whose truth label is signal", &a.signal_only, false},
    };
    c.run = [&g] { return run_points_command(a, g); };
    return c;
}

}  // namespace photongate::app
