#include "products/plot.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

#include "sim/core/check.h"

namespace photongate::products {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// 5×7 bitmap font for printable ASCII, indexed by (c − 32); '1' marks a dot. Lower-case letters
// sit on rows 2–6 (ascenders from row 0); the descender letters g, j, p, q, y are lifted to end
// on row 6.
constexpr std::array<std::array<const char*, 7>, 95> kFont = {{
    {"00000", "00000", "00000", "00000", "00000", "00000", "00000"},  // space
    {"00100", "00100", "00100", "00100", "00100", "00000", "00100"},  // !
    {"01010", "01010", "01010", "00000", "00000", "00000", "00000"},  // "
    {"01010", "01010", "11111", "01010", "11111", "01010", "01010"},  // #
    {"00100", "01111", "10100", "01110", "00101", "11110", "00100"},  // $
    {"11000", "11001", "00010", "00100", "01000", "10011", "00011"},  // %
    {"01100", "10010", "10100", "01000", "10101", "10010", "01101"},  // &
    {"00100", "00100", "00100", "00000", "00000", "00000", "00000"},  // '
    {"00010", "00100", "01000", "01000", "01000", "00100", "00010"},  // (
    {"01000", "00100", "00010", "00010", "00010", "00100", "01000"},  // )
    {"00000", "00100", "10101", "01110", "10101", "00100", "00000"},  // *
    {"00000", "00100", "00100", "11111", "00100", "00100", "00000"},  // +
    {"00000", "00000", "00000", "00000", "01100", "00100", "01000"},  // ,
    {"00000", "00000", "00000", "11111", "00000", "00000", "00000"},  // -
    {"00000", "00000", "00000", "00000", "00000", "01100", "01100"},  // .
    {"00000", "00001", "00010", "00100", "01000", "10000", "00000"},  // /
    {"01110", "10001", "10011", "10101", "11001", "10001", "01110"},  // 0
    {"00100", "01100", "00100", "00100", "00100", "00100", "01110"},  // 1
    {"01110", "10001", "00001", "00010", "00100", "01000", "11111"},  // 2
    {"11111", "00010", "00100", "00010", "00001", "10001", "01110"},  // 3
    {"00010", "00110", "01010", "10010", "11111", "00010", "00010"},  // 4
    {"11111", "10000", "11110", "00001", "00001", "10001", "01110"},  // 5
    {"00110", "01000", "10000", "11110", "10001", "10001", "01110"},  // 6
    {"11111", "00001", "00010", "00100", "01000", "01000", "01000"},  // 7
    {"01110", "10001", "10001", "01110", "10001", "10001", "01110"},  // 8
    {"01110", "10001", "10001", "01111", "00001", "00010", "01100"},  // 9
    {"00000", "01100", "01100", "00000", "01100", "01100", "00000"},  // :
    {"00000", "01100", "01100", "00000", "01100", "00100", "01000"},  // ;
    {"00010", "00100", "01000", "10000", "01000", "00100", "00010"},  // <
    {"00000", "00000", "11111", "00000", "11111", "00000", "00000"},  // =
    {"01000", "00100", "00010", "00001", "00010", "00100", "01000"},  // >
    {"01110", "10001", "00001", "00010", "00100", "00000", "00100"},  // ?
    {"01110", "10001", "10111", "10101", "10111", "10000", "01110"},  // @
    {"01110", "10001", "10001", "11111", "10001", "10001", "10001"},  // A
    {"11110", "10001", "10001", "11110", "10001", "10001", "11110"},  // B
    {"01110", "10001", "10000", "10000", "10000", "10001", "01110"},  // C
    {"11100", "10010", "10001", "10001", "10001", "10010", "11100"},  // D
    {"11111", "10000", "10000", "11110", "10000", "10000", "11111"},  // E
    {"11111", "10000", "10000", "11110", "10000", "10000", "10000"},  // F
    {"01110", "10001", "10000", "10111", "10001", "10001", "01111"},  // G
    {"10001", "10001", "10001", "11111", "10001", "10001", "10001"},  // H
    {"01110", "00100", "00100", "00100", "00100", "00100", "01110"},  // I
    {"00111", "00010", "00010", "00010", "00010", "10010", "01100"},  // J
    {"10001", "10010", "10100", "11000", "10100", "10010", "10001"},  // K
    {"10000", "10000", "10000", "10000", "10000", "10000", "11111"},  // L
    {"10001", "11011", "10101", "10101", "10001", "10001", "10001"},  // M
    {"10001", "11001", "10101", "10011", "10001", "10001", "10001"},  // N
    {"01110", "10001", "10001", "10001", "10001", "10001", "01110"},  // O
    {"11110", "10001", "10001", "11110", "10000", "10000", "10000"},  // P
    {"01110", "10001", "10001", "10001", "10101", "10010", "01101"},  // Q
    {"11110", "10001", "10001", "11110", "10100", "10010", "10001"},  // R
    {"01111", "10000", "10000", "01110", "00001", "00001", "11110"},  // S
    {"11111", "00100", "00100", "00100", "00100", "00100", "00100"},  // T
    {"10001", "10001", "10001", "10001", "10001", "10001", "01110"},  // U
    {"10001", "10001", "10001", "10001", "10001", "01010", "00100"},  // V
    {"10001", "10001", "10001", "10101", "10101", "10101", "01010"},  // W
    {"10001", "10001", "01010", "00100", "01010", "10001", "10001"},  // X
    {"10001", "10001", "10001", "01010", "00100", "00100", "00100"},  // Y
    {"11111", "00001", "00010", "00100", "01000", "10000", "11111"},  // Z
    {"01110", "01000", "01000", "01000", "01000", "01000", "01110"},  // [
    {"00000", "10000", "01000", "00100", "00010", "00001", "00000"},  // backslash
    {"01110", "00010", "00010", "00010", "00010", "00010", "01110"},  // ]
    {"00100", "01010", "10001", "00000", "00000", "00000", "00000"},  // ^
    {"00000", "00000", "00000", "00000", "00000", "00000", "11111"},  // _
    {"01000", "00100", "00010", "00000", "00000", "00000", "00000"},  // `
    {"00000", "00000", "01110", "00001", "01111", "10001", "01111"},  // a
    {"10000", "10000", "10110", "11001", "10001", "10001", "11110"},  // b
    {"00000", "00000", "01110", "10000", "10000", "10001", "01110"},  // c
    {"00001", "00001", "01101", "10011", "10001", "10001", "01111"},  // d
    {"00000", "00000", "01110", "10001", "11111", "10000", "01110"},  // e
    {"00110", "01001", "01000", "11100", "01000", "01000", "01000"},  // f
    {"00000", "00000", "01111", "10001", "01111", "00001", "01110"},  // g
    {"10000", "10000", "10110", "11001", "10001", "10001", "10001"},  // h
    {"00100", "00000", "01100", "00100", "00100", "00100", "01110"},  // i
    {"00010", "00000", "00110", "00010", "00010", "10010", "01100"},  // j
    {"10000", "10000", "10010", "10100", "11000", "10100", "10010"},  // k
    {"01100", "00100", "00100", "00100", "00100", "00100", "01110"},  // l
    {"00000", "00000", "11010", "10101", "10101", "10001", "10001"},  // m
    {"00000", "00000", "10110", "11001", "10001", "10001", "10001"},  // n
    {"00000", "00000", "01110", "10001", "10001", "10001", "01110"},  // o
    {"00000", "00000", "11110", "10001", "11110", "10000", "10000"},  // p
    {"00000", "00000", "01111", "10001", "01111", "00001", "00001"},  // q
    {"00000", "00000", "10110", "11001", "10000", "10000", "10000"},  // r
    {"00000", "00000", "01110", "10000", "01110", "00001", "11110"},  // s
    {"01000", "01000", "11100", "01000", "01000", "01001", "00110"},  // t
    {"00000", "00000", "10001", "10001", "10001", "10011", "01101"},  // u
    {"00000", "00000", "10001", "10001", "10001", "01010", "00100"},  // v
    {"00000", "00000", "10001", "10001", "10101", "10101", "01010"},  // w
    {"00000", "00000", "10001", "01010", "00100", "01010", "10001"},  // x
    {"00000", "00000", "10001", "10001", "01111", "00001", "01110"},  // y
    {"00000", "00000", "11111", "00010", "00100", "01000", "11111"},  // z
    {"00010", "00100", "00100", "01000", "00100", "00100", "00010"},  // {
    {"00100", "00100", "00100", "00100", "00100", "00100", "00100"},  // |
    {"01000", "00100", "00100", "00010", "00100", "00100", "01000"},  // }
    {"00000", "00000", "01000", "10101", "00010", "00000", "00000"},  // ~
}};

const std::array<const char*, 7>& glyph(char ch) {
    const int i = static_cast<unsigned char>(ch) - 32;
    return kFont[size_t(i >= 0 && i < int(kFont.size()) ? i : '?' - 32)];
}

// Matplotlib's "tab10" qualitative palette.
constexpr Rgb kPalette[] = {{31, 119, 180},  {255, 127, 14}, {44, 160, 44},   {214, 39, 40},
                            {148, 103, 189}, {140, 86, 75},  {227, 119, 194}, {127, 127, 127},
                            {188, 189, 34},  {23, 190, 207}};
constexpr int kPaletteSize = int(std::size(kPalette));
constexpr Rgb kGrid{222, 222, 222}, kMinorGrid{240, 240, 240}, kLegendBorder{170, 170, 170},
    kPointLabel{60, 60, 60};

// Liang–Barsky: clips the segment to [x0, x1] × [y0, y1]; false if nothing is left.
bool clip_segment(double& ax, double& ay, double& bx, double& by, double x0, double y0, double x1,
                  double y1) {
    double t0 = 0, t1 = 1;
    const double dx = bx - ax, dy = by - ay;
    const double p[4] = {-dx, dx, -dy, dy}, q[4] = {ax - x0, x1 - ax, ay - y0, y1 - ay};
    for (int i = 0; i < 4; ++i) {
        if (p[i] == 0) {
            if (q[i] < 0) return false;
            continue;
        }
        const double t = q[i] / p[i];
        if (p[i] < 0)
            t0 = std::max(t0, t);
        else
            t1 = std::min(t1, t);
        if (t0 > t1) return false;
    }
    const double sx = ax, sy = ay;
    ax = sx + t0 * dx, ay = sy + t0 * dy;
    bx = sx + t1 * dx, by = sy + t1 * dy;
    return true;
}

// Mantissa/exponent text with the exponent made compact: "2.50e-07" → "2.5e-7".
std::string compact_exponential(double v, int mantissa_digits) {
    std::string s = fmt::format("{:.{}e}", v, std::clamp(mantissa_digits, 0, 16));
    const size_t e = s.find('e');
    std::string mant = s.substr(0, e);
    if (mant.find('.') != std::string::npos) {
        while (mant.back() == '0') mant.pop_back();
        if (mant.back() == '.') mant.pop_back();
    }
    const int exponent = std::stoi(s.substr(e + 1));
    return fmt::format("{}e{}", mant, exponent);
}

}  // namespace

Rgb palette_colour(int index) {
    return kPalette[size_t(((index % kPaletteSize) + kPaletteSize) % kPaletteSize)];
}

int text_width(std::string_view s, int scale) {
    return s.empty() ? 0 : int(s.size()) * 6 * scale - scale;
}

Canvas::Canvas(int width, int height, Rgb background) {
    PG_CHECK_OP(width, >, 0);
    PG_CHECK_OP(height, >, 0);
    PG_CHECK_OP(int64_t(width) * height, <=, int64_t(1) << 28);
    img_.width = width;
    img_.height = height;
    img_.rgba.resize(size_t(4) * size_t(width) * size_t(height));
    for (size_t i = 0; i < img_.rgba.size(); i += 4) {
        img_.rgba[i] = background.r, img_.rgba[i + 1] = background.g;
        img_.rgba[i + 2] = background.b, img_.rgba[i + 3] = 255;
    }
    reset_clip();
}

Rgb Canvas::at(int x, int y) const {
    if (x < 0 || y < 0 || x >= img_.width || y >= img_.height) return kBlack;
    const uint8_t* p = &img_.rgba[4 * (size_t(y) * size_t(img_.width) + size_t(x))];
    return {p[0], p[1], p[2]};
}

void Canvas::set_clip(int x0, int y0, int x1, int y1) {
    clip_x0_ = std::clamp(x0, 0, img_.width), clip_x1_ = std::clamp(x1, 0, img_.width);
    clip_y0_ = std::clamp(y0, 0, img_.height), clip_y1_ = std::clamp(y1, 0, img_.height);
}

void Canvas::reset_clip() {
    set_clip(0, 0, img_.width, img_.height);
}

void Canvas::set(int x, int y, Rgb c) {
    if (!inside(x, y)) return;
    uint8_t* p = &img_.rgba[4 * (size_t(y) * size_t(img_.width) + size_t(x))];
    p[0] = c.r, p[1] = c.g, p[2] = c.b, p[3] = 255;
}

void Canvas::blend(int x, int y, Rgb c, double alpha) {
    if (!inside(x, y) || !(alpha > 0)) return;
    if (alpha >= 1) return set(x, y, c);
    uint8_t* p = &img_.rgba[4 * (size_t(y) * size_t(img_.width) + size_t(x))];
    auto mix = [alpha](uint8_t dst, uint8_t src) {
        return uint8_t(std::lround(dst + alpha * (double(src) - dst)));
    };
    p[0] = mix(p[0], c.r), p[1] = mix(p[1], c.g), p[2] = mix(p[2], c.b);
}

void Canvas::fill(int x0, int y0, int x1, int y1, Rgb c) {
    x0 = std::max(x0, clip_x0_), x1 = std::min(x1, clip_x1_);
    y0 = std::max(y0, clip_y0_), y1 = std::min(y1, clip_y1_);
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) set(x, y, c);
}

void Canvas::rect(int x0, int y0, int x1, int y1, Rgb c) {
    fill(x0, y0, x1, y0 + 1, c), fill(x0, y1 - 1, x1, y1, c);
    fill(x0, y0, x0 + 1, y1, c), fill(x1 - 1, y0, x1, y1, c);
}

// Coverage of each pixel centre by a round-capped stroke: half-width + 0.5 − distance to the
// segment, clamped to [0, 1] (a one-pixel box filter across the edge).
void Canvas::line(double ax, double ay, double bx, double by, Rgb c, double width) {
    if (!std::isfinite(ax) || !std::isfinite(ay) || !std::isfinite(bx) || !std::isfinite(by))
        return;
    const double r = 0.5 * std::max(width, 0.0);
    const double pad = r + 1.0;
    if (!clip_segment(ax, ay, bx, by, clip_x0_ - pad, clip_y0_ - pad, clip_x1_ + pad,
                      clip_y1_ + pad))
        return;
    const int px0 = std::max(clip_x0_, int(std::floor(std::min(ax, bx) - pad)));
    const int px1 = std::min(clip_x1_ - 1, int(std::ceil(std::max(ax, bx) + pad)));
    const int py0 = std::max(clip_y0_, int(std::floor(std::min(ay, by) - pad)));
    const int py1 = std::min(clip_y1_ - 1, int(std::ceil(std::max(ay, by) + pad)));
    const double dx = bx - ax, dy = by - ay, len2 = dx * dx + dy * dy;
    for (int y = py0; y <= py1; ++y)
        for (int x = px0; x <= px1; ++x) {
            const double qx = x + 0.5 - ax, qy = y + 0.5 - ay;
            const double t = len2 > 0 ? std::clamp((qx * dx + qy * dy) / len2, 0.0, 1.0) : 0.0;
            const double d = std::hypot(qx - t * dx, qy - t * dy);
            blend(x, y, c, std::clamp(r + 0.5 - d, 0.0, 1.0));
        }
}

void Canvas::dashed_line(double ax, double ay, double bx, double by, Rgb c, double width,
                         double dash, double gap) {
    if (!(dash > 0) || !(gap >= 0)) return line(ax, ay, bx, by, c, width);
    if (!std::isfinite(ax) || !std::isfinite(ay) || !std::isfinite(bx) || !std::isfinite(by))
        return;
    const double pad = 0.5 * width + 1.0;
    if (!clip_segment(ax, ay, bx, by, clip_x0_ - pad, clip_y0_ - pad, clip_x1_ + pad,
                      clip_y1_ + pad))
        return;
    const double len = std::hypot(bx - ax, by - ay);
    if (len == 0) return;
    const double ux = (bx - ax) / len, uy = (by - ay) / len;
    // Short dashes with the caps inside them: the stroke's round caps add width/2 at each end.
    const double cap = std::min(0.5 * width, 0.5 * dash);
    for (double s = 0; s < len; s += dash + gap) {
        const double s0 = s + cap, s1 = std::min(s + dash, len) - cap;
        if (s1 >= s0) line(ax + s0 * ux, ay + s0 * uy, ax + s1 * ux, ay + s1 * uy, c, width);
    }
}

void Canvas::disc(double cx, double cy, double radius, Rgb c) {
    if (!std::isfinite(cx) || !std::isfinite(cy) || !(radius > 0)) return;
    const int x0 = std::max(clip_x0_, int(std::floor(cx - radius - 1)));
    const int x1 = std::min(clip_x1_ - 1, int(std::ceil(cx + radius + 1)));
    const int y0 = std::max(clip_y0_, int(std::floor(cy - radius - 1)));
    const int y1 = std::min(clip_y1_ - 1, int(std::ceil(cy + radius + 1)));
    for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
            const double d = std::hypot(x + 0.5 - cx, y + 0.5 - cy);
            blend(x, y, c, std::clamp(radius + 0.5 - d, 0.0, 1.0));
        }
}

void Canvas::circle(double cx, double cy, double radius, Rgb c, double width) {
    if (!std::isfinite(cx) || !std::isfinite(cy) || !(radius > 0)) return;
    const double r = 0.5 * std::max(width, 0.0);
    const int x0 = std::max(clip_x0_, int(std::floor(cx - radius - r - 1)));
    const int x1 = std::min(clip_x1_ - 1, int(std::ceil(cx + radius + r + 1)));
    const int y0 = std::max(clip_y0_, int(std::floor(cy - radius - r - 1)));
    const int y1 = std::min(clip_y1_ - 1, int(std::ceil(cy + radius + r + 1)));
    for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
            const double d = std::hypot(x + 0.5 - cx, y + 0.5 - cy);
            blend(x, y, c, std::clamp(r + 0.5 - std::abs(d - radius), 0.0, 1.0));
        }
}

void Canvas::text(int x, int y, std::string_view s, Align align, Rgb c, int scale) {
    const int w = text_width(s, scale);
    x -= align == Align::kCentre ? w / 2 : align == Align::kRight ? w : 0;
    for (char ch : s) {
        const auto& g = glyph(ch);
        for (int r = 0; r < 7; ++r)
            for (int k = 0; k < 5; ++k)
                if (g[size_t(r)][k] == '1')
                    fill(x + k * scale, y + r * scale, x + (k + 1) * scale, y + (r + 1) * scale, c);
        x += 6 * scale;
    }
}

// Rotating by 90° anticlockwise sends a glyph's column (along the text) to −y and its row (down
// the glyph) to +x, so the tops of the letters face left.
void Canvas::text_vertical(int x, int y, std::string_view s, Align align, Rgb c, int scale) {
    const int w = text_width(s, scale);
    int base = y + (align == Align::kCentre ? w / 2 : align == Align::kRight ? w : 0);
    for (char ch : s) {
        const auto& g = glyph(ch);
        for (int r = 0; r < 7; ++r)
            for (int k = 0; k < 5; ++k)
                if (g[size_t(r)][k] == '1')
                    fill(x + r * scale, base - (k + 1) * scale, x + (r + 1) * scale,
                         base - k * scale, c);
        base -= 6 * scale;
    }
}

Ticks nice_ticks(double lo, double hi, int n) {
    Ticks t;
    const double span = hi - lo;
    if (!std::isfinite(span) || !(span > 0) || n < 1) {
        if (std::isfinite(lo)) t.values.push_back(lo);
        t.step = std::isfinite(lo) && lo != 0 ? std::abs(lo) : 1.0;
        return t;
    }
    const double raw = span / n;
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    const double r = raw / mag;
    t.step = (r < 1.5 ? 1 : r < 3 ? 2 : r < 7 ? 5 : 10) * mag;
    // Integer multiples (not repeated addition), so the loop ends and the values are exact
    // multiples even when |lo| ≫ step.
    const double k0 = std::ceil(lo / t.step - 1e-9), k1 = std::floor(hi / t.step + 1e-9);
    for (double k = k0; k <= k1 && t.values.size() < 1000; ++k)
        t.values.push_back(k == 0 ? 0.0 : k * t.step);
    return t;
}

std::vector<std::string> tick_labels(const Ticks& ticks) {
    double max_abs = 0;
    for (double v : ticks.values) max_abs = std::max(max_abs, std::abs(v));
    const int step_exp = int(std::floor(std::log10(ticks.step) + 1e-9));
    const bool fixed = max_abs == 0 || (max_abs >= 1e-4 && max_abs < 1e6);
    std::vector<std::string> out;
    for (double v : ticks.values) {
        if (fixed) {
            out.push_back(fmt::format("{:.{}f}", v == 0 ? 0.0 : v, std::max(0, -step_exp)));
        } else if (std::abs(v) < 1e-9 * ticks.step) {
            out.push_back("0");
        } else {
            const int e = int(std::floor(std::log10(std::abs(v))));
            out.push_back(compact_exponential(v, e - step_exp));
        }
    }
    return out;
}

double PlotFrame::pixel_x(double x) const {
    if (!std::isfinite(x) || (log_x && !(x > 0))) return kNan;
    const double f =
        log_x ? (std::log10(x) - std::log10(x_lo)) / (std::log10(x_hi) - std::log10(x_lo))
              : (x - x_lo) / (x_hi - x_lo);
    return x0 + 0.5 + f * (x1 - x0);
}

double PlotFrame::pixel_y(double y) const {
    if (!std::isfinite(y) || (log_y && !(y > 0))) return kNan;
    const double f =
        log_y ? (std::log10(y) - std::log10(y_lo)) / (std::log10(y_hi) - std::log10(y_lo))
              : (y - y_lo) / (y_hi - y_lo);
    return y1 + 0.5 - f * (y1 - y0);
}

namespace {

// One axis: its shown range, major ticks with labels, and (log axes) minor grid values.
struct Axis {
    double lo = 0, hi = 1;
    std::vector<double> major, minor;
    std::vector<std::string> labels;
};

bool shown(double v, bool log) {
    return std::isfinite(v) && (!log || v > 0);
}

bool point_shown(const PlotSpec& spec, const PlotSeries& s, size_t i) {
    return shown(s.x[i], spec.log_x) && shown(s.y[i], spec.log_y);
}

// Data range of one coordinate over the shown points, padded when degenerate, plus a 5 % margin.
// Linear values are limited to ±1e300 and log values to 1e±300 so spans stay finite.
Axis axis_range(const PlotSpec& spec, bool is_x) {
    const bool log = is_x ? spec.log_x : spec.log_y;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const PlotSeries& s : spec.series)
        for (size_t i = 0; i < s.x.size(); ++i)
            if (point_shown(spec, s, i)) {
                double v = is_x ? s.x[i] : s.y[i];
                v = log ? std::clamp(std::log10(v), -300.0, 300.0) : std::clamp(v, -1e300, 1e300);
                lo = std::min(lo, v), hi = std::max(hi, v);
            }
    if (lo > hi) lo = 0, hi = 1;  // no points: [0, 1], or [1, 10] on a log axis
    if (hi - lo <= 1e-12 * std::max(std::abs(lo), std::abs(hi))) {
        const double c = 0.5 * (lo + hi);
        const double pad = log ? 0.5 : c == 0 ? 1.0 : 0.1 * std::abs(c);
        lo = c - pad, hi = c + pad;
    }
    const double margin = 0.05 * (hi - lo);
    Axis a;
    a.lo = lo - margin, a.hi = hi + margin;
    if (log) a.lo = std::pow(10.0, a.lo), a.hi = std::pow(10.0, a.hi);
    return a;
}

void linear_ticks(Axis& a, int n) {
    const Ticks t = nice_ticks(a.lo, a.hi, n);
    a.major = t.values;
    a.labels = tick_labels(t);
}

// Decades when the axis spans a few of them (every k-th decade if many, with minor grid lines at
// 2…9 × 10^d), 1-2-5 multiples when it spans less, and linear ticks when even those are too few.
void log_ticks(Axis& a) {
    const double l0 = std::log10(a.lo), l1 = std::log10(a.hi);
    const int d0 = int(std::ceil(l0 - 1e-9)), d1 = int(std::floor(l1 + 1e-9));
    const bool exponential = a.lo < 1e-4 || a.hi >= 1e6;
    auto label = [exponential](double v, int d) {
        return exponential ? compact_exponential(v, 0) : fmt::format("{:.{}f}", v, std::max(0, -d));
    };
    if (d1 - d0 >= 2) {
        const int stride = std::max(1, (d1 - d0 + 8) / 8);
        for (int d = d0; d <= d1; d += stride) {
            a.major.push_back(std::pow(10.0, d));
            a.labels.push_back(label(a.major.back(), d));
        }
        if (stride == 1)
            for (int d = d0 - 1; d <= d1; ++d)
                for (int m = 2; m <= 9; ++m) {
                    const double v = m * std::pow(10.0, d);
                    if (v >= a.lo && v <= a.hi) a.minor.push_back(v);
                }
        return;
    }
    for (int d = int(std::floor(l0)); d <= int(std::ceil(l1)); ++d)
        for (int m : {1, 2, 5}) {
            const double v = m * std::pow(10.0, d);
            if (v >= a.lo * (1 - 1e-12) && v <= a.hi * (1 + 1e-12)) {
                a.major.push_back(v);
                a.labels.push_back(label(v, d));
            }
        }
    if (a.major.size() < 3) {
        a.major.clear(), a.labels.clear();
        linear_ticks(a, 4);
    }
}

// Layout shared by plot_frame and render_plot.
struct Layout {
    PlotFrame frame;
    Axis x, y;
};

constexpr int kTickLength = 5;
constexpr double kMarkerRadius = 3.5, kLineWidth = 2.0;  // pixels

Layout layout(const PlotSpec& spec) {
    for (const PlotSeries& s : spec.series) PG_CHECK_OP(s.x.size(), ==, s.y.size());
    Layout L;
    L.x = axis_range(spec, true);
    L.y = axis_range(spec, false);
    if (spec.log_x)
        log_ticks(L.x);
    else
        linear_ticks(L.x, 6);
    if (spec.log_y)
        log_ticks(L.y);
    else
        linear_ticks(L.y, 6);
    int y_label_w = 0;
    for (const std::string& s : L.y.labels) y_label_w = std::max(y_label_w, text_width(s));
    const int last_x_label_w = L.x.labels.empty() ? 0 : text_width(L.x.labels.back());
    PlotFrame& f = L.frame;
    f.log_x = spec.log_x, f.log_y = spec.log_y;
    f.x_lo = L.x.lo, f.x_hi = L.x.hi, f.y_lo = L.y.lo, f.y_hi = L.y.hi;
    f.x0 = 12 + (spec.y_label.empty() ? 0 : kTextHeight + 12) + y_label_w + kTickLength + 6;
    f.x1 = spec.width - std::max(20, last_x_label_w / 2 + 8);
    f.y0 = spec.title.empty() ? 16 : 16 + kTextHeight + 16;
    f.y1 = spec.height -
           (kTickLength + 6 + kTextHeight + 12 + (spec.x_label.empty() ? 0 : kTextHeight + 10));
    f.x1 = std::max(f.x1, f.x0 + 2), f.y1 = std::max(f.y1, f.y0 + 2);
    return L;
}

std::vector<Rgb> series_colours(const PlotSpec& spec) {
    std::array<bool, kPaletteSize> used{};
    for (const PlotSeries& s : spec.series)
        if (s.colour >= 0) used[size_t(s.colour % kPaletteSize)] = true;
    std::vector<Rgb> out;
    int next = 0;
    for (const PlotSeries& s : spec.series) {
        if (s.colour >= 0) {
            out.push_back(palette_colour(s.colour));
            continue;
        }
        // The next palette entry no series claims explicitly (cycling once all are claimed).
        int tries = 0;
        while (used[size_t(next % kPaletteSize)] && tries++ < kPaletteSize) ++next;
        out.push_back(palette_colour(next++));
    }
    return out;
}

void draw_grid_and_axes(Canvas& cv, const Layout& L) {
    const PlotFrame& f = L.frame;
    cv.set_clip(f.x0, f.y0, f.x1 + 1, f.y1 + 1);
    auto vline = [&](double v, Rgb c) {
        const double x = std::floor(f.pixel_x(v)) + 0.5;
        cv.dashed_line(x, f.y0, x, f.y1 + 1, c, 1.0, 4, 3);
    };
    auto hline = [&](double v, Rgb c) {
        const double y = std::floor(f.pixel_y(v)) + 0.5;
        cv.dashed_line(f.x0, y, f.x1 + 1, y, c, 1.0, 4, 3);
    };
    for (double v : L.x.minor) vline(v, kMinorGrid);
    for (double v : L.y.minor) hline(v, kMinorGrid);
    for (double v : L.x.major) vline(v, kGrid);
    for (double v : L.y.major) hline(v, kGrid);
    cv.reset_clip();
    cv.rect(f.x0, f.y0, f.x1 + 1, f.y1 + 1, kBlack);
    for (size_t i = 0; i < L.x.major.size(); ++i) {
        const int x = int(std::floor(f.pixel_x(L.x.major[i])));
        cv.fill(x, f.y1 + 1, x + 1, f.y1 + 1 + kTickLength, kBlack);
        cv.text(x, f.y1 + kTickLength + 6, L.x.labels[i], Align::kCentre);
    }
    for (size_t i = 0; i < L.y.major.size(); ++i) {
        const int y = int(std::floor(f.pixel_y(L.y.major[i])));
        cv.fill(f.x0 - kTickLength, y, f.x0, y + 1, kBlack);
        cv.text(f.x0 - kTickLength - 4, y - kTextHeight / 2, L.y.labels[i], Align::kRight);
    }
}

struct Box {
    int x0, y0, x1, y1;
    bool contains(double x, double y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
};

// The legend box in the plot corner that covers the fewest markers and line midpoints.
Box legend_box(const PlotSpec& spec, const PlotFrame& f, int w, int h) {
    constexpr int kInset = 10;
    const Box corners[] = {{f.x1 - kInset - w, f.y0 + kInset, f.x1 - kInset, f.y0 + kInset + h},
                           {f.x0 + kInset, f.y0 + kInset, f.x0 + kInset + w, f.y0 + kInset + h},
                           {f.x1 - kInset - w, f.y1 - kInset - h, f.x1 - kInset, f.y1 - kInset},
                           {f.x0 + kInset, f.y1 - kInset - h, f.x0 + kInset + w, f.y1 - kInset}};
    size_t best = 0, best_hits = std::numeric_limits<size_t>::max();
    for (size_t c = 0; c < std::size(corners); ++c) {
        size_t hits = 0;
        for (const PlotSeries& s : spec.series) {
            double px = kNan, py = kNan;
            for (size_t i = 0; i < s.x.size(); ++i) {
                const double qx = f.pixel_x(s.x[i]), qy = f.pixel_y(s.y[i]);
                if (std::isnan(qx) || std::isnan(qy)) {
                    px = py = kNan;
                    continue;
                }
                hits += corners[c].contains(qx, qy);
                if (s.line && !std::isnan(px))
                    hits += corners[c].contains(0.5 * (px + qx), 0.5 * (py + qy));
                px = qx, py = qy;
            }
        }
        if (hits < best_hits) best = c, best_hits = hits;
    }
    return corners[best];
}

void draw_legend(Canvas& cv, const PlotSpec& spec, const PlotFrame& f,
                 const std::vector<Rgb>& colours) {
    constexpr int kRow = 22, kSample = 30, kPad = 8;
    int n = 0, label_w = 0;
    for (const PlotSeries& s : spec.series)
        if (!s.label.empty()) ++n, label_w = std::max(label_w, text_width(s.label));
    if (n == 0) return;
    const Box b = legend_box(spec, f, kPad + kSample + kPad + label_w + kPad, kPad + n * kRow);
    cv.fill(b.x0, b.y0, b.x1, b.y1, kWhite);
    cv.rect(b.x0, b.y0, b.x1, b.y1, kLegendBorder);
    int row = 0;
    for (size_t i = 0; i < spec.series.size(); ++i) {
        const PlotSeries& s = spec.series[i];
        if (s.label.empty()) continue;
        const int cy = b.y0 + kPad / 2 + row * kRow + kRow / 2;
        const double sx0 = b.x0 + kPad, sx1 = sx0 + kSample;
        if (s.line && s.dashed) cv.dashed_line(sx0, cy + 0.5, sx1, cy + 0.5, colours[i], kLineWidth, 7, 5);
        else if (s.line) cv.line(sx0, cy + 0.5, sx1, cy + 0.5, colours[i], kLineWidth);
        if (s.markers || !s.line) {
            cv.disc(0.5 * (sx0 + sx1), cy + 0.5, kMarkerRadius + 1, kWhite);
            cv.disc(0.5 * (sx0 + sx1), cy + 0.5, kMarkerRadius, colours[i]);
        }
        cv.text(int(sx1) + kPad, cy - kTextHeight / 2, s.label);
        ++row;
    }
}

}  // namespace

PlotFrame plot_frame(const PlotSpec& spec) {
    return layout(spec).frame;
}

RgbaImage render_plot(const PlotSpec& spec) {
    const Layout L = layout(spec);
    const PlotFrame& f = L.frame;
    const std::vector<Rgb> colours = series_colours(spec);
    Canvas cv(spec.width, spec.height);
    draw_grid_and_axes(cv, L);

    // Lines of every series first, then the markers on top, then their labels.
    cv.set_clip(f.x0 + 1, f.y0 + 1, f.x1, f.y1);
    for (size_t k = 0; k < spec.series.size(); ++k) {
        const PlotSeries& s = spec.series[k];
        if (!s.line) continue;
        double px = kNan, py = kNan;
        for (size_t i = 0; i < s.x.size(); ++i) {
            const double qx = f.pixel_x(s.x[i]), qy = f.pixel_y(s.y[i]);
            if (!std::isnan(px) && !std::isnan(qx) && !std::isnan(qy)) {
                if (s.dashed) cv.dashed_line(px, py, qx, qy, colours[k], kLineWidth, 7, 5);
                else cv.line(px, py, qx, qy, colours[k], kLineWidth);
            }
            px = std::isnan(qy) ? kNan : qx, py = qy;  // a skipped point breaks the line
        }
    }
    for (size_t k = 0; k < spec.series.size(); ++k) {
        const PlotSeries& s = spec.series[k];
        if (!s.markers) continue;
        for (size_t i = 0; i < s.x.size(); ++i) {
            const double qx = f.pixel_x(s.x[i]), qy = f.pixel_y(s.y[i]);
            if (std::isnan(qx) || std::isnan(qy)) continue;
            cv.disc(qx, qy, kMarkerRadius + 1, kWhite);
            cv.disc(qx, qy, kMarkerRadius, colours[k]);
        }
    }
    cv.reset_clip();
    for (const PlotSeries& s : spec.series)
        for (size_t i = 0; i < std::min(s.x.size(), s.point_labels.size()); ++i) {
            const double qx = f.pixel_x(s.x[i]), qy = f.pixel_y(s.y[i]);
            if (std::isnan(qx) || std::isnan(qy) || s.point_labels[i].empty()) continue;
            cv.text(int(qx) + 6, int(qy) - 10, s.point_labels[i], Align::kLeft, kPointLabel, 1);
        }

    draw_legend(cv, spec, f, colours);
    if (!spec.title.empty()) cv.text(spec.width / 2, 16, spec.title, Align::kCentre);
    if (!spec.x_label.empty())
        cv.text((f.x0 + f.x1) / 2, spec.height - 10 - kTextHeight, spec.x_label, Align::kCentre);
    if (!spec.y_label.empty()) cv.text_vertical(12, (f.y0 + f.y1) / 2, spec.y_label);
    return cv.take();
}

std::vector<size_t> pareto_front(std::span<const double> x, std::span<const double> y) {
    PG_CHECK_OP(x.size(), ==, y.size());
    std::vector<size_t> order;
    for (size_t i = 0; i < x.size(); ++i)
        if (!std::isnan(x[i]) && !std::isnan(y[i])) order.push_back(i);
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
        return x[a] != x[b] ? x[a] < x[b] : y[a] != y[b] ? y[a] < y[b] : a < b;
    });
    // Sweeping in x order, a point is on the front iff its y beats every earlier y, or it is an
    // exact duplicate of the last point taken.
    std::vector<size_t> front;
    for (size_t i : order) {
        if (front.empty() || y[i] < y[front.back()] ||
            (x[i] == x[front.back()] && y[i] == y[front.back()]))
            front.push_back(i);
    }
    return front;
}

}  // namespace photongate::products
