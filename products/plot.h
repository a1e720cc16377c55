// Plots for study reports (pure C++, no GDAL, no Python): x–y line and marker plots with nice
// ticks, grid, legend and labels, rasterised in-process into an RgbaImage (saved by write_png,
// raster_io_raster.h) so that library code needs no subprocess and gives the same bytes on every
// machine. The Canvas below is the small raster toolkit the plots (and error_plots.cpp) draw with.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "products/raster_io_raster.h"

namespace photongate::products {

// One data series of a plot. Points whose x or y is NaN/inf (or non-positive on a log axis) are
// skipped, and the line breaks there.
struct PlotSeries {
    std::string label;         // legend entry ("" = no legend entry)
    std::vector<double> x, y;  // same length (checked), in the caller's units
    bool line = true, markers = true;
    bool dashed = false;  // draw the line dashed
    int colour = -1;  // index into a fixed qualitative palette (tab10); -1 = next unused
    std::vector<std::string> point_labels;  // optional small label next to each marker
};

// A whole plot: axes, series and the image size in pixels.
struct PlotSpec {
    std::string title, x_label, y_label;
    bool log_x = false, log_y = false;  // log axes need positive values
    std::vector<PlotSeries> series;
    int width = 820, height = 560;  // pixels, > 0 (checked)
};

// Axes with nice ticks (1-2-5 steps, or decades on log axes), grid lines, tick labels in a
// compact %g-like format, legend (placed in the plot corner that hides the fewest points),
// title and axis labels (the y label reads bottom to top). Degenerate data (no points, one
// point, a constant x or y) gets a padded range.
RgbaImage render_plot(const PlotSpec& spec);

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

// Pareto front (minimise both): indices of the points not dominated by another, sorted by x
// (then by index). A point dominates another if it is ≤ in both coordinates and < in one; of
// exact duplicates on the front all are kept. Points with a NaN coordinate are ignored.
std::vector<size_t> pareto_front(std::span<const double> x, std::span<const double> y);

// An opaque 8-bit sRGB colour.
struct Rgb {
    uint8_t r, g, b;
    friend bool operator==(const Rgb&, const Rgb&) = default;
};
constexpr Rgb kWhite{255, 255, 255}, kBlack{0, 0, 0};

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

// Built-in 5×7 bitmap font covering printable ASCII (other bytes draw as '?'); each glyph dot is
// `scale` × `scale` pixels and glyphs advance by 6 dots.
constexpr int kTextScale = 2;
constexpr int kTextAdvance = 6 * kTextScale;                 // pixels per character at kTextScale
constexpr int kTextHeight = 7 * kTextScale;                  // pixels
int text_width(std::string_view s, int scale = kTextScale);  // pixels
enum class Align { kLeft, kCentre, kRight };

// An RGB raster (opaque) with clipped drawing: fills, anti-aliased lines and circles, dashed
// lines and bitmap text, horizontal or rotated. Coordinates are pixels, x right, y down; a pixel
// (x, y) covers [x, x+1) × [y, y+1), so its centre is (x + 0.5, y + 0.5). Not thread-safe.
class Canvas {
  public:
    Canvas(int width, int height, Rgb background = kWhite);
    int width() const { return img_.width; }
    int height() const { return img_.height; }
    Rgb at(int x, int y) const;  // black outside the canvas

    // Drawing is limited to the clip rectangle [x0, x1) × [y0, y1) (default: the whole canvas).
    void set_clip(int x0, int y0, int x1, int y1);
    void reset_clip();

    void set(int x, int y, Rgb c);
    void blend(int x, int y, Rgb c, double alpha);     // alpha in [0, 1]
    void fill(int x0, int y0, int x1, int y1, Rgb c);  // [x0, x1) × [y0, y1)
    void rect(int x0, int y0, int x1, int y1, Rgb c);  // 1-pixel outline of the same box
    // Anti-aliased segment of the given width (pixels) between two points.
    void line(double x0, double y0, double x1, double y1, Rgb c, double width = 1.0);
    // The same, drawn as dashes of `dash` pixels separated by gaps of `gap` pixels.
    void dashed_line(double x0, double y0, double x1, double y1, Rgb c, double width, double dash,
                     double gap);
    void disc(double cx, double cy, double radius, Rgb c);  // filled, anti-aliased
    void circle(double cx, double cy, double radius, Rgb c, double width = 1.0);  // outline

    // Text with its top-left corner at (x, y); `align` places the string left of, centred on or
    // right of x.
    void text(int x, int y, std::string_view s, Align align = Align::kLeft, Rgb c = kBlack,
              int scale = kTextScale);
    // Text rotated 90° anticlockwise (reading bottom to top) with its left edge at x; `align`
    // places the string above (kLeft: starting at y), centred on, or below (kRight: ending at y).
    void text_vertical(int x, int y, std::string_view s, Align align = Align::kCentre,
                       Rgb c = kBlack, int scale = kTextScale);

    RgbaImage take() { return std::move(img_); }

  private:
    bool inside(int x, int y) const {
        return x >= clip_x0_ && y >= clip_y0_ && x < clip_x1_ && y < clip_y1_;
    }
    RgbaImage img_;
    int clip_x0_ = 0, clip_y0_ = 0, clip_x1_ = 0, clip_y1_ = 0;
};

}  // namespace photongate::products
