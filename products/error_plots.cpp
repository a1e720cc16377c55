#include "products/error_plots.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "products/plot.h"

namespace photongate::products {
namespace {

constexpr Rgb kNoData{160, 160, 160}, kBar{70, 110, 170};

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

RgbaImage render_error_map(std::span<const double> e, int width, int height, double limit_m,
                           const std::string& title) {
    const double s = 700.0 / std::max(width, height);
    const int mw = std::max(1, int(std::lround(width * s)));
    const int mh = std::max(1, int(std::lround(height * s)));
    const int left = 20, top = 50, bar_h = std::max(mh, 240);
    const int bar_x = left + mw + 30, bar_w = 24;
    Canvas cv(bar_x + bar_w + 10 + 9 * kTextAdvance + 10, top + bar_h + 60);
    cv.text(left, 16, title);
    for (int y = 0; y < mh; ++y) {
        const int row = std::min(height - 1, int(y / s));
        for (int x = 0; x < mw; ++x) {
            const double v =
                e[size_t(row) * size_t(width) + size_t(std::min(width - 1, int(x / s)))];
            cv.set(left + x, top + y,
                   std::isfinite(v) ? diverging(0.5 + 0.5 * v / limit_m) : kNoData);
        }
    }
    cv.rect(left - 1, top - 1, left + mw + 1, top + mh + 1, kBlack);
    // Colour bar: +limit at the top.
    for (int y = 0; y < bar_h; ++y)
        cv.fill(bar_x, top + y, bar_x + bar_w, top + y + 1,
                diverging(1.0 - double(y) / (bar_h - 1)));
    cv.rect(bar_x - 1, top - 1, bar_x + bar_w + 1, top + bar_h + 1, kBlack);
    const Ticks bar_ticks = nice_ticks(-limit_m, limit_m, 4);
    const std::vector<std::string> bar_labels = tick_labels(bar_ticks);
    for (size_t i = 0; i < bar_ticks.values.size(); ++i) {
        const double t = bar_ticks.values[i];
        const int y = top + int(std::lround((limit_m - t) / (2 * limit_m) * (bar_h - 1)));
        cv.fill(bar_x + bar_w, y, bar_x + bar_w + 6, y + 1, kBlack);
        cv.text(bar_x + bar_w + 10, y - kTextHeight / 2, bar_labels[i]);
    }
    cv.text(bar_x + bar_w / 2, top - 24, "(m)", Align::kCentre);
    cv.text(left, top + std::max(mh, bar_h) + 16,
            fmt::format("grey: no data   colour limits: +-{:.3f} m (p95 |e|, at least 0.001 m)",
                        limit_m));
    return cv.take();
}

RgbaImage render_error_histogram(std::span<const double> e, double limit_m,
                                 const std::string& title) {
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
    Canvas cv(kW, kH);
    cv.text(20, 12, title);
    for (int b = 0; b < kBins; ++b) {
        const int bx0 = x0 + (x1 - x0) * b / kBins, bx1 = x0 + (x1 - x0) * (b + 1) / kBins;
        const int by = y1 - int(std::lround(double(count[size_t(b)]) / ymax * (y1 - y0)));
        cv.fill(bx0 + 1, by, bx1, y1, kBar);
    }
    cv.fill(x0, y0, x0 + 1, y1 + 1, kBlack);  // axes
    cv.fill(x0, y1, x1 + 1, y1 + 1, kBlack);
    const Ticks xt = nice_ticks(-limit_m, limit_m, 6);
    const std::vector<std::string> x_labels = tick_labels(xt), y_labels = tick_labels(yt);
    for (size_t i = 0; i < xt.values.size(); ++i) {
        const int x = x0 + int(std::lround((xt.values[i] + limit_m) / (2 * limit_m) * (x1 - x0)));
        cv.fill(x, y1, x + 1, y1 + 6, kBlack);
        cv.text(x, y1 + 10, x_labels[i], Align::kCentre);
    }
    for (size_t i = 0; i < yt.values.size(); ++i) {
        const int y = y1 - int(std::lround(yt.values[i] / ymax * (y1 - y0)));
        cv.fill(x0 - 6, y, x0, y + 1, kBlack);
        cv.text(x0 - 10, y - kTextHeight / 2, y_labels[i], Align::kRight);
    }
    cv.text((x0 + x1) / 2, y1 + 34, "error DEM - truth (m)", Align::kCentre);
    cv.text(x0 - 10, y0 - 22, "cells", Align::kRight);
    if (outside > 0)
        cv.text((x0 + x1) / 2, y1 + 56, fmt::format("{} cells beyond +-{:.3f} m", outside, limit_m),
                Align::kCentre);
    return cv.take();
}

}  // namespace photongate::products
