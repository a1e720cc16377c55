#include "products/error_plots.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

namespace photongate::products {
namespace {

struct Rgb {
    uint8_t r, g, b;
};
constexpr Rgb kWhite{255, 255, 255}, kBlack{0, 0, 0}, kNoData{160, 160, 160}, kBar{70, 110, 170};

struct Glyph {
    char c;
    std::array<const char*, 7> rows;
};
// 5×7 bitmap font: only the characters the labels use.
constexpr Glyph kFont[] = {
    {'0', {"01110", "10001", "10011", "10101", "11001", "10001", "01110"}},
    {'1', {"00100", "01100", "00100", "00100", "00100", "00100", "01110"}},
    {'2', {"01110", "10001", "00001", "00010", "00100", "01000", "11111"}},
    {'3', {"11111", "00010", "00100", "00010", "00001", "10001", "01110"}},
    {'4', {"00010", "00110", "01010", "10010", "11111", "00010", "00010"}},
    {'5', {"11111", "10000", "11110", "00001", "00001", "10001", "01110"}},
    {'6', {"00110", "01000", "10000", "11110", "10001", "10001", "01110"}},
    {'7', {"11111", "00001", "00010", "00100", "01000", "01000", "01000"}},
    {'8', {"01110", "10001", "10001", "01110", "10001", "10001", "01110"}},
    {'9', {"01110", "10001", "10001", "01111", "00001", "00010", "01100"}},
    {'.', {"00000", "00000", "00000", "00000", "00000", "01100", "01100"}},
    {',', {"00000", "00000", "00000", "00000", "01100", "00100", "01000"}},
    {'-', {"00000", "00000", "00000", "11111", "00000", "00000", "00000"}},
    {'+', {"00000", "00100", "00100", "11111", "00100", "00100", "00000"}},
    {'=', {"00000", "00000", "11111", "00000", "11111", "00000", "00000"}},
    {':', {"00000", "01100", "01100", "00000", "01100", "01100", "00000"}},
    {'|', {"00100", "00100", "00100", "00100", "00100", "00100", "00100"}},
    {'(', {"00010", "00100", "01000", "01000", "01000", "00100", "00010"}},
    {')', {"01000", "00100", "00010", "00010", "00010", "00100", "01000"}},
    {'D', {"11100", "10010", "10001", "10001", "10001", "10010", "11100"}},
    {'E', {"11111", "10000", "10000", "11110", "10000", "10000", "11111"}},
    {'M', {"10001", "11011", "10101", "10101", "10001", "10001", "10001"}},
    {'N', {"10001", "11001", "10101", "10011", "10001", "10001", "10001"}},
    {'a', {"00000", "00000", "01110", "00001", "01111", "10001", "01111"}},
    {'b', {"10000", "10000", "10110", "11001", "10001", "10001", "11110"}},
    {'c', {"00000", "00000", "01110", "10000", "10000", "10001", "01110"}},
    {'d', {"00001", "00001", "01101", "10011", "10001", "10001", "01111"}},
    {'e', {"00000", "00000", "01110", "10001", "11111", "10000", "01110"}},
    {'g', {"00000", "01111", "10001", "10001", "01111", "00001", "01110"}},
    {'h', {"10000", "10000", "10110", "11001", "10001", "10001", "10001"}},
    {'i', {"00100", "00000", "01100", "00100", "00100", "00100", "01110"}},
    {'l', {"01100", "00100", "00100", "00100", "00100", "00100", "01110"}},
    {'m', {"00000", "00000", "11010", "10101", "10101", "10001", "10001"}},
    {'n', {"00000", "00000", "10110", "11001", "10001", "10001", "10001"}},
    {'o', {"00000", "00000", "01110", "10001", "10001", "10001", "01110"}},
    {'p', {"00000", "00000", "11110", "10001", "11110", "10000", "10000"}},
    {'r', {"00000", "00000", "10110", "11001", "10000", "10000", "10000"}},
    {'s', {"00000", "00000", "01110", "10000", "01110", "00001", "11110"}},
    {'t', {"01000", "01000", "11100", "01000", "01000", "01001", "00110"}},
    {'u', {"00000", "00000", "10001", "10001", "10001", "10011", "01101"}},
    {'y', {"00000", "00000", "10001", "10001", "01111", "00001", "01110"}},
};
constexpr int kScale = 2;             // font pixels per glyph dot
constexpr int kAdvance = 6 * kScale;  // glyph width + 1 dot spacing
constexpr int kTextHeight = 7 * kScale;

class Canvas {
  public:
    Canvas(int w, int h) {
        img_.width = w;
        img_.height = h;
        img_.rgba.assign(size_t(4) * size_t(w) * size_t(h), 255);
    }
    void set(int x, int y, Rgb c) {
        if (x < 0 || y < 0 || x >= img_.width || y >= img_.height) return;
        uint8_t* p = &img_.rgba[4 * (size_t(y) * size_t(img_.width) + size_t(x))];
        p[0] = c.r, p[1] = c.g, p[2] = c.b, p[3] = 255;
    }
    void fill(int x0, int y0, int x1, int y1, Rgb c) {  // [x0, x1) × [y0, y1)
        for (int y = y0; y < y1; ++y)
            for (int x = x0; x < x1; ++x) set(x, y, c);
    }
    void rect(int x0, int y0, int x1, int y1, Rgb c) {
        fill(x0, y0, x1, y0 + 1, c), fill(x0, y1 - 1, x1, y1, c);
        fill(x0, y0, x0 + 1, y1, c), fill(x1 - 1, y0, x1, y1, c);
    }
    // Text with its top-left corner at (x, y); align: 0 left, 1 centre, 2 right of x.
    void text(int x, int y, const std::string& s, int align = 0, Rgb c = kBlack) {
        const int w = int(s.size()) * kAdvance - kScale;
        x -= align == 1 ? w / 2 : align == 2 ? w : 0;
        for (char ch : s) {
            for (const Glyph& g : kFont)
                if (g.c == ch)
                    for (int r = 0; r < 7; ++r)
                        for (int k = 0; k < 5; ++k)
                            if (g.rows[size_t(r)][k] == '1')
                                fill(x + k * kScale, y + r * kScale, x + (k + 1) * kScale,
                                     y + (r + 1) * kScale, c);
            x += kAdvance;
        }
    }
    RgbaImage take() { return std::move(img_); }

  private:
    RgbaImage img_;
};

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

// A 1-2-5 tick step giving about `n` intervals over `span`.
double nice_step(double span, int n) {
    const double raw = span / n;
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    const double r = raw / mag;
    return (r < 1.5 ? 1 : r < 3 ? 2 : r < 7 ? 5 : 10) * mag;
}

std::vector<double> ticks(double lo, double hi, int n, double* step_out) {
    const double step = nice_step(hi - lo, n);
    *step_out = step;
    std::vector<double> t;
    for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step)
        t.push_back(std::abs(v) < 1e-9 * step ? 0.0 : v);
    return t;
}

std::string tick_label(double v, double step) {
    const int decimals = std::max(0, int(-std::floor(std::log10(step) + 1e-9)));
    return fmt::format("{:.{}f}", v, decimals);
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
    Canvas cv(bar_x + bar_w + 10 + 9 * kAdvance + 10, top + bar_h + 60);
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
    double step = 0;
    for (double t : ticks(-limit_m, limit_m, 4, &step)) {
        const int y = top + int(std::lround((limit_m - t) / (2 * limit_m) * (bar_h - 1)));
        cv.fill(bar_x + bar_w, y, bar_x + bar_w + 6, y + 1, kBlack);
        cv.text(bar_x + bar_w + 10, y - kTextHeight / 2, tick_label(t, step));
    }
    cv.text(bar_x + bar_w / 2, top - 24, "(m)", 1);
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
    double ystep = 0;
    std::vector<double> yt = ticks(0, double(max_count), 5, &ystep);
    ystep = std::max(ystep, 1.0);
    const double ymax = std::max(double(max_count), yt.empty() ? 1.0 : yt.back());
    Canvas cv(kW, kH);
    cv.text(20, 12, title);
    for (int b = 0; b < kBins; ++b) {
        const int bx0 = x0 + (x1 - x0) * b / kBins, bx1 = x0 + (x1 - x0) * (b + 1) / kBins;
        const int by = y1 - int(std::lround(double(count[size_t(b)]) / ymax * (y1 - y0)));
        cv.fill(bx0 + 1, by, bx1, y1, kBar);
    }
    cv.fill(x0, y0, x0 + 1, y1 + 1, kBlack);  // axes
    cv.fill(x0, y1, x1 + 1, y1 + 1, kBlack);
    double xstep = 0;
    for (double t : ticks(-limit_m, limit_m, 6, &xstep)) {
        const int x = x0 + int(std::lround((t + limit_m) / (2 * limit_m) * (x1 - x0)));
        cv.fill(x, y1, x + 1, y1 + 6, kBlack);
        cv.text(x, y1 + 10, tick_label(t, xstep), 1);
    }
    for (double t : yt) {
        const int y = y1 - int(std::lround(t / ymax * (y1 - y0)));
        cv.fill(x0 - 6, y, x0, y + 1, kBlack);
        cv.text(x0 - 10, y - kTextHeight / 2, tick_label(t, 1.0), 2);
    }
    cv.text((x0 + x1) / 2, y1 + 34, "error DEM - truth (m)", 1);
    cv.text(x0 - 10, y0 - 22, "cells", 2);
    if (outside > 0)
        cv.text((x0 + x1) / 2, y1 + 56, fmt::format("{} cells beyond +-{:.3f} m", outside, limit_m),
                1);
    return cv.take();
}

}  // namespace photongate::products
