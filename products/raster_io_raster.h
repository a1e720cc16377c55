// Single-band rasters through GDAL (part of the products stage's GDAL wrapper, STYLE §1): read a
// GeoTIFF with its geotransform, CRS and no-data; warp one raster onto another's grid and CRS
// (GDAL's warper, bilinear, in memory); write a float32 GeoTIFF; save an RGBA image as PNG.
// Files are written as PATH.partial and renamed into place. No GDAL type appears here.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "products/raster_io.h"

namespace photongate::products {

// A north-up or rotated single-band raster held as doubles; NaN marks a no-data cell.
struct Raster {
    int width = 0, height = 0;
    // GDAL geotransform: x = gt[0] + col·gt[1] + row·gt[2], y = gt[3] + col·gt[4] + row·gt[5]
    // at a cell's top-left corner, in the CRS's axis units.
    std::array<double, 6> geotransform{0, 1, 0, 0, 0, -1};
    CrsInfo crs;                 // empty: the file carries no CRS
    std::vector<double> values;  // row-major, row 0 at the top
    std::string source;          // file it came from (for messages)

    double& at(int col, int row) { return values[size_t(row) * size_t(width) + size_t(col)]; }
};

// Reads band 1 of `path`; cells equal to the band's no-data value (or NaN) become NaN. Heights
// keep the file's unit (see vertical_scale_to_m). Throws InputError if it cannot be read.
Raster read_raster(const std::string& path);
// What read_raster checks before it reads the cells (the file opens as a raster with a band, a
// geotransform and a readable CRS): a Raster with no values. For checking an input before a
// long run that needs it at the end.
Raster probe_raster(const std::string& path);

// Metres per vertical unit of `r`: the CRS's vertical unit, 1 when the CRS gives none (no CRS,
// or no vertical part on a CrsInfo without a linear unit).
double vertical_scale_to_m(const Raster& r);

// The cell size of `r` in metres along x and y: the geotransform's pixel sizes times the
// horizontal unit; for a geographic CRS, degrees times the WGS84 radii of curvature at the
// raster's centre latitude. With no CRS the axis units are taken to be metres.
std::array<double, 2> cell_size_m(const Raster& r);

// True if `a` and `b` have the same size and geotransform (within 1e-9 cell) and the same CRS
// (both empty, or OSR-equivalent).
bool same_grid(const Raster& a, const Raster& b);

// `src` resampled onto `grid`'s cells and CRS with GDAL's warper (bilinear from the 4 source
// cells around each destination cell centre, also when the source is finer: XSCALE = YSCALE =
// 1, no kernel widening; exact per-pixel transform, Float64 working type, no-data respected: cells
// whose source footprint holds no valid value stay NaN). When the grids are the same (same_grid)
// the values are copied unchanged. CRS policy: both rasters with a CRS → reprojected; neither →
// both are taken to be in the same local CRS and only the geotransforms are used; exactly one →
// InputError (cannot be aligned).
Raster warp_to_grid(const Raster& src, const Raster& grid);

// Writes `r` as a float32 Cloud-Optimized GeoTIFF (GDAL's COG driver: 512 × 512 tiles, DEFLATE
// with the floating-point predictor, averaged overviews) with its geotransform, CRS and no-data
// -9999 (NaN cells). Throws ExternalError if GDAL fails.
void write_geotiff_f32(const Raster& r, const std::string& path);
// Writes `layers` float32 bands on `grid`'s grid, geotransform and CRS (its values unused):
// values[(band·height + row)·width + col], no no-data value (a voxel grid: docs/scene.md).
void write_geotiff_layers_f32(const Raster& grid, int layers, const std::vector<float>& values,
                              const std::string& path);

// An 8-bit RGBA image, row-major, row 0 at the top.
struct RgbaImage {
    int width = 0, height = 0;
    std::vector<uint8_t> rgba;  // 4 · width · height
};
// Saves `image` as PNG (GDAL's PNG driver, CreateCopy from MEM).
void write_png(const RgbaImage& image, const std::string& path);

}  // namespace photongate::products
