#include "products/plot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace photongate::products {
namespace {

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

TEST(ParetoFront, KeepsOnlyNonDominatedPointsSortedByX) {
    //                       0    1    2    3    4    5
    const std::vector<double> x{3.0, 1.0, 2.0, 4.0, 2.5, 5.0};
    const std::vector<double> y{1.0, 5.0, 2.0, 0.5, 3.0, 0.5};
    // 4 is dominated by 2; 5 by 3 (equal y, larger x).
    EXPECT_EQ(pareto_front(x, y), (std::vector<size_t>{1, 2, 0, 3}));
}

TEST(ParetoFront, TiesInOneCoordinateKeepTheBetterOther) {
    const std::vector<double> x{1.0, 1.0, 2.0, 0.5};
    const std::vector<double> y{3.0, 2.0, 2.0, 4.0};
    // Same x: the lower y (1) wins over 0; same y: the lower x (1) wins over 2.
    EXPECT_EQ(pareto_front(x, y), (std::vector<size_t>{3, 1}));
}

TEST(ParetoFront, ExactDuplicatesOnTheFrontAreAllKept) {
    const std::vector<double> x{2.0, 1.0, 2.0, 1.0, 3.0};
    const std::vector<double> y{1.0, 2.0, 1.0, 2.0, 1.0};
    EXPECT_EQ(pareto_front(x, y), (std::vector<size_t>{1, 3, 0, 2}));
}

TEST(ParetoFront, SingleEmptyAndNanInputs) {
    const std::vector<double> one{7.0};
    EXPECT_EQ(pareto_front(one, one), (std::vector<size_t>{0}));
    EXPECT_TRUE(pareto_front({}, {}).empty());
    const std::vector<double> x{kNan, 2.0, 1.0}, y{0.0, 1.0, kNan};
    EXPECT_EQ(pareto_front(x, y), (std::vector<size_t>{1}));
}

TEST(ParetoFront, OneDominatingPointLeavesOnlyItself) {
    const std::vector<double> x{1.0, 2.0, 3.0, 0.0}, y{1.0, 2.0, 3.0, 0.0};
    EXPECT_EQ(pareto_front(x, y), (std::vector<size_t>{3}));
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
    const RgbaImage img = render_plot(spec);
    EXPECT_EQ(img.width, 640);
    EXPECT_EQ(img.height, 400);
    EXPECT_EQ(img.rgba.size(), size_t(4) * 640 * 400);
    EXPECT_TRUE(all_pixels_opaque(img));
}

TEST(RenderPlot, MarkersHaveTheSeriesColourAtTheirDataPoint) {
    const PlotSpec spec = two_series();
    const RgbaImage img = render_plot(spec);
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
    const RgbaImage img = render_plot(spec);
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
    const RgbaImage img = render_plot(spec);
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
        const RgbaImage img = render_plot(spec);
        EXPECT_EQ(img.width, 820);
        EXPECT_EQ(img.height, 560);
        const PlotFrame f = plot_frame(spec);
        EXPECT_LT(f.x_lo, f.x_hi);
        EXPECT_LT(f.y_lo, f.y_hi);
    }
    PlotSpec tiny = two_series();
    tiny.width = 20, tiny.height = 10;
    EXPECT_EQ(render_plot(tiny).rgba.size(), size_t(4) * 20 * 10);
}

TEST(RenderPlot, OnePointIsCentredInAPaddedRange) {
    PlotSpec spec;
    PlotSeries s;
    s.x = {3}, s.y = {-2};
    spec.series = {s};
    const PlotFrame f = plot_frame(spec);
    EXPECT_NEAR(f.pixel_x(3), 0.5 * (f.x0 + f.x1) + 0.5, 1e-9);
    EXPECT_NEAR(f.pixel_y(-2), 0.5 * (f.y0 + f.y1) + 0.5, 1e-9);
    const RgbaImage img = render_plot(spec);
    EXPECT_EQ(marker_pixel(spec, img, 3, -2), palette_colour(0));
}

TEST(Canvas, TextCoversEveryPrintableCharacter) {
    for (int c = 33; c < 127; ++c) {
        Canvas cv(20, 20);
        cv.text(2, 2, std::string(1, char(c)));
        int dark = 0;
        for (int y = 0; y < 20; ++y)
            for (int x = 0; x < 20; ++x) dark += cv.at(x, y) == kBlack;
        EXPECT_GT(dark, 0) << "glyph for '" << char(c) << "' is empty";
    }
    EXPECT_EQ(text_width("abc"), 3 * kTextAdvance - kTextScale);
}

TEST(Canvas, VerticalTextIsTheHorizontalTextRotated) {
    const std::string s = "Ab%_";
    const int w = text_width(s);
    Canvas h(w, kTextHeight), v(kTextHeight, w);
    h.text(0, 0, s);
    v.text_vertical(0, w, s, Align::kLeft);  // starts at the bottom edge
    for (int y = 0; y < kTextHeight; ++y)
        for (int x = 0; x < w; ++x) ASSERT_EQ(h.at(x, y), v.at(y, w - 1 - x)) << x << "," << y;
}

TEST(Canvas, LinesAndDiscsCoverTheirPixels) {
    Canvas cv(40, 40);
    const Rgb red{200, 0, 0};
    cv.line(5.5, 5.5, 34.5, 34.5, red, 1.0);
    EXPECT_EQ(cv.at(20, 20), red);
    EXPECT_EQ(cv.at(20, 5), kWhite);
    cv.disc(10, 30, 4, red);
    EXPECT_EQ(cv.at(9, 29), red);
    cv.dashed_line(0, 2.5, 40, 2.5, red, 1.0, 4, 4);
    EXPECT_EQ(cv.at(1, 2), red);
    EXPECT_EQ(cv.at(6, 2), kWhite);  // in the first gap
    cv.circle(30, 10, 5, red, 1.0);
    EXPECT_EQ(cv.at(30, 10), kWhite);
    cv.line(kNan, 0, 1e300, -1e300, red, 2.0);  // ignored or clipped, never a crash
}

}  // namespace
}  // namespace photongate::products
