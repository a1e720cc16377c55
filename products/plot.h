// Plots for study and replicate reports: x–y line and marker plots with nice ticks, grid, legend
// and labels, drawn in-process as a Figure (figure.h, Cairo), saved as PNG and, for papers, SVG
// or PDF. No subprocess and no Python/matplotlib: the same figure on every machine with the same
// fonts.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "products/figure.h"

namespace photongate::products {

// One data series of a plot. Points whose x or y is NaN/inf (or non-positive on a log axis) are
// skipped, and the line breaks there.
struct PlotSeries {
    std::string label;         // legend entry ("" = no legend entry)
    std::vector<double> x, y;  // same length (checked), in the caller's units
    bool line = true, markers = true;
    bool dashed = false;  // draw the line dashed
    int colour = -1;      // index into a fixed qualitative palette (tab10); -1 = next unused
    std::vector<std::string> point_labels;  // optional small label next to each marker
};

// A whole plot: axes, series and the image size in pixels.
struct PlotSpec {
    std::string title, x_label, y_label;
    bool log_x = false, log_y = false;  // log axes need positive values
    std::vector<PlotSeries> series;
    int width = 820, height = 560;  // figure units (PNG pixels), in [1, 16384] (checked)
};

// Axes with nice ticks (1-2-5 steps, or decades on log axes), grid lines, tick labels in a
// compact %g-like format, legend (placed in the plot corner that hides the fewest points),
// title and axis labels (the y label reads bottom to top). Degenerate data (no points, one
// point, a constant x or y) gets a padded range.
Figure render_plot(const PlotSpec& spec);

// The data-to-pixel mapping render_plot uses for `spec`: the plot area [x0, x1] × [y0, y1] in
// pixels (y down) and the data range shown on each axis.
struct PlotFrame {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;             // plot area, pixels
    double x_lo = 0, x_hi = 1, y_lo = 0, y_hi = 1;  // data range at the area's edges
    bool log_x = false, log_y = false;
    // Pixel position of a data value (the point falls in pixel column floor(pixel_x(x)) and row
    // floor(pixel_y(y))); NaN if it cannot be shown (non-finite, or ≤ 0 on a log axis).
    double pixel_x(double x) const;
    double pixel_y(double y) const;
};
PlotFrame plot_frame(const PlotSpec& spec);

// Colour `index` (mod 10) of the qualitative palette render_plot uses for its series.
Rgb palette_colour(int index);

// Tick values over [lo, hi]: multiples of a 1-2-5 step giving about `n` intervals.
struct Ticks {
    std::vector<double> values;
    double step = 1;
};
Ticks nice_ticks(double lo, double hi, int n);
// Labels for linear ticks in a compact %g-like format: fixed decimals set by the step while the
// largest |value| is in [1e-4, 1e6), otherwise mantissa and exponent ("2.5e-7", "1e12").
std::vector<std::string> tick_labels(const Ticks& ticks);
// A label with a typographic minus (U+2212, "−0.05") for a leading hyphen-minus.
std::string with_minus_sign(const std::string& label);

}  // namespace photongate::products
