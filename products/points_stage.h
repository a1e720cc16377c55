// The points stage: detections file → georeferenced LAS point cloud. Each detection is placed
// with the *reported* trajectory (georef.h), converted ENU → geodetic (GeographicLib) → the
// output CRS (GDAL/OSR), and written with intensity, return number and count, GPS time, scan
// angle, flight line (point source id) and the truth label (extra bytes "truth_label").
// Optional filters: a density noise filter (class 7) and ground classification (class 2); the
// sidecar JSON records them with the noise filter's precision and recall from the truth labels.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "products/ground.h"
#include "sim/core/progress.h"

namespace photongate::detect {
class DetectionsReader;
}

namespace photongate::products {

inline constexpr uint32_t kMaxFirstPhotonWindowPulses = 1000000;

struct PointsOptions {
    std::filesystem::path detections, output;
    // Detections made in memory (photongate survey): used instead of reading `detections`.
    const detect::DetectionsReader* in_memory = nullptr;
    std::string crs;    // "" = the cube's products CRS (scene DEM's, else UTM of the origin)
    int las_minor = 4;  // 4 → LAS 1.4 (formats 6, 7, 8); 2 → LAS 1.2 (formats 1, 3)
    int point_format = 6;
    bool signal_only = false;  // keep only detections labelled signal (truth, for studies)
    // Density noise filter (class 7 for removed points): radius and neighbour count.
    std::optional<double> denoise_radius;
    int denoise_min_neighbors = 2;
    // Automatic density noise filter for Geiger data (denoise_auto.h): the radius (ENU metres)
    // and each point's neighbour count follow from the detector's noise rate and every pulse's
    // pixel rays, so that a noise point away from the surface survives with at most
    // denoise_target_survival. Exclusive with denoise_radius and signal_only.
    bool denoise_auto = false;
    double denoise_target_survival = 0.01;  // in (0, 0.5]
    double denoise_signal_keep =
        0.99;  // predicted surface-point keep the radius must reach, (0, 1)
    // Geiger first-photon bias correction (first_photon.h) from each pixel's fire statistics
    // over windows of this many consecutive pulses; off by default.
    bool first_photon_correction = false;
    uint32_t first_photon_window_pulses = 64;  // in [1, kMaxFirstPhotonWindowPulses]
    // Ground classification (class 2) of the points the noise filter kept.
    std::optional<GroundParams> ground;
    // Voxel thinning (after classification): one point per cube of this side, CRS units.
    std::optional<double> thin_voxel;
};

struct PointsStats {
    uint64_t detections = 0, points = 0;
    uint64_t noise_removed = 0, ground = 0;
    double noise_precision = 0, noise_recall = 0;  // of the density filter, from the truth labels
    // Automatic filter: derived radius, recall over dark + background only, and noise survival
    // (uncorrelated noise with no signal point within the radius) predicted vs measured.
    double noise_radius_m = 0, noise_recall_uncorrelated = 0;
    double noise_survival_predicted = 0, noise_survival_measured = 0;
    uint64_t noise_isolated = 0;
    // First-photon correction: detections corrected, mean μ, mean correction, saturated windows.
    uint64_t first_photon_corrected = 0, first_photon_saturated_windows = 0,
             first_photon_windows = 0;
    double first_photon_mean_mu = 0, first_photon_mean_correction_s = 0,
           first_photon_uncertainty_s = 0;
    std::string crs_name;
    double wall_s = 0.0;
    // Where wall_s went: pulse geometry and georeferencing (parallel), the filters, the LAS
    // file (encoding and writing, serial).
    double georeference_s = 0.0, filters_s = 0.0, write_s = 0.0;
    // ENU → CRS: second-order patches built, and points transformed exactly (their patch
    // failed its check, or no patch was near and the build budget was spent; crs_patch.h).
    uint64_t crs_patches = 0, crs_exact_points = 0;
};

PointsStats run_points(const PointsOptions& opt, Progress& progress);

}  // namespace photongate::products
