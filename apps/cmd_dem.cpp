#include <fmt/format.h>

#include "apps/command.h"
#include "apps/key_flags.h"
#include "apps/pipeline/pipeline.h"
#include "products/dem.h"
#include "sim/core/error.h"
#include "sim/core/file_lock.h"
#include "sim/core/log.h"

namespace photongate::app {
namespace {

// Each flag is a key of the pipeline's dem section, read by read_dem_section
// (apps/key_flags.h).
constexpr KeyFlag kKeyFlags[] = {
    {"resolution_m", nullptr, "cell size, in the LAS file's horizontal unit", KeyFlag::kValue},
    {"method", nullptr, "tin, mean, min or idw", KeyFlag::kString},
    {"all_points", nullptr, "use every point, not only class 2", KeyFlag::kSwitch},
    {"dsm", nullptr, "surface model from first returns", KeyFlag::kSwitch},
    {"fill_cells", nullptr, "fill nodata gaps up to this many cells wide (0 = none)",
     KeyFlag::kValue},
};
constexpr size_t kKeyFlagCount = std::size(kKeyFlags);

struct DemArgs {
    std::string input, output;
    KeyFlagValues flags{kKeyFlagCount};
    std::vector<OptionSpec> options() {
        std::vector<OptionSpec> o = {
            {"points", "LAS file", &input, true},
            {"-o,--output", "GeoTIFF to write (float32, CRS of the LAS file, nodata -9999)",
             &output, true},
        };
        add_key_flags(o, kKeyFlags, flags, "dem");
        return o;
    }
};

int run_dem_command(const DemArgs& a, const GlobalOptions& g) {
    check_output_path(a.output, g.overwrite, {a.input});
    const FileLock lock = FileLock::for_output(a.output);  // one writer per output
    products::DemOptions opt;
    ConfigDocument doc = key_flags_document(kKeyFlags, a.flags, g.sets, "dem", "dem");
    read_dem_section(doc.root(), opt, opt.dsm);
    doc.finish();
    opt.input = a.input;
    opt.output = a.output;
    const products::DemStats st = products::run_dem(opt);
    log::info("dem", "{} of {} points ({}) -> {} x {} cells at {} ({}, {}), {} nodata cells -> {}",
              st.points_used, st.points_read, st.selection, st.cols, st.rows, opt.resolution,
              products::dem_method_name(opt.method), st.crs, st.nodata_cells, a.output);
    return 0;
}

}  // namespace

CommandSpec dem_command(GlobalOptions& g) {
    return command_spec<DemArgs>(
        "dem", "grid a LAS point cloud into a DEM (ground) or DSM (first returns) GeoTIFF", g,
        run_dem_command);
}

}  // namespace photongate::app
