#include "products/figure.h"

#include <cairo-pdf.h>
#include <cairo-svg.h>
#include <cairo.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "sim/core/check.h"
#include "sim/core/error.h"
#include "sim/core/interrupt.h"

namespace photongate::products {
namespace {

constexpr const char* kFontFamily = "DejaVu Sans";  // fonts-dejavu-core, fontconfig's default
constexpr int kMaxSide = 16384;

void set_colour(cairo_t* cr, Rgb c) {
    cairo_set_source_rgb(cr, c.r / 255.0, c.g / 255.0, c.b / 255.0);
}

void check_status(cairo_status_t st, const char* call) {
    if (st != CAIRO_STATUS_SUCCESS) throw ExternalError("cairo", call, cairo_status_to_string(st));
}

void select_font(cairo_t* cr, double size, bool bold) {
    cairo_select_font_face(cr, kFontFamily, CAIRO_FONT_SLANT_NORMAL,
                           bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, size);
}

double align_offset(Align a, double w) {
    return a == Align::kLeft ? 0 : a == Align::kCentre ? -0.5 * w : -w;
}

cairo_status_t write_to_file(void* closure, const unsigned char* data, unsigned int length) {
    return std::fwrite(data, 1, length, static_cast<std::FILE*>(closure)) == length
               ? CAIRO_STATUS_SUCCESS
               : CAIRO_STATUS_WRITE_ERROR;
}

}  // namespace

struct Figure::State {
    cairo_surface_t* recording = nullptr;
    cairo_t* cr = nullptr;
    ~State() {
        if (cr) cairo_destroy(cr);
        if (recording) cairo_surface_destroy(recording);
    }
};

std::vector<FigureFormat> parse_figure_formats(std::string_view list, const std::string& file,
                                               const std::string& key) {
    std::vector<FigureFormat> out{FigureFormat::kPng};
    std::vector<std::string> names;
    for (size_t start = 0; start <= list.size();) {
        size_t end = list.find(',', start);
        if (end == std::string_view::npos) end = list.size();
        std::string item(list.substr(start, end - start));
        item.erase(0, item.find_first_not_of(' '));
        item.erase(item.find_last_not_of(' ') + 1);
        if (!item.empty())
            names.push_back(item);
        else if (end < list.size() || start > 0)
            throw ConfigError(file, key, std::string(list),
                              "has an empty item: expected png, svg or pdf, comma-separated");
        start = end + 1;
    }
    for (const std::string& n : names) {
        const std::optional<FigureFormat> parsed = kFigureFormatNames.parse(n);
        if (!parsed)
            throw ConfigError(file, key, n,
                              "is not a figure format: expected " + kFigureFormatNames.listed());
        const FigureFormat f = *parsed;
        if (f == FigureFormat::kPng) continue;  // always written
        if (std::find(out.begin(), out.end(), f) != out.end())
            throw ConfigError(file, key, n, "is given twice");
        out.push_back(f);
    }
    return out;
}

std::string figure_formats_text(std::span<const FigureFormat> formats) {
    std::string out;
    for (FigureFormat f : formats) {
        if (f == FigureFormat::kPng) continue;
        if (!out.empty()) out += ',';
        out += figure_format_name(f);
    }
    return out;
}

Figure::Figure(int width, int height, Rgb background)
    : s_(std::make_unique<State>()), width_(width), height_(height) {
    PG_CHECK(width >= 1 && width <= kMaxSide && height >= 1 && height <= kMaxSide);
    const cairo_rectangle_t extents{0, 0, double(width), double(height)};
    s_->recording = cairo_recording_surface_create(CAIRO_CONTENT_COLOR_ALPHA, &extents);
    check_status(cairo_surface_status(s_->recording), "cairo_recording_surface_create");
    s_->cr = cairo_create(s_->recording);
    check_status(cairo_status(s_->cr), "cairo_create");
    cairo_set_line_cap(s_->cr, CAIRO_LINE_CAP_ROUND);
    cairo_set_line_join(s_->cr, CAIRO_LINE_JOIN_ROUND);
    // Unhinted metrics: text is laid out the same at any scale and in every format (hinted
    // advances are rounded to whole pixels of the recording's scale).
    cairo_font_options_t* fo = cairo_font_options_create();
    cairo_font_options_set_hint_metrics(fo, CAIRO_HINT_METRICS_OFF);
    cairo_font_options_set_antialias(fo, CAIRO_ANTIALIAS_GRAY);
    cairo_set_font_options(s_->cr, fo);
    cairo_font_options_destroy(fo);
    fill(0, 0, width, height, background);
}

Figure::~Figure() = default;
Figure::Figure(Figure&&) noexcept = default;
Figure& Figure::operator=(Figure&&) noexcept = default;

void Figure::set_clip(double x0, double y0, double x1, double y1) {
    cairo_reset_clip(s_->cr);
    cairo_rectangle(s_->cr, x0, y0, std::max(0.0, x1 - x0), std::max(0.0, y1 - y0));
    cairo_clip(s_->cr);
}

void Figure::reset_clip() {
    cairo_reset_clip(s_->cr);
}

void Figure::fill(double x0, double y0, double x1, double y1, Rgb c) {
    if (x1 <= x0 || y1 <= y0) return;
    set_colour(s_->cr, c);
    cairo_rectangle(s_->cr, x0, y0, x1 - x0, y1 - y0);
    cairo_fill(s_->cr);
}

void Figure::rect(double x0, double y0, double x1, double y1, Rgb c) {
    if (x1 - x0 < 1 || y1 - y0 < 1) return;
    cairo_t* cr = s_->cr;
    set_colour(cr, c);
    cairo_set_line_width(cr, 1.0);
    cairo_set_dash(cr, nullptr, 0, 0);
    cairo_set_line_join(cr, CAIRO_LINE_JOIN_MITER);
    cairo_rectangle(cr, x0 + 0.5, y0 + 0.5, x1 - x0 - 1, y1 - y0 - 1);
    cairo_stroke(cr);
    cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
}

void Figure::polyline(std::span<const double> xy, Rgb c, double width, double dash, double gap) {
    PG_CHECK(xy.size() % 2 == 0);
    if (xy.size() < 4) return;
    cairo_t* cr = s_->cr;
    set_colour(cr, c);
    cairo_set_line_width(cr, width);
    if (dash > 0) {
        const double pattern[] = {dash, std::max(gap, 0.0)};
        cairo_set_dash(cr, pattern, 2, 0);
        cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
    } else {
        cairo_set_dash(cr, nullptr, 0, 0);
    }
    cairo_move_to(cr, xy[0], xy[1]);
    for (size_t i = 2; i < xy.size(); i += 2) cairo_line_to(cr, xy[i], xy[i + 1]);
    cairo_stroke(cr);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    cairo_set_dash(cr, nullptr, 0, 0);
}

void Figure::line(double x0, double y0, double x1, double y1, Rgb c, double width) {
    const double xy[] = {x0, y0, x1, y1};
    polyline(xy, c, width);
}

void Figure::dashed_line(double x0, double y0, double x1, double y1, Rgb c, double width,
                         double dash, double gap) {
    const double xy[] = {x0, y0, x1, y1};
    polyline(xy, c, width, dash, gap);
}

void Figure::disc(double cx, double cy, double radius, Rgb c) {
    set_colour(s_->cr, c);
    cairo_new_sub_path(s_->cr);
    cairo_arc(s_->cr, cx, cy, radius, 0, 2 * std::numbers::pi);
    cairo_fill(s_->cr);
}

void Figure::circle(double cx, double cy, double radius, Rgb c, double width) {
    set_colour(s_->cr, c);
    cairo_set_line_width(s_->cr, width);
    cairo_new_sub_path(s_->cr);
    cairo_arc(s_->cr, cx, cy, radius, 0, 2 * std::numbers::pi);
    cairo_stroke(s_->cr);
}

double Figure::text_width(std::string_view s, double size, bool bold) const {
    const std::string str(s);
    select_font(s_->cr, size, bold);
    cairo_text_extents_t e;
    cairo_text_extents(s_->cr, str.c_str(), &e);
    return e.x_advance;
}

double Figure::line_height(double size) const {
    select_font(s_->cr, size, false);
    cairo_font_extents_t fe;
    cairo_font_extents(s_->cr, &fe);
    return fe.ascent + fe.descent;
}

namespace {

// The font set for `size` and `bold` on `cr`, and the line's ascent and the string's advance.
struct TextMetrics {
    double ascent, advance;
};
TextMetrics measure(cairo_t* cr, const std::string& str, double size, bool bold) {
    select_font(cr, size, bold);
    cairo_font_extents_t fe;
    cairo_font_extents(cr, &fe);
    cairo_text_extents_t e;
    cairo_text_extents(cr, str.c_str(), &e);
    return {fe.ascent, e.x_advance};
}

}  // namespace

void Figure::text(double x, double y, std::string_view s, Align align, Rgb c, double size,
                  bool bold) {
    if (s.empty()) return;
    const std::string str(s);
    cairo_t* cr = s_->cr;
    const TextMetrics m = measure(cr, str, size, bold);
    set_colour(cr, c);
    cairo_move_to(cr, x + align_offset(align, m.advance), y + m.ascent);
    cairo_show_text(cr, str.c_str());
    cairo_new_path(cr);
}

void Figure::text_vertical(double x, double y, std::string_view s, Align align, Rgb c,
                           double size) {
    if (s.empty()) return;
    const std::string str(s);
    cairo_t* cr = s_->cr;
    const TextMetrics m = measure(cr, str, size, false);
    // Along the rotated text, "left" is down the figure: kLeft starts at y and reads upwards.
    const double start = y - align_offset(align, m.advance);
    cairo_save(cr);
    cairo_translate(cr, x + m.ascent, start);
    cairo_rotate(cr, -0.5 * std::numbers::pi);
    set_colour(cr, c);
    cairo_move_to(cr, 0, 0);
    cairo_show_text(cr, str.c_str());
    cairo_new_path(cr);
    cairo_restore(cr);
}

void Figure::image(double x, double y, double w, double h, const RgbaImage& img) {
    if (img.width <= 0 || img.height <= 0 || w <= 0 || h <= 0) return;
    PG_CHECK_OP(img.rgba.size(), ==, size_t(4) * size_t(img.width) * size_t(img.height));
    cairo_surface_t* src = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, img.width, img.height);
    check_status(cairo_surface_status(src), "cairo_image_surface_create");
    cairo_surface_flush(src);
    unsigned char* data = cairo_image_surface_get_data(src);
    const int stride = cairo_image_surface_get_stride(src);
    for (int r = 0; r < img.height; ++r) {
        auto* row = reinterpret_cast<uint32_t*>(data + size_t(r) * size_t(stride));
        for (int c = 0; c < img.width; ++c) {
            const uint8_t* p = &img.rgba[(size_t(r) * size_t(img.width) + size_t(c)) * 4];
            const uint32_t a = p[3];  // Cairo wants premultiplied ARGB in native byte order
            auto pm = [a](uint8_t v) { return uint32_t((v * a + 127) / 255); };
            row[c] = (a << 24) | (pm(p[0]) << 16) | (pm(p[1]) << 8) | pm(p[2]);
        }
    }
    cairo_surface_mark_dirty(src);
    cairo_t* cr = s_->cr;
    cairo_save(cr);
    cairo_rectangle(cr, x, y, w, h);
    cairo_clip(cr);
    cairo_translate(cr, x, y);
    cairo_scale(cr, w / img.width, h / img.height);
    cairo_set_source_surface(cr, src, 0, 0);
    cairo_pattern_set_filter(cairo_get_source(cr), CAIRO_FILTER_NEAREST);
    cairo_paint(cr);
    cairo_restore(cr);
    cairo_surface_destroy(src);
}

namespace {

// A drawing error is sticky in Cairo (every later call on the context does nothing): a figure
// whose recording failed is refused rather than written incomplete.
void check_recording(cairo_t* cr) {
    check_status(cairo_status(cr), "drawing the figure");
}

}  // namespace

RgbaImage Figure::rasterise() const {
    check_recording(s_->cr);
    cairo_surface_t* surf = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, width_, height_);
    check_status(cairo_surface_status(surf), "cairo_image_surface_create");
    cairo_t* cr = cairo_create(surf);
    cairo_set_source_surface(cr, s_->recording, 0, 0);
    cairo_paint(cr);
    const cairo_status_t replay = cairo_status(cr);
    cairo_destroy(cr);
    if (replay != CAIRO_STATUS_SUCCESS) {
        cairo_surface_destroy(surf);
        check_status(replay, "replaying the figure");
    }
    cairo_surface_flush(surf);
    RgbaImage out;
    out.width = width_, out.height = height_;
    out.rgba.resize(size_t(4) * size_t(width_) * size_t(height_));
    const unsigned char* data = cairo_image_surface_get_data(surf);
    const int stride = cairo_image_surface_get_stride(surf);
    for (int r = 0; r < height_; ++r) {
        const auto* row = reinterpret_cast<const uint32_t*>(data + size_t(r) * size_t(stride));
        for (int c = 0; c < width_; ++c) {
            const uint32_t v = row[c], a = v >> 24;
            auto un = [a](uint32_t pm) {
                return uint8_t(a == 0 ? 0 : std::min<uint32_t>(255, (pm * 255 + a / 2) / a));
            };
            uint8_t* p = &out.rgba[(size_t(r) * size_t(width_) + size_t(c)) * 4];
            p[0] = un((v >> 16) & 255), p[1] = un((v >> 8) & 255), p[2] = un(v & 255),
            p[3] = uint8_t(a);
        }
    }
    cairo_surface_destroy(surf);
    return out;
}

void Figure::save(const std::filesystem::path& path, FigureFormat format) const {
    const std::filesystem::path partial = path.string() + ".partial";
    check_recording(s_->cr);
    const PartialFile guard(partial);
    std::FILE* f = std::fopen(partial.c_str(), "wb");
    if (!f) throw InputError(path.string(), "cannot write the figure (is the directory writable?)");
    cairo_surface_t* surf = nullptr;
    switch (format) {
        case FigureFormat::kPng:
            surf = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, width_, height_);
            break;
        case FigureFormat::kSvg:
            surf = cairo_svg_surface_create_for_stream(write_to_file, f, width_, height_);
            cairo_svg_surface_set_document_unit(
                surf, CAIRO_SVG_UNIT_PX);  // as wide as the PNG in a browser
            break;
        case FigureFormat::kPdf:
            surf = cairo_pdf_surface_create_for_stream(write_to_file, f, width_, height_);
            // Cairo stamps the creation date (to the second): PDFs of the same figure differ only
            // there.
            cairo_pdf_surface_set_metadata(surf, CAIRO_PDF_METADATA_CREATOR, "photongate");
            break;
    }
    cairo_t* cr = cairo_create(surf);
    cairo_set_source_surface(cr, s_->recording, 0, 0);
    cairo_paint(cr);
    cairo_status_t st = cairo_status(cr);
    cairo_destroy(cr);
    if (st == CAIRO_STATUS_SUCCESS && format == FigureFormat::kPng)
        st = cairo_surface_write_to_png_stream(surf, write_to_file, f);
    cairo_surface_finish(surf);  // SVG and PDF are written here
    if (st == CAIRO_STATUS_SUCCESS) st = cairo_surface_status(surf);
    cairo_surface_destroy(surf);
    const bool closed = std::fclose(f) == 0;
    std::error_code ec;
    if (st != CAIRO_STATUS_SUCCESS || !closed) {
        std::filesystem::remove(partial, ec);
        throw InputError(path.string(),
                         fmt::format("cannot write the figure: {}",
                                     closed ? cairo_status_to_string(st) : "close failed"));
    }
    std::filesystem::rename(partial, path, ec);
    if (ec) {
        std::filesystem::remove(partial, ec);
        throw InputError(path.string(), "cannot rename the figure into place: " + ec.message());
    }
}

std::vector<std::filesystem::path> Figure::save_all(const std::filesystem::path& stem,
                                                    std::span<const FigureFormat> formats) const {
    std::vector<std::filesystem::path> out;
    for (FigureFormat f : formats) {
        std::filesystem::path p = stem;
        p += '.';
        p += figure_format_name(f);
        save(p, f);
        out.push_back(std::move(p));
    }
    return out;
}

}  // namespace photongate::products
