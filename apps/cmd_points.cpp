#include <fmt/format.h>

#include <memory>

#include "apps/command.h"
#include "products/las_io.h"
#include "products/points_stage.h"
#include "sim/core/error.h"
#include "sim/core/file_lock.h"
#include "sim/core/log.h"
#include "sim/core/progress.h"

namespace photongate::app {
namespace {

struct PointsArgs {
    std::string detections, output, crs, las_version = "1.4";
    int64_t point_format = -1;
    bool signal_only = false;
    double denoise_radius = 0.0;
    int64_t denoise_min_neighbors = 2;
    bool denoise_auto = false;
    bool first_photon = false;
    int64_t first_photon_window = products::PointsOptions{}.first_photon_window_pulses;
    double denoise_target_survival = products::PointsOptions{}.denoise_target_survival;
    double denoise_signal_keep = products::PointsOptions{}.denoise_signal_keep;
    bool ground = false;
    double thin_voxel = 0.0;
    double ground_cell = 1.0, ground_window = 20.0, ground_slope = 1.0, ground_initial = 0.5,
           ground_max = 3.0;
};

int run_points_command(const PointsArgs& a, const GlobalOptions& g) {
    check_output_path(a.output, g.overwrite, {a.detections});
    const FileLock lock = FileLock::for_output(a.output);  // one writer per output
    products::check_las_output_name(a.output);
    products::PointsOptions opt;
    opt.detections = a.detections;
    opt.output = a.output;
    opt.crs = a.crs;
    opt.signal_only = a.signal_only;
    if (a.las_version == "1.4") {
        opt.las_minor = 4;
        opt.point_format = a.point_format < 0 ? 6 : int(a.point_format);
        if (opt.point_format < 6 || opt.point_format > 8)
            throw UsageError(fmt::format(
                "--point-format {}: LAS 1.4 output takes formats 6, 7 or 8", a.point_format));
    } else if (a.las_version == "1.2") {
        opt.las_minor = 2;
        opt.point_format = a.point_format < 0 ? 1 : int(a.point_format);
        if (opt.point_format != 1 && opt.point_format != 3)
            throw UsageError(fmt::format("--point-format {}: LAS 1.2 output takes formats 1 or 3",
                                         a.point_format));
    } else {
        throw UsageError("--las-version " + a.las_version + ": must be 1.4 or 1.2");
    }
    if (a.denoise_radius < 0 || a.denoise_radius > 1e4)
        throw UsageError(fmt::format(
            "--denoise-radius {}: must be in [0, 1e4] (0 = no noise filter)", a.denoise_radius));
    if (a.denoise_radius > 0) {
        if (a.denoise_min_neighbors < 1 || a.denoise_min_neighbors > 1000)
            throw UsageError(fmt::format("--denoise-min-neighbors {}: must be in [1, 1000]",
                                         a.denoise_min_neighbors));
        opt.denoise_radius = a.denoise_radius;
        opt.denoise_min_neighbors = int(a.denoise_min_neighbors);
    }
    if (a.denoise_auto) {
        if (a.denoise_radius > 0)
            throw UsageError(
                "--denoise-auto derives the radius: give it or --denoise-radius, not both");
        if (a.signal_only)
            throw UsageError(
                "--denoise-auto models the noise in the cloud: it cannot be combined with "
                "--signal-only");
        if (!(a.denoise_target_survival > 0) || a.denoise_target_survival > 0.5)
            throw UsageError(fmt::format("--denoise-target-survival {}: must be in (0, 0.5]",
                                         a.denoise_target_survival));
        if (!(a.denoise_signal_keep > 0) || !(a.denoise_signal_keep < 1))
            throw UsageError(
                fmt::format("--denoise-signal-keep {}: must be in (0, 1)", a.denoise_signal_keep));
        opt.denoise_auto = true;
        opt.denoise_target_survival = a.denoise_target_survival;
        opt.denoise_signal_keep = a.denoise_signal_keep;
    }
    if (a.ground) {
        for (auto [v, name] : {std::pair{a.ground_cell, "--ground-cell"},
                               {a.ground_window, "--ground-max-window"},
                               {a.ground_initial, "--ground-initial-distance"},
                               {a.ground_max, "--ground-max-distance"}})
            if (!(v > 0) || v > 1e4)
                throw UsageError(fmt::format("{} {}: must be in (0, 1e4]", name, v));
        if (!(a.ground_slope > 0) || a.ground_slope > 100)
            throw UsageError(fmt::format("--ground-slope {}: must be in (0, 100]", a.ground_slope));
        opt.ground = products::GroundParams{a.ground_cell,    a.ground_window, a.ground_slope,
                                            a.ground_initial, a.ground_max,    false};
    }
    if (a.first_photon_window < 1 || a.first_photon_window > products::kMaxFirstPhotonWindowPulses)
        throw UsageError(fmt::format("--first-photon-window {}: must be in [1, {}] pulses",
                                     a.first_photon_window, products::kMaxFirstPhotonWindowPulses));
    opt.first_photon_correction = a.first_photon;
    opt.first_photon_window_pulses = uint32_t(a.first_photon_window);
    if (a.thin_voxel < 0 || a.thin_voxel > 1e4)
        throw UsageError(
            fmt::format("--thin-voxel {}: must be in [0, 1e4] (0 = off)", a.thin_voxel));
    if (a.thin_voxel > 0) opt.thin_voxel = a.thin_voxel;
    Progress progress("points", "detections", 0, false);
    const products::PointsStats st = products::run_points(opt, progress);
    log::info(
        "points",
        "{} points of {} detections -> {} ({}, LAS {}, format {}); sidecar {}.json; wall {:.2f} s "
        "(georeference {:.2f} s, filters {:.2f} s, LAS {:.2f} s)",
        st.points, st.detections, a.output, st.crs_name, a.las_version, opt.point_format, a.output,
        st.wall_s, st.georeference_s, st.filters_s, st.write_s);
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
    // Owned by the spec (its option targets point into it, its run holds it): each command line
    // parses into fresh defaults, however many run in one process (the Python module).
    const auto a = std::make_shared<PointsArgs>();
    CommandSpec c;
    c.name = "points";
    c.summary = "georeference detections with the reported trajectory into a LAS point cloud";
    c.options = {
        {"detections", "detections file from photongate detect", &a->detections, true},
        {"-o,--output", "LAS file to write", &a->output, true},
        {"--crs",
         "output CRS, e.g. EPSG:32617 (default: the scene DEM's CRS, else the UTM zone of the "
         "origin)",
         &a->crs, false},
        {"--las-version", "1.4 (formats 6-8) or 1.2 (formats 1, 3)", &a->las_version, false},
        {"--point-format", "LAS point format (default 6 for 1.4, 1 for 1.2)", &a->point_format,
         false},
        {"--signal-only", "keep only detections whose truth label is signal", &a->signal_only,
         false},
        {"--denoise-radius",
         "density noise filter radius in CRS units (0 = off); removed points get class 7",
         &a->denoise_radius, false},
        {"--denoise-min-neighbors", "neighbours within the radius a point needs to be kept",
         &a->denoise_min_neighbors, false},
        {"--denoise-auto",
         "Geiger noise filter with radius and neighbour counts derived from the detector's noise "
         "rate and the pixel rays",
         &a->denoise_auto, false},
        {"--denoise-target-survival",
         "with --denoise-auto: allowed survival probability of a noise point away from the surface",
         &a->denoise_target_survival, false},
        {"--denoise-signal-keep",
         "with --denoise-auto: predicted keep of surface points the radius must reach",
         &a->denoise_signal_keep, false},
        {"--ground",
         "classify ground (class 2) with the approximate progressive morphological filter",
         &a->ground, false},
        {"--ground-cell", "ground filter grid cell, CRS units", &a->ground_cell, false},
        {"--ground-max-window", "largest object the ground filter removes, CRS units",
         &a->ground_window, false},
        {"--ground-slope", "terrain slope the ground filter tolerates (rise/run)", &a->ground_slope,
         false},
        {"--ground-initial-distance", "height above the opened surface still ground, CRS units",
         &a->ground_initial, false},
        {"--ground-max-distance", "largest such height, CRS units", &a->ground_max, false},
        {"--first-photon-correction",
         "Geiger mode: correct each pixel's first fires for the first-photon bias from its fire "
         "statistics",
         &a->first_photon, false},
        {"--first-photon-window",
         "with --first-photon-correction: consecutive pulses per pixel statistics window",
         &a->first_photon_window, false},
        {"--thin-voxel", "keep one point per voxel of this side (CRS units; 0 = off)",
         &a->thin_voxel, false},
    };
    c.run = [a, &g] { return run_points_command(*a, g); };
    return c;
}

}  // namespace photongate::app
