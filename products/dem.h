// DEMs from point clouds (DESIGN §7): ground points (class 2 when the file is classified, else
// every point; --all-points forces every point) or, for a DSM, first returns, gridded at a
// resolution in the LAS file's CRS and units:
//   tin   Delaunay triangulation, linear inside triangles (GDAL grid "linear"); no
//         extrapolation outside the hull
//   mean  mean of the points in each cell;  min  their minimum
//   idw   inverse distance to the power 2 of the nearest 12 points within 2 cells (GDAL grid)
// Cells are centred on multiples of the resolution (as most DTM products are); rows run north
// to south.
// Empty cells are nodata (-9999) unless gap filling interpolates them (GDALFillNodata, up to
// max_fill_cells away). Output: GeoTIFF float32, CRS of the LAS file, written as PATH.partial
// and renamed when complete.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "products/las_io.h"
#include "products/raster_io_raster.h"
#include "sim/core/enum_names.h"

namespace photongate::products {

enum class DemMethod { kTin, kMean, kMin, kIdw };
inline constexpr EnumNames<DemMethod, 4> kDemMethodNames{{"tin", "mean", "min", "idw"}};
inline const char* dem_method_name(DemMethod m) {
    return kDemMethodNames.name(m);
}

struct DemOptions {
    std::filesystem::path input, output;
    double resolution = 1.0;  // in the LAS file's horizontal unit
    DemMethod method = DemMethod::kTin;
    bool all_points = false;  // ignore the classification
    bool dsm = false;         // first returns of every class but noise (7, 18)
    int max_fill_cells = 0;   // 0 = no gap filling
};

struct DemStats {
    uint64_t points_read = 0, points_used = 0;
    uint32_t cols = 0, rows = 0;
    uint64_t nodata_cells = 0;
    std::string selection;  // "class 2", "all points", "first returns"
    std::string crs;
};

inline constexpr double kDemNoData = -9999.0;

DemStats run_dem(const DemOptions& opt);

// Grids scattered values (x, y in the units of `crs`) with a DEM method at a resolution, with
// the cells laid out as run_dem lays them out (centred on multiples of the resolution, over the
// points' bounds); empty cells are NaN. The error budget grids error fields with it to weight
// them as the DEM will (a TIN weights a point by the triangles it is a vertex of).
Raster grid_values(const std::vector<double>& x, const std::vector<double>& y,
                   const std::vector<double>& values, double resolution, DemMethod method,
                   const CrsInfo& crs);

// First returns that are not noise (classes 7, 18) per m² of the raster's valid cells, counting
// the points that fall in those cells (points and raster in the same CRS): the nominal pulse
// density the USGS quality levels are judged by.
double first_return_density(const std::vector<LasPoint>& points, const Raster& area);

}  // namespace photongate::products
