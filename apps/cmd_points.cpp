#include <fmt/format.h>

#include "apps/command.h"
#include "apps/key_flags.h"
#include "apps/pipeline/pipeline.h"
#include "products/las_io.h"
#include "products/points_stage.h"
#include "sim/core/error.h"
#include "sim/core/file_lock.h"
#include "sim/core/log.h"
#include "sim/core/progress.h"

namespace photongate::app {
namespace {

// Each flag is a key of the pipeline's points section, read by read_points_section
// (apps/key_flags.h): --ground-cell-m 2 is points.ground.cell_m = 2.
constexpr KeyFlag kKeyFlags[] = {
    {"crs", nullptr,
     "output CRS, e.g. EPSG:32617 (default: the scene DEM's CRS, else the UTM zone of the origin)",
     KeyFlag::kString},
    {"las_version", nullptr, "1.4 (formats 6-8) or 1.2 (formats 1, 3)", KeyFlag::kString},
    {"point_format", nullptr, "LAS point format (default 6 for 1.4, 1 for 1.2)", KeyFlag::kValue},
    {"signal_only", nullptr, "keep only detections whose truth label is signal", KeyFlag::kSwitch},
    {"denoise.radius_m", "--denoise-radius",
     "density noise filter radius in CRS units; removed points get class 7", KeyFlag::kValue},
    {"denoise.min_neighbors", nullptr, "neighbours within the radius a point needs to be kept",
     KeyFlag::kValue},
    {"denoise.auto", nullptr,
     "Geiger noise filter with radius and neighbour counts derived from the detector's noise rate "
     "and the pixel rays",
     KeyFlag::kSwitch},
    {"denoise.target_survival", nullptr,
     "with --denoise-auto: allowed survival probability of a noise point away from the surface",
     KeyFlag::kValue},
    {"denoise.signal_keep", nullptr,
     "with --denoise-auto: predicted keep of surface points the radius must reach",
     KeyFlag::kValue},
    {"ground", nullptr,
     "classify ground (class 2) with the approximate progressive morphological filter (any "
     "--ground-* flag does too)",
     KeyFlag::kSwitch},
    {"ground.cell_m", "--ground-cell", "ground filter grid cell, CRS units", KeyFlag::kValue},
    {"ground.max_window_m", "--ground-max-window",
     "largest object the ground filter removes, CRS units", KeyFlag::kValue},
    {"ground.slope", nullptr, "terrain slope the ground filter tolerates (rise/run)",
     KeyFlag::kValue},
    {"ground.initial_distance_m", "--ground-initial-distance",
     "height above the opened surface still ground, CRS units", KeyFlag::kValue},
    {"ground.max_distance_m", "--ground-max-distance", "largest such height, CRS units",
     KeyFlag::kValue},
    {"ground.exact", nullptr, "PCL's exact progressive morphological filter (slow; a reference)",
     KeyFlag::kSwitch},
    {"first_photon_correction", nullptr,
     "Geiger mode: correct each pixel's first fires for the first-photon bias from its fire "
     "statistics",
     KeyFlag::kSwitch},
    {"first_photon_window_pulses", "--first-photon-window",
     "with --first-photon-correction: consecutive pulses per pixel statistics window",
     KeyFlag::kValue},
    {"thin_voxel_m", "--thin-voxel", "keep one point per voxel of this side (CRS units; 0 = off)",
     KeyFlag::kValue},
};
constexpr size_t kKeyFlagCount = std::size(kKeyFlags);

struct PointsArgs {
    std::string detections, output;
    KeyFlagValues flags{kKeyFlagCount};
    std::vector<OptionSpec> options() {
        std::vector<OptionSpec> o = {
            {"detections", "detections file from photongate detect", &detections, true},
            {"-o,--output", "LAS file to write", &output, true},
        };
        add_key_flags(o, kKeyFlags, flags, "points");
        return o;
    }
};

int run_points_command(const PointsArgs& a, const GlobalOptions& g) {
    check_output_path(a.output, g.overwrite, {a.detections});
    const FileLock lock = FileLock::for_output(a.output);  // one writer per output
    products::check_las_output_name(a.output);
    ConfigDocument doc = key_flags_document(kKeyFlags, a.flags, g.sets, "points", "points");
    products::PointsOptions opt = read_points_section(doc.root());
    doc.finish();
    opt.detections = a.detections;
    opt.output = a.output;
    Progress progress("points", "detections", 0, false);
    const products::PointsStats st = products::run_points(opt, progress);
    log::info(
        "points",
        "{} points of {} detections -> {} ({}, LAS {}, format {}); sidecar {}.json; wall {:.2f} s "
        "(georeference {:.2f} s: {} CRS patches, {} points exact; filters {:.2f} s, LAS {:.2f} s)",
        st.points, st.detections, a.output, st.crs_name, opt.las_minor == 4 ? "1.4" : "1.2",
        opt.point_format, a.output, st.wall_s, st.georeference_s, st.crs_patches,
        st.crs_exact_points, st.filters_s, st.write_s);
    if (opt.denoise_auto)
        log::info(
            "points",
            "auto noise filter: radius {:.3g} m, {} points to class 7, precision {:.4f}, recall "
            "{:.4f} (dark + background "
            "{:.4f}); isolated noise survival {:.4f} measured vs {:.4f} predicted ({} points)",
            st.noise_radius_m, st.noise_removed, st.noise_precision, st.noise_recall,
            st.noise_recall_uncorrelated, st.noise_survival_measured, st.noise_survival_predicted,
            st.noise_isolated);
    if (opt.denoise_radius)
        log::info("points",
                  "noise filter: {} points to class 7, precision {:.4f}, recall {:.4f} (against "
                  "the truth labels)",
                  st.noise_removed, st.noise_precision, st.noise_recall);
    if (opt.ground) log::info("points", "ground filter: {} points to class 2", st.ground);
    if (opt.first_photon_correction)
        log::info("points",
                  "first-photon correction: {} fires, mean mu {:.3g}, mean correction {:.4g} ns "
                  "(+/- {:.2g} ns); "
                  "{} of {} pixel windows saturated (under-corrected)",
                  st.first_photon_corrected, st.first_photon_mean_mu,
                  st.first_photon_mean_correction_s * 1e9, st.first_photon_uncertainty_s * 1e9,
                  st.first_photon_saturated_windows, st.first_photon_windows);
    return 0;
}

}  // namespace

CommandSpec points_command(GlobalOptions& g) {
    return command_spec<PointsArgs>(
        "points", "georeference detections with the reported trajectory into a LAS point cloud", g,
        run_points_command);
}

}  // namespace photongate::app
