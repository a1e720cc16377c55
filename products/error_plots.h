// Pictures of a DEM's error (pure C++, no GDAL): the error map with a diverging colour map and a
// colour bar, and the error histogram with axes. They are rasterised here, with a built-in 5×7
// bitmap font (digits, signs and the few letters the labels use), and saved by write_png
// (raster_io_raster.h). Rasterising in-process keeps library code free of subprocesses and of a
// Python/matplotlib dependency, and gives the same bytes on every machine.
#pragma once

#include <span>
#include <string>

#include "products/raster_io_raster.h"

namespace photongate::products {

// The symmetric colour limit for the pictures: p95 |e|, at least 1 mm (so a perfect DEM still
// gets a readable scale).
double error_colour_limit_m(double p95_abs_m);

// Error map of a width × height grid of e = dem − truth (NaN = no data, drawn grey), colours
// from blue (−limit) through white (0) to red (+limit), values beyond the limits clamped; a
// colour bar with tick labels in metres on the right. The map is scaled (nearest cell) to about
// 700 pixels on its longer side.
RgbaImage render_error_map(std::span<const double> error_m, int width, int height, double limit_m,
                           const std::string& title);

// Histogram of the errors (NaN skipped) over [−limit, +limit] in 60 bins, with x and y axes,
// ticks and labels; the count of errors beyond the range is printed under the axis.
RgbaImage render_error_histogram(std::span<const double> error_m, double limit_m,
                                 const std::string& title);

}  // namespace photongate::products
