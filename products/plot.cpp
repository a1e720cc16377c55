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

// Matplotlib's "tab10" qualitative palette.
constexpr Rgb kPalette[] = {{31, 119, 180},  {255, 127, 14}, {44, 160, 44},   {214, 39, 40},
                            {148, 103, 189}, {140, 86, 75},  {227, 119, 194}, {127, 127, 127},
                            {188, 189, 34},  {23, 190, 207}};
constexpr int kPaletteSize = int(std::size(kPalette));
constexpr Rgb kGrid{222, 222, 222}, kMinorGrid{240, 240, 240}, kLegendBorder{170, 170, 170},
    kPointLabel{60, 60, 60};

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

std::string with_minus_sign(const std::string& label) {
    if (label.empty() || label[0] != '-') return label;
    std::string out = "\u2212";
    return out.append(label, 1);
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
constexpr double kTitleSize = 15, kSmallSize = 10.5;     // figure units
constexpr double kMarkerRadius = 3.5, kLineWidth = 2.0;  // pixels

Layout layout(const PlotSpec& spec, const Figure& fig) {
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
    const int text_h = int(std::ceil(fig.line_height()));
    int y_label_w = 0;
    for (const std::string& s : L.y.labels)
        y_label_w = std::max(y_label_w, int(std::ceil(fig.text_width(s))));
    const int last_x_label_w =
        L.x.labels.empty() ? 0 : int(std::ceil(fig.text_width(L.x.labels.back())));
    const int title_h = int(std::ceil(fig.line_height(kTitleSize)));
    PlotFrame& f = L.frame;
    f.log_x = spec.log_x, f.log_y = spec.log_y;
    f.x_lo = L.x.lo, f.x_hi = L.x.hi, f.y_lo = L.y.lo, f.y_hi = L.y.hi;
    f.x0 = 12 + (spec.y_label.empty() ? 0 : text_h + 10) + y_label_w + kTickLength + 6;
    f.x1 = spec.width - std::max(20, last_x_label_w / 2 + 8);
    f.y0 = spec.title.empty() ? 16 : 12 + title_h + 14;
    f.y1 = spec.height - (kTickLength + 4 + text_h + 10 + (spec.x_label.empty() ? 0 : text_h + 8));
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

void draw_grid_and_axes(Figure& cv, const Layout& L) {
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
        cv.text(x + 0.5, f.y1 + kTickLength + 4, with_minus_sign(L.x.labels[i]), Align::kCentre);
    }
    for (size_t i = 0; i < L.y.major.size(); ++i) {
        const int y = int(std::floor(f.pixel_y(L.y.major[i])));
        cv.fill(f.x0 - kTickLength, y, f.x0, y + 1, kBlack);
        cv.text(f.x0 - kTickLength - 4, y + 0.5 - 0.5 * cv.line_height(),
                with_minus_sign(L.y.labels[i]), Align::kRight);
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

void draw_legend(Figure& cv, const PlotSpec& spec, const PlotFrame& f,
                 const std::vector<Rgb>& colours) {
    constexpr int kRow = 22, kSample = 30, kPad = 8;
    int n = 0, label_w = 0;
    for (const PlotSeries& s : spec.series)
        if (!s.label.empty())
            ++n, label_w = std::max(label_w, int(std::ceil(cv.text_width(s.label))));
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
        if (s.line && s.dashed)
            cv.dashed_line(sx0, cy + 0.5, sx1, cy + 0.5, colours[i], kLineWidth, 7, 5);
        else if (s.line)
            cv.line(sx0, cy + 0.5, sx1, cy + 0.5, colours[i], kLineWidth);
        if (s.markers || !s.line) {
            cv.disc(0.5 * (sx0 + sx1), cy + 0.5, kMarkerRadius + 1, kWhite);
            cv.disc(0.5 * (sx0 + sx1), cy + 0.5, kMarkerRadius, colours[i]);
        }
        cv.text(sx1 + kPad, cy + 0.5 - 0.5 * cv.line_height(), s.label);
        ++row;
    }
}

}  // namespace

PlotFrame plot_frame(const PlotSpec& spec) {
    PG_CHECK(spec.width > 0 && spec.height > 0);
    return layout(spec, Figure(spec.width, spec.height)).frame;
}

Figure render_plot(const PlotSpec& spec) {
    PG_CHECK(spec.width > 0 && spec.height > 0);
    Figure cv(spec.width, spec.height);
    const Layout L = layout(spec, cv);
    const PlotFrame& f = L.frame;
    const std::vector<Rgb> colours = series_colours(spec);
    draw_grid_and_axes(cv, L);

    // Lines of every series first, then the markers on top, then their labels.
    cv.set_clip(f.x0 + 1, f.y0 + 1, f.x1, f.y1);
    for (size_t k = 0; k < spec.series.size(); ++k) {
        const PlotSeries& s = spec.series[k];
        if (!s.line) continue;
        // One polyline per run of shown points (joined, and dashes flow across the corners); a
        // skipped point breaks the line.
        std::vector<double> run;
        auto flush = [&] {
            cv.polyline(run, colours[k], kLineWidth, s.dashed ? 7 : 0, s.dashed ? 5 : 0);
            run.clear();
        };
        for (size_t i = 0; i < s.x.size(); ++i) {
            const double qx = f.pixel_x(s.x[i]), qy = f.pixel_y(s.y[i]);
            if (std::isnan(qx) || std::isnan(qy)) {
                flush();
                continue;
            }
            run.push_back(qx), run.push_back(qy);
        }
        flush();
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
            cv.text(qx + 6, qy - 6 - cv.line_height(kSmallSize), s.point_labels[i], Align::kLeft,
                    kPointLabel, kSmallSize);
        }

    draw_legend(cv, spec, f, colours);
    if (!spec.title.empty())
        cv.text(0.5 * spec.width, 12, spec.title, Align::kCentre, kBlack, kTitleSize, true);
    if (!spec.x_label.empty())
        cv.text(0.5 * (f.x0 + f.x1), spec.height - 8 - cv.line_height(), spec.x_label,
                Align::kCentre);
    if (!spec.y_label.empty()) cv.text_vertical(12, 0.5 * (f.y0 + f.y1), spec.y_label);
    return cv;
}

}  // namespace photongate::products
