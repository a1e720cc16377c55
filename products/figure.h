// Figures drawn with Cairo (libcairo2, pkg-config `cairo`): the 2D-graphics layer of the plots
// (plot.h) and of the DEM error pictures (error_plots.h). A Figure records vector drawing
// commands (anti-aliased lines, discs, rectangles, text in DejaVu Sans through fontconfig,
// raster images such as the error map) on a Cairo recording surface, and replays them into any
// output: a PNG raster (one unit = one pixel), an SVG (one unit = one CSS pixel, text as glyph
// outlines) or a PDF (one unit = one point, fonts embedded as subsets) for papers.
// docs/report.md says why Cairo and not PLplot.
//
// Coordinates are figure units, x right, y down, origin at the top-left corner; a PNG pixel
// (x, y) covers [x, x+1) × [y, y+1), so a one-unit line is crisp when drawn through pixel
// centres (x + 0.5). Not thread-safe: one Figure per thread.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "products/raster_io_raster.h"
#include "sim/core/enum_names.h"

namespace photongate::products {

// An opaque 8-bit sRGB colour.
struct Rgb {
    uint8_t r, g, b;
    friend bool operator==(const Rgb&, const Rgb&) = default;
};
constexpr Rgb kWhite{255, 255, 255}, kBlack{0, 0, 0};

enum class FigureFormat { kPng, kSvg, kPdf };
// Each name is the file extension without the dot.
inline constexpr EnumNames<FigureFormat, 3> kFigureFormatNames{{"png", "svg", "pdf"}};
inline std::string_view figure_format_name(FigureFormat f) {
    return kFigureFormatNames.name(f);
}
// A comma-separated list as a user writes it (`--figures svg,pdf`, the pipeline's
// compare.figures): each item png, svg or pdf, none twice; "" = PNG only. PNG is always written
// (the report pages embed it), so the result starts with kPng and adds the others in the order
// given. Throws ConfigError naming `file`, `key` and the item otherwise.
std::vector<FigureFormat> parse_figure_formats(std::string_view list, const std::string& file,
                                               const std::string& key);
// The list back as text ("svg,pdf"; "" for PNG only), for stage keys and manifests.
std::string figure_formats_text(std::span<const FigureFormat> formats);

// Text size of axis labels, tick labels and legends, figure units (about 10 pt in a paper).
constexpr double kFontSize = 13.0;
enum class Align { kLeft, kCentre, kRight };

class Figure {
  public:
    // Width and height in figure units (pixels of the PNG), each in [1, 16384] (checked).
    Figure(int width, int height, Rgb background = kWhite);
    ~Figure();
    Figure(Figure&&) noexcept;
    Figure& operator=(Figure&&) noexcept;
    Figure(const Figure&) = delete;
    Figure& operator=(const Figure&) = delete;

    int width() const { return width_; }
    int height() const { return height_; }

    // Drawing is limited to the clip rectangle [x0, x1) × [y0, y1) until reset_clip().
    void set_clip(double x0, double y0, double x1, double y1);
    void reset_clip();

    void fill(double x0, double y0, double x1, double y1, Rgb c);  // [x0, x1) × [y0, y1)
    // One-unit outline just inside the box [x0, x1) × [y0, y1) (through the edge pixels' centres).
    void rect(double x0, double y0, double x1, double y1, Rgb c);
    // A polyline of the given stroke width with round caps and joins; dashed if dash > 0 (dash and
    // gap lengths in units). Fewer than two points draw nothing.
    void polyline(std::span<const double> xy, Rgb c, double width = 1.0, double dash = 0,
                  double gap = 0);
    void line(double x0, double y0, double x1, double y1, Rgb c, double width = 1.0);
    void dashed_line(double x0, double y0, double x1, double y1, Rgb c, double width, double dash,
                     double gap);
    void disc(double cx, double cy, double radius, Rgb c);                        // filled
    void circle(double cx, double cy, double radius, Rgb c, double width = 1.0);  // outline

    // UTF-8 text with the top of its line box at y; `align` places the string right of,
    // centred on or left of x. `bold` for titles.
    void text(double x, double y, std::string_view s, Align align = Align::kLeft, Rgb c = kBlack,
              double size = kFontSize, bool bold = false);
    // Text rotated 90° anticlockwise (reading bottom to top) with the top of its line box at x;
    // `align` places the string above (kLeft: starting at y), centred on, or below (kRight:
    // ending at y) y.
    void text_vertical(double x, double y, std::string_view s, Align align = Align::kCentre,
                       Rgb c = kBlack, double size = kFontSize);
    // Advance width and line height (ascent + descent) of text at `size`, figure units.
    double text_width(std::string_view s, double size = kFontSize, bool bold = false) const;
    double line_height(double size = kFontSize) const;

    // A raster drawn into the box [x, x + w) × [y, y + h), each image pixel a sharp block (nearest
    // neighbour; an SVG or PDF keeps the image at its own resolution).
    void image(double x, double y, double w, double h, const RgbaImage& img);

    // The figure as an RGBA raster, one pixel per unit.
    RgbaImage rasterise() const;
    // Writes the figure to `path` in `format` (through path + ".partial", renamed into place).
    // Throws Error if the file cannot be written.
    void save(const std::filesystem::path& path, FigureFormat format) const;
    // Writes stem.png, stem.svg, … one file per format; returns the paths written.
    std::vector<std::filesystem::path> save_all(const std::filesystem::path& stem,
                                                std::span<const FigureFormat> formats) const;

  private:
    struct State;
    std::unique_ptr<State> s_;
    int width_ = 0, height_ = 0;
};

}  // namespace photongate::products
