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

namespace photongate::products {

struct PointsOptions {
    std::filesystem::path detections, output;
    std::string crs;            // "" = the cube's products CRS (scene DEM's, else UTM of the origin)
    int las_minor = 4;          // 4 → LAS 1.4 (formats 6, 7, 8); 2 → LAS 1.2 (formats 1, 3)
    int point_format = 6;
    bool signal_only = false;   // keep only detections labelled signal (truth, for studies)
    // Density noise filter (class 7 for removed points): radius and neighbour count.
    std::optional<double> denoise_radius;
    int denoise_min_neighbors = 2;
    // Ground classification (class 2) of the points the noise filter kept.
    std::optional<GroundParams> ground;
    // Voxel thinning (after classification): one point per cube of this side, CRS units.
    std::optional<double> thin_voxel;
};

struct PointsStats {
    uint64_t detections = 0, points = 0;
    uint64_t noise_removed = 0, ground = 0;
    double noise_precision = 0, noise_recall = 0;  // of the density filter, from the truth labels
    std::string crs_name;
    double wall_s = 0.0;
};

PointsStats run_points(const PointsOptions& opt, Progress& progress);

}  // namespace photongate::products
