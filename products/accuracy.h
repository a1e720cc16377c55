// Accuracy of a DEM against a truth DEM on the same grid (DESIGN §7): error statistics overall
// and by slope class, coverage, and the USGS 3DEP quality level met. Pure C++ (no GDAL): the
// caller warps the DEM onto the truth grid first (raster_io_raster.h).
//
// Conventions
// - Grids are row-major, row 0 at the top (north-up rasters); a non-finite value (NaN) marks a
//   no-data cell. Values are heights in metres.
// - e = dem − truth over cells valid in both. bias = mean e; std = sample standard deviation
//   (n − 1; null for n < 2); rmse = √mean e²; mae = mean |e|;
//   nmad = 1.4826 · median |e − median e| (Höhle & Höhle 2009).
// - Percentiles (and medians) interpolate linearly between order statistics
//   (Hyndman & Fan 1996 type 7, numpy's default): for sorted x[0..n−1] and p in [0, 1],
//   h = (n − 1)·p, q = x[⌊h⌋] + (h − ⌊h⌋)·(x[⌊h⌋+1] − x[⌊h⌋]).
// - coverage = cells valid in both / cells valid in truth.
// - Slope is computed from the truth grid by Horn's (1981) 3×3 method with the cell size in
//   metres; a cell whose 8 neighbours are not all valid (grid edges, next to no-data) has no
//   slope and belongs to no slope class (it still counts in the overall figures).
// - Quality level (USGS Lidar Base Specification 2023, Table 2 "non-vegetated RMSEz" and ANPD):
//   QL0 RMSEz ≤ 5 cm and ≥ 8 pts/m², QL1 ≤ 10 cm and ≥ 8, QL2 ≤ 10 cm and ≥ 2,
//   QL3 ≤ 20 cm and ≥ 0.5; bounds inclusive. Without a density the level is judged by RMSEz
//   alone (the best level whose RMSEz bound is met) and quality_level_basis says so.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "sim/core/enum_names.h"

namespace photongate::products {

// Error statistics of one set of cells. Fields are NaN when undefined (no cells; std with one).
struct ErrorStats {
    int64_t n_cells = 0;
    double bias_m, std_m, rmse_m, mae_m, nmad_m, median_m, p90_abs_m, p95_abs_m, min_m, max_m;
};

struct SlopeClassStats {
    double min_rad = 0, max_rad = 0;  // [min, max); the last class includes its upper bound
    int64_t n_truth_cells = 0;        // truth-valid cells in this class
    double coverage = 0;              // NaN if the class has no truth cells
    ErrorStats stats;
};

enum class QualityLevel : uint8_t { kQL0, kQL1, kQL2, kQL3, kNone };
inline constexpr EnumNames<QualityLevel, 5> kQualityLevelNames{
    {"QL0", "QL1", "QL2", "QL3", "none"}};
inline const char* quality_level_name(QualityLevel level) {
    return kQualityLevelNames.name(level);
}

struct QualityJudgement {
    QualityLevel level = QualityLevel::kNone;
    std::string basis;  // e.g. "RMSEz 0.042 m <= 0.05 m and density 9.1 pts/m2 >= 8 pts/m2"
};
// The best level whose RMSEz and density bounds are both met; density_pts_m2 unset → RMSEz only.
QualityJudgement judge_quality_level(double rmse_m, std::optional<double> density_pts_m2);

struct AccuracyOptions {
    double cell_dx_m = 1, cell_dy_m = 1;  // truth cell size, metres (for the slope)
    // Slope class edges, radians, increasing; default 0, 5, 10, 20, 30, 90 degrees.
    std::vector<double> slope_edges_rad;
    std::optional<double> density_pts_m2;  // point density of the DEM's source cloud
};

struct AccuracyReport {
    ErrorStats overall;
    double coverage = 0;  // NaN if the truth has no valid cell
    int64_t n_truth_cells = 0;
    int64_t n_cells_without_slope = 0;  // valid-in-both cells outside every slope class
    std::vector<SlopeClassStats> slope_classes;
    std::optional<double> density_pts_m2;
    QualityJudgement quality;
    // report.json text: the DESIGN §7 names (bias_m, std_m, rmse_m, mae_m, nmad_m, p90_abs_m,
    // p95_abs_m, coverage, n_cells, quality_level) plus quality_level_basis, slope_classes,
    // median_m, min_m, max_m, n_truth_cells, density_pts_m2. Undefined numbers are null.
    std::string to_json() const;
};

// Linear-interpolation percentile (type 7 above) of an ascending sorted, non-empty sample.
double percentile_sorted(std::span<const double> sorted, double p);
// Statistics of a set of errors (any order; no NaN).
ErrorStats error_stats(std::vector<double> errors_m);
// Horn slope (radians) of each cell of a width × height grid; NaN where undefined.
std::vector<double> horn_slope_rad(std::span<const double> z_m, int width, int height, double dx_m,
                                   double dy_m);
// Compares `dem` with `truth` (same width × height, same grid). Throws std::invalid_argument if
// the sizes disagree or the options are invalid.
AccuracyReport compare_grids(std::span<const double> dem_m, std::span<const double> truth_m,
                             int width, int height, const AccuracyOptions& options);

}  // namespace photongate::products
