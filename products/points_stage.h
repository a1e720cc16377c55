// The points stage: detections file → georeferenced LAS point cloud. Each detection is placed
// with the *reported* trajectory (georef.h), converted ENU → geodetic (GeographicLib) → the
// output CRS (GDAL/OSR), and written with intensity, return number and count, GPS time, scan
// angle, flight line (point source id) and the truth label (extra bytes "truth_label").
// Filters (noise, ground) and DEMs are not part of it yet.
#pragma once

#include <filesystem>
#include <string>

#include "sim/core/progress.h"

namespace photongate::products {

struct PointsOptions {
    std::filesystem::path detections, output;
    std::string crs;            // "" = the cube's products CRS (scene DEM's, else UTM of the origin)
    int las_minor = 4;          // 4 → LAS 1.4 (formats 6, 7, 8); 2 → LAS 1.2 (formats 1, 3)
    int point_format = 6;
    bool signal_only = false;   // keep only detections labelled signal (truth, for studies)
};

struct PointsStats {
    uint64_t detections = 0, points = 0;
    std::string crs_name;
    double wall_s = 0.0;
};

PointsStats run_points(const PointsOptions& opt, Progress& progress);

}  // namespace photongate::products
