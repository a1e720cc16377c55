#include "products/plot.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <vector>

#include "sim/core/error.h"
#include "tests/support/cli_support.h"
#include "tests/support/test_support.h"

namespace photongate::products {
namespace {

using test::slurp;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

Rgb pixel(const RgbaImage& img, int x, int y) {
    const uint8_t* p = &img.rgba[4 * (size_t(y) * size_t(img.width) + size_t(x))];
    return {p[0], p[1], p[2]};
}

// The pixel where render_plot draws the marker of data point (x, y).
Rgb marker_pixel(const PlotSpec& spec, const RgbaImage& img, double x, double y) {
    const PlotFrame f = plot_frame(spec);
    const double px = f.pixel_x(x), py = f.pixel_y(y);
    EXPECT_TRUE(std::isfinite(px) && std::isfinite(py));
    return pixel(img, int(std::floor(px)), int(std::floor(py)));
}

bool all_pixels_opaque(const RgbaImage& img) {
    for (size_t i = 3; i < img.rgba.size(); i += 4)
        if (img.rgba[i] != 255) return false;
    return true;
}

TEST(NiceTicks, UsesOneTwoFiveSteps) {
    const Ticks t = nice_ticks(-0.1, 0.1, 4);
    EXPECT_DOUBLE_EQ(t.step, 0.05);
    ASSERT_EQ(t.values.size(), 5u);
    EXPECT_EQ(t.values[2], 0.0);
    EXPECT_EQ(tick_labels(t), (std::vector<std::string>{"-0.10", "-0.05", "0.00", "0.05", "0.10"}));
    EXPECT_DOUBLE_EQ(nice_ticks(0, 1000, 5).step, 200.0);
}

TEST(NiceTicks, HugeAndTinyMagnitudesGetCompactLabels) {
    EXPECT_EQ(tick_labels(nice_ticks(1e12, 3e12, 4)),
              (std::vector<std::string>{"1e12", "1.5e12", "2e12", "2.5e12", "3e12"}));
    EXPECT_EQ(tick_labels(nice_ticks(0, 4e-7, 4)),
              (std::vector<std::string>{"0", "1e-7", "2e-7", "3e-7", "4e-7"}));
    // A step far below the values' magnitude still terminates with distinct labels.
    const Ticks t = nice_ticks(1e15, 1e15 + 10, 5);
    ASSERT_GE(t.values.size(), 2u);
    const auto labels = tick_labels(t);
    EXPECT_NE(labels.front(), labels.back());
}

PlotSpec two_series() {
    PlotSpec spec;
    spec.title = "RMSEz vs cost [sample] 100% ok?";
    spec.x_label = "pulse rate (kHz)";
    spec.y_label = "RMSEz (m)";
    PlotSeries a;
    a.label = "ground_filter=csf";
    a.x = {100, 200, 400, 800};
    a.y = {0.30, 0.21, 0.15, 0.12};
    a.point_labels = {"a", "b", "c", "d"};
    PlotSeries b;
    b.label = "smrf";
    b.x = {100, 200, 400, 800};
    b.y = {0.25, 0.18, 0.17, 0.16};
    b.line = false;
    spec.series = {a, b};
    return spec;
}

TEST(RenderPlot, ImageHasTheRequestedSize) {
    PlotSpec spec = two_series();
    spec.width = 640, spec.height = 400;
    const RgbaImage img = render_plot(spec).rasterise();
    EXPECT_EQ(img.width, 640);
    EXPECT_EQ(img.height, 400);
    EXPECT_EQ(img.rgba.size(), size_t(4) * 640 * 400);
    EXPECT_TRUE(all_pixels_opaque(img));
}

TEST(RenderPlot, MarkersHaveTheSeriesColourAtTheirDataPoint) {
    const PlotSpec spec = two_series();
    const RgbaImage img = render_plot(spec).rasterise();
    EXPECT_EQ(marker_pixel(spec, img, 200, 0.21), palette_colour(0));
    EXPECT_EQ(marker_pixel(spec, img, 800, 0.16), palette_colour(1));
    // Away from every series the plot area is background (white) or grid (light grey).
    const PlotFrame f = plot_frame(spec);
    const Rgb empty = pixel(img, int(f.pixel_x(650)) + 3, int(f.pixel_y(0.28)) + 1);
    EXPECT_GE(empty.r, 200);
    EXPECT_EQ(empty.r, empty.b);
}

TEST(RenderPlot, ExplicitColourAndLogAxesPlaceMarkers) {
    PlotSpec spec;
    spec.log_x = spec.log_y = true;
    PlotSeries s;
    s.x = {1e-3, 1e-1, 10, 1e3, -5, 0};  // the last two cannot be shown on log axes
    s.y = {1e5, 1e3, 10, 0.1, 1, 1};
    s.colour = 3;
    spec.series = {s};
    const RgbaImage img = render_plot(spec).rasterise();
    EXPECT_EQ(marker_pixel(spec, img, 10, 10), palette_colour(3));
    EXPECT_EQ(marker_pixel(spec, img, 1e-3, 1e5), palette_colour(3));
    const PlotFrame f = plot_frame(spec);
    EXPECT_TRUE(std::isnan(f.pixel_x(-5)));
    EXPECT_LT(f.x_lo, 1e-3);
    EXPECT_GT(f.x_hi, 1e3);
}

TEST(RenderPlot, AutomaticColoursSkipExplicitlyClaimedOnes) {
    PlotSpec spec;
    PlotSeries a, b;
    a.x = {0}, a.y = {0}, a.colour = 0;
    b.x = {1}, b.y = {1};
    spec.series = {a, b};
    const RgbaImage img = render_plot(spec).rasterise();
    EXPECT_EQ(marker_pixel(spec, img, 0, 0), palette_colour(0));
    EXPECT_EQ(marker_pixel(spec, img, 1, 1), palette_colour(1));
}

TEST(RenderPlot, DegenerateInputsDoNotCrash) {
    std::vector<PlotSpec> specs;
    auto with = [&](std::vector<double> x, std::vector<double> y, bool log_x = false,
                    bool log_y = false) {
        PlotSpec spec;
        spec.log_x = log_x, spec.log_y = log_y;
        PlotSeries s;
        s.label = "s";
        s.x = std::move(x), s.y = std::move(y);
        spec.series = {s};
        specs.push_back(spec);
    };
    specs.push_back(PlotSpec{});                    // no series
    with({}, {});                                   // empty series
    with({5}, {5});                                 // one point
    with({0}, {0});                                 // one point at zero
    with({2, 2, 2}, {1, 2, 3});                     // all x equal
    with({1, 2, 3}, {7, 7, 7});                     // all y equal
    with({1e-300, 2e-300}, {1e300, -1e300});        // extreme magnitudes
    with({-1.7e308, 1.7e308}, {0, 1});              // span overflows
    with({kNan, kInf, 1, -kInf}, {1, 2, kNan, 3});  // nothing finite
    with({1e15, 1e15 + 1}, {1, 2});                 // tiny relative span
    with({1, 1}, {3, 3}, true, true);               // log, one distinct point
    with({-1, 0}, {-1, 0}, true, true);             // log, nothing positive
    with({3, 4.5}, {3, 4}, true, true);             // log, under a decade
    with({1e-200, 1e200}, {1, 2}, true, false);     // log, many decades
    for (PlotSpec& spec : specs) {
        spec.title = "degenerate";
        spec.x_label = "x";
        spec.y_label = "y";
        const RgbaImage img = render_plot(spec).rasterise();
        EXPECT_EQ(img.width, 820);
        EXPECT_EQ(img.height, 560);
        const PlotFrame f = plot_frame(spec);
        EXPECT_LT(f.x_lo, f.x_hi);
        EXPECT_LT(f.y_lo, f.y_hi);
    }
    PlotSpec tiny = two_series();
    tiny.width = 20, tiny.height = 10;
    EXPECT_EQ(render_plot(tiny).rasterise().rgba.size(), size_t(4) * 20 * 10);
}

TEST(RenderPlot, OnePointIsCentredInAPaddedRange) {
    PlotSpec spec;
    PlotSeries s;
    s.x = {3}, s.y = {-2};
    spec.series = {s};
    const PlotFrame f = plot_frame(spec);
    EXPECT_NEAR(f.pixel_x(3), 0.5 * (f.x0 + f.x1) + 0.5, 1e-9);
    EXPECT_NEAR(f.pixel_y(-2), 0.5 * (f.y0 + f.y1) + 0.5, 1e-9);
    const RgbaImage img = render_plot(spec).rasterise();
    EXPECT_EQ(marker_pixel(spec, img, 3, -2), palette_colour(0));
}

// Ink of a raster: pixels darker than mid grey, and their bounding box.
struct Ink {
    int count = 0, x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
};
Ink ink(const RgbaImage& img) {
    Ink k;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x)
            if (pixel(img, x, y).r < 128) {
                ++k.count;
                k.x0 = std::min(k.x0, x), k.y0 = std::min(k.y0, y), k.x1 = std::max(k.x1, x),
                k.y1 = std::max(k.y1, y);
            }
    return k;
}

TEST(Figure, TextHasInkAndMetricsThatAddUp) {
    for (const char* s : {"0", "m", "RMSEz", "\u00b10.012", "\u22120.5", "\u03c3"}) {
        Figure fig(120, 30);
        fig.text(4, 4, s);
        EXPECT_GT(ink(fig.rasterise()).count, 4) << s;
    }
    Figure fig(10, 10);
    const double w3 = fig.text_width("abc"), w6 = fig.text_width("abcabc");
    EXPECT_GT(w3, 0.9 * 3 * 0.5 * kFontSize);  // DejaVu Sans lower case is about 0.6 em wide
    EXPECT_LT(w3, 3 * 0.8 * kFontSize);
    EXPECT_NEAR(w6, 2 * w3, 0.5);
    EXPECT_NEAR(fig.text_width("abc", 2 * kFontSize), 2 * w3, 0.5);
    EXPECT_GT(fig.line_height(), kFontSize);
    EXPECT_LT(fig.line_height(), 1.5 * kFontSize);
    // Aligned right at x, the ink ends at x.
    Figure r(200, 30);
    r.text(150, 4, "Align", Align::kRight);
    const Ink k = ink(r.rasterise());
    EXPECT_NEAR(k.x1, 150, 2);
    EXPECT_NEAR(k.x0, 150 - r.text_width("Align"), 3);
    // Top-aligned: the ink starts below y and stays within one line.
    EXPECT_GE(k.y0, 4);
    EXPECT_LE(k.y1, 4 + r.line_height());
}

TEST(Figure, VerticalTextIsTheHorizontalTextRotated) {
    const std::string s = "Ab%_y";
    Figure h(100, 40), v(40, 100);
    h.text(10, 10, s);
    v.text_vertical(10, 90, s, Align::kLeft);  // starts at y = 90 and reads upwards
    const Ink a = ink(h.rasterise()), b = ink(v.rasterise());
    // The horizontal text starts at x = 10, the vertical one at y = 90 reading upwards, so ink at
    // x in the first lies at y = 90 − (x − 10) = 100 − x in the second, and its rows become the
    // second's columns; to within a pixel or two of hinting.
    EXPECT_NEAR(b.x0, a.y0, 1.5);
    EXPECT_NEAR(b.x1, a.y1, 1.5);
    EXPECT_NEAR(b.y0, 100 - a.x1, 2.5);
    EXPECT_NEAR(b.y1, 100 - a.x0, 2.5);
    EXPECT_NEAR(double(b.count), double(a.count), 0.15 * a.count);
}

TEST(Figure, LinesAndDiscsCoverTheirPixels) {
    Figure fig(40, 40);
    const Rgb red{200, 0, 0};
    fig.line(5.5, 5.5, 34.5, 34.5, red, 1.5);
    fig.disc(10, 30, 4, red);
    fig.dashed_line(0, 2.5, 40, 2.5, red, 1.0, 4, 4);
    fig.circle(30, 10, 5, red, 1.0);
    fig.line(kNan, 0, 1e300, -1e300, red, 2.0);  // ignored by Cairo, never a crash
    fig.fill(36, 36, 40, 40, kBlack);
    fig.rect(30, 30, 36, 36, kBlack);
    const RgbaImage img = fig.rasterise();
    EXPECT_EQ(pixel(img, 20, 20), red);
    EXPECT_EQ(pixel(img, 20, 5), kWhite);
    EXPECT_EQ(pixel(img, 9, 29), red);
    EXPECT_EQ(pixel(img, 1, 2), red);
    EXPECT_EQ(pixel(img, 6, 2), kWhite);  // in the first gap
    EXPECT_EQ(pixel(img, 30, 10), kWhite);
    EXPECT_EQ(pixel(img, 38, 38), kBlack);
    EXPECT_EQ(pixel(img, 30, 33), kBlack);  // the outline lies on the box's edge pixels
    EXPECT_EQ(pixel(img, 34, 31), kWhite);  // inside the box, clear of the diagonal
    EXPECT_TRUE(all_pixels_opaque(img));
}

TEST(Figure, ImagesAreDrawnAsSharpBlocks) {
    RgbaImage cells;
    cells.width = 2, cells.height = 1;
    cells.rgba = {255, 0, 0, 255, 0, 0, 255, 255};
    Figure fig(100, 60);
    fig.image(10, 10, 80, 40, cells);
    const RgbaImage img = fig.rasterise();
    EXPECT_EQ(pixel(img, 10, 10), (Rgb{255, 0, 0}));
    EXPECT_EQ(pixel(img, 49, 49), (Rgb{255, 0, 0}));
    EXPECT_EQ(pixel(img, 50, 10), (Rgb{0, 0, 255}));
    EXPECT_EQ(pixel(img, 89, 49), (Rgb{0, 0, 255}));
    EXPECT_EQ(pixel(img, 90, 30), kWhite);
    EXPECT_EQ(pixel(img, 30, 9), kWhite);
}

TEST(Figure, SavesPngSvgAndPdf) {
    const test::TempDir tmp("photongate_figure_test");
    const std::filesystem::path& dir = tmp.path();
    PlotSpec spec = two_series();
    spec.width = 300, spec.height = 200;
    const std::vector<FigureFormat> all{FigureFormat::kPng, FigureFormat::kSvg, FigureFormat::kPdf};
    const auto written = render_plot(spec).save_all(dir / "plot", all);
    ASSERT_EQ(written.size(), 3u);
    const std::string png = slurp(dir / "plot.png"), svg = slurp(dir / "plot.svg"),
                      pdf = slurp(dir / "plot.pdf");
    ASSERT_GT(png.size(), 24u);
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    // IHDR: big-endian width and height.
    auto be32 = [&](size_t at) {
        return (uint32_t(uint8_t(png[at])) << 24) | (uint32_t(uint8_t(png[at + 1])) << 16) |
               (uint32_t(uint8_t(png[at + 2])) << 8) | uint32_t(uint8_t(png[at + 3]));
    };
    EXPECT_EQ(be32(16), 300u);
    EXPECT_EQ(be32(20), 200u);
    EXPECT_NE(svg.find("<svg"), std::string::npos);
    EXPECT_NE(svg.find("width=\"300"), std::string::npos) << svg.substr(0, 300);
    EXPECT_NE(svg.find("</svg>"), std::string::npos);
    EXPECT_EQ(pdf.substr(0, 5), "%PDF-");
    EXPECT_NE(pdf.find("%%EOF"), std::string::npos);
    for (const auto& e : std::filesystem::directory_iterator(dir))
        EXPECT_NE(e.path().extension(), ".partial") << e.path();
    // An unwritable place is an error naming the file, and leaves nothing behind.
    try {
        render_plot(spec).save(dir / "no" / "such" / "plot.png", FigureFormat::kPng);
        FAIL() << "expected an InputError";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("plot.png"), std::string::npos) << e.what();
    }
}

TEST(Figure, ADrawingErrorIsRefusedNotWrittenIncomplete) {
    // Cairo's errors are sticky: after one, the context draws nothing more.
    Figure fig(60, 20);
    fig.text(2, 2, "\xff\xfe not UTF-8");
    fig.fill(0, 0, 60, 20, kBlack);
    EXPECT_THROW(fig.rasterise(), ExternalError);
    const test::TempDir tmp("photongate_bad_figure");
    const std::filesystem::path path = tmp / "bad.png";
    EXPECT_THROW(fig.save(path, FigureFormat::kPng), ExternalError);
    EXPECT_FALSE(std::filesystem::exists(path));
    EXPECT_FALSE(std::filesystem::exists(path.string() + ".partial"));
}

TEST(Figure, FormatListsAreParsedWithErrorsNamingTheItem) {
    using F = FigureFormat;
    EXPECT_EQ(parse_figure_formats("", "f", "k"), (std::vector<F>{F::kPng}));
    EXPECT_EQ(parse_figure_formats("svg", "f", "k"), (std::vector<F>{F::kPng, F::kSvg}));
    EXPECT_EQ(parse_figure_formats("pdf, svg", "f", "k"),
              (std::vector<F>{F::kPng, F::kPdf, F::kSvg}));
    EXPECT_EQ(parse_figure_formats("png,svg", "f", "k"), (std::vector<F>{F::kPng, F::kSvg}));
    EXPECT_EQ(figure_formats_text(parse_figure_formats("pdf,svg", "f", "k")), "pdf,svg");
    for (const char* bad : {"svgz", "svg,svg", "svg,", ",pdf", "SVG"}) {
        try {
            parse_figure_formats(bad, "pipeline.json", "compare.figures");
            ADD_FAILURE() << bad << " accepted";
        } catch (const ConfigError& e) {
            const std::string w = e.what();
            EXPECT_NE(w.find("pipeline.json"), std::string::npos) << w;
            EXPECT_NE(w.find("compare.figures"), std::string::npos) << w;
        }
    }
}

}  // namespace
}  // namespace photongate::products
