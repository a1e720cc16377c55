// Raster DEM (GeoTIFF or any GDAL raster) to a triangle mesh in the local ENU frame.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "sim/core/geodesy.h"
#include "sim/scene/mesh.h"

namespace photongate::sim {

// What to read from a DEM. Heights are band values (times the band's scale plus its offset,
// converted from feet if the band's unit says so) plus height_offset_m, taken as WGS84
// ellipsoidal heights: any vertical CRS in the file is ignored.
struct DemLoadOptions {
    std::filesystem::path path;
    uint16_t material = 0;          // index into the scene's MaterialTable, for every triangle
    double height_offset_m = 0.0;   // added to every elevation (e.g. geoid to ellipsoid), m
    std::optional<EnuRect> region;  // only this ENU area (plus one cell) is read; nullopt = all
};

// What load_dem read. The window is in pixels of the full raster (column x0, row y0).
struct DemLoadStats {
    uint64_t cells_read = 0;    // window_cols * window_rows
    uint64_t triangles = 0;     // triangles in the mesh
    uint64_t nodata_cells = 0;  // cells in the window equal to the nodata value or NaN
    int window_x0 = 0, window_y0 = 0, window_cols = 0, window_rows = 0;
    std::string crs_wkt;  // the raster's CRS (WKT2)
};

// Builds one vertex per valid cell, at the pixel centre, converted point by point raster CRS ->
// WGS84 geodetic (GDAL/OSR) -> ENU (frame). Each 2x2 block of cell centres gives two triangles
// split along the same diagonal, counter-clockwise seen from above; a triangle touching a nodata
// cell is left out, so holes stay open. Only vertices used by a triangle are kept. With a region,
// only the pixel window covering it (grown by one cell, clipped to the raster) is read, so memory
// scales with the window. mesh.name is the file name.
// Throws InputError (file cannot be opened, has no CRS or geotransform, does not cover the
// region, or yields no triangles) and ExternalError (a failed GDAL/OSR call). Thread-safe.
TriangleMesh load_dem(const DemLoadOptions& opt, const LocalFrame& frame,
                      DemLoadStats* stats = nullptr);

}  // namespace photongate::sim
