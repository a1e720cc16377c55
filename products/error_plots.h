// Pictures of a DEM's error: the error map with a diverging colour map and a colour bar, and the
// error histogram with axes, drawn as Figures (figure.h, Cairo): PNG for the report pages, SVG or
// PDF for papers.
#pragma once

#include <span>
#include <string>

#include "products/figure.h"

namespace photongate::products {

// The symmetric colour limit for the pictures: p95 |e|, at least 1 mm (so a perfect DEM still
// gets a readable scale).
double error_colour_limit_m(double p95_abs_m);

// Error map of a width × height grid of e = dem − truth (NaN = no data, drawn grey), colours
// from blue (−limit) through white (0) to red (+limit), values beyond the limits clamped; a
// colour bar with tick labels in metres on the right. The map is scaled (nearest cell) to about
// 700 units on its longer side.
// The map keeps one image pixel per cell in SVG and PDF. width, height > 0 and
// error_m.size() == width · height (checked).
Figure render_error_map(std::span<const double> error_m, int width, int height, double limit_m,
                        const std::string& title);

// Histogram of the errors (NaN skipped) over [−limit, +limit] in 60 bins, with x and y axes,
// ticks and labels; the count of errors beyond the range is printed under the axis.
Figure render_error_histogram(std::span<const double> error_m, double limit_m,
                              const std::string& title);

}  // namespace photongate::products
