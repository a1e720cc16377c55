#include "products/error_plots.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "products/plot.h"
#include "sim/core/check.h"

namespace photongate::products {
namespace {

constexpr Rgb kNoData{160, 160, 160}, kBar{70, 110, 170};
constexpr double kTitleSize = 15, kSmallSize = 11;  // figure units

// Reversed ColorBrewer RdBu (11 classes): blue for negative, red for positive errors.
Rgb diverging(double t) {
    static constexpr Rgb kStops[] = {{5, 48, 97},     {33, 102, 172},  {67, 147, 195},
                                     {146, 197, 222}, {209, 229, 240}, {247, 247, 247},
                                     {253, 219, 199}, {244, 165, 130}, {214, 96, 77},
                                     {178, 24, 43},   {103, 0, 31}};
    t = std::clamp(t, 0.0, 1.0) * 10.0;
    const int i = std::min(int(t), 9);
    const double f = t - i;
    auto mix = [f](uint8_t a, uint8_t b) { return uint8_t(std::lround(a + f * (b - a))); };
    return {mix(kStops[i].r, kStops[i + 1].r), mix(kStops[i].g, kStops[i + 1].g),
            mix(kStops[i].b, kStops[i + 1].b)};
}

}  // namespace

double error_colour_limit_m(double p95_abs_m) {
    return std::isfinite(p95_abs_m) ? std::max(p95_abs_m, 1e-3) : 1e-3;
}

Figure render_error_map(std::span<const double> e, int width, int height, double limit_m,
                        const std::string& title) {
    PG_CHECK(width > 0 && height > 0);
    PG_CHECK_OP(e.size(), ==, size_t(width) * size_t(height));
    // The map at one pixel per cell, scaled as a sharp image to about 700 units on its longer side.
    RgbaImage cells;
    cells.width = width, cells.height = height;
    cells.rgba.resize(size_t(4) * e.size());
    for (size_t i = 0; i < e.size(); ++i) {
        const Rgb c = std::isfinite(e[i]) ? diverging(0.5 + 0.5 * e[i] / limit_m) : kNoData;
        cells.rgba[4 * i] = c.r, cells.rgba[4 * i + 1] = c.g, cells.rgba[4 * i + 2] = c.b,
                       cells.rgba[4 * i + 3] = 255;
    }
    const double s = 700.0 / std::max(width, height);
    const int mw = std::max(1, int(std::lround(width * s)));
    const int mh = std::max(1, int(std::lround(height * s)));
    const int left = 20, top = 50, bar_h = std::max(mh, 240);
    const int bar_x = left + mw + 30, bar_w = 24;
    Figure fig(bar_x + bar_w + 10 + 110, top + std::max(mh, bar_h) + 44);
    fig.text(left, 14, title, Align::kLeft, kBlack, kTitleSize, true);
    fig.image(left, top, mw, mh, cells);
    fig.rect(left - 1, top - 1, left + mw + 1, top + mh + 1, kBlack);
    // Colour bar: +limit at the top.
    RgbaImage bar;
    bar.width = 1, bar.height = bar_h;
    bar.rgba.resize(size_t(4) * size_t(bar_h));
    for (int y = 0; y < bar_h; ++y) {
        const Rgb c = diverging(1.0 - double(y) / (bar_h - 1));
        bar.rgba[4 * size_t(y)] = c.r, bar.rgba[4 * size_t(y) + 1] = c.g,
                     bar.rgba[4 * size_t(y) + 2] = c.b;
        bar.rgba[4 * size_t(y) + 3] = 255;
    }
    fig.image(bar_x, top, bar_w, bar_h, bar);
    fig.rect(bar_x - 1, top - 1, bar_x + bar_w + 1, top + bar_h + 1, kBlack);
    const Ticks bar_ticks = nice_ticks(-limit_m, limit_m, 4);
    const std::vector<std::string> bar_labels = tick_labels(bar_ticks);
    for (size_t i = 0; i < bar_ticks.values.size(); ++i) {
        const double t = bar_ticks.values[i];
        const double y = top + std::round((limit_m - t) / (2 * limit_m) * (bar_h - 1)) + 0.5;
        fig.line(bar_x + bar_w, y, bar_x + bar_w + 6, y, kBlack);
        fig.text(bar_x + bar_w + 10, y - 0.5 * fig.line_height(), with_minus_sign(bar_labels[i]));
    }
    fig.text(bar_x + bar_w / 2.0, top - 22, "m", Align::kCentre);
    fig.text(
        left, top + std::max(mh, bar_h) + 14,
        fmt::format("grey: no data    colour limits ±{:.3f} m (p95 |e|, at least 1 mm)", limit_m),
        Align::kLeft, kBlack, kSmallSize);
    return fig;
}

Figure render_error_histogram(std::span<const double> e, double limit_m, const std::string& title) {
    constexpr int kBins = 60, kW = 720, kH = 474;
    constexpr int x0 = 90, x1 = 650, y0 = 64, y1 = 394;  // plot area
    std::vector<int64_t> count(kBins, 0);
    int64_t outside = 0;
    for (double v : e) {
        if (!std::isfinite(v)) continue;
        if (v < -limit_m || v > limit_m) {
            ++outside;
            continue;
        }
        ++count[size_t(std::min(kBins - 1, int((v + limit_m) / (2 * limit_m) * kBins)))];
    }
    const int64_t max_count = std::max<int64_t>(1, *std::max_element(count.begin(), count.end()));
    Ticks yt = nice_ticks(0, double(max_count), 5);
    if (yt.step < 1) {  // counts are whole: ticks at every count rather than repeated labels
        yt.step = 1;
        yt.values.clear();
        for (int64_t k = 0; k <= max_count; ++k) yt.values.push_back(double(k));
    }
    const double ymax = std::max(double(max_count), yt.values.back());
    Figure fig(kW, kH);
    fig.text(20, 14, title, Align::kLeft, kBlack, kTitleSize, true);
    for (int b = 0; b < kBins; ++b) {
        const double bx0 = x0 + double(x1 - x0) * b / kBins,
                     bx1 = x0 + double(x1 - x0) * (b + 1) / kBins;
        const double by = y1 - std::round(double(count[size_t(b)]) / ymax * (y1 - y0));
        fig.fill(bx0 + 1, by, bx1, y1, kBar);
    }
    fig.line(x0 + 0.5, y0, x0 + 0.5, y1 + 1, kBlack);  // axes
    fig.line(x0, y1 + 0.5, x1 + 1, y1 + 0.5, kBlack);
    const Ticks xt = nice_ticks(-limit_m, limit_m, 6);
    const std::vector<std::string> x_labels = tick_labels(xt), y_labels = tick_labels(yt);
    const double text_h = fig.line_height();
    for (size_t i = 0; i < xt.values.size(); ++i) {
        const double x =
            x0 + std::round((xt.values[i] + limit_m) / (2 * limit_m) * (x1 - x0)) + 0.5;
        fig.line(x, y1 + 1, x, y1 + 6, kBlack);
        fig.text(x, y1 + 9, with_minus_sign(x_labels[i]), Align::kCentre);
    }
    for (size_t i = 0; i < yt.values.size(); ++i) {
        const double y = y1 - std::round(yt.values[i] / ymax * (y1 - y0)) + 0.5;
        fig.line(x0 - 6, y, x0, y, kBlack);
        fig.text(x0 - 10, y - 0.5 * text_h, y_labels[i], Align::kRight);
    }
    fig.text((x0 + x1) / 2.0, y1 + 32, "error, DEM − truth (m)", Align::kCentre);
    fig.text(x0 - 10, y0 - 24, "cells", Align::kRight);
    if (outside > 0)
        fig.text((x0 + x1) / 2.0, y1 + 54,
                 fmt::format("{} cells beyond ±{:.3f} m", outside, limit_m), Align::kCentre, kBlack,
                 kSmallSize);
    return fig;
}

}  // namespace photongate::products
