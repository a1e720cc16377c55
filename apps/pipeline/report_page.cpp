#include "apps/pipeline/report_page.h"

#include <fmt/format.h>
#include <openssl/evp.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sim/core/error.h"
#include "sim/core/text_file.h"

namespace photongate::app {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string escape(std::string_view s) {
    std::string out;
    out.reserve(s.size());
    for (char c : s) {
        switch (c) {
            case '&':
                out += "&amp;";
                break;
            case '<':
                out += "&lt;";
                break;
            case '>':
                out += "&gt;";
                break;
            case '"':
                out += "&quot;";
                break;
            default:
                out += c;
        }
    }
    return out;
}

// A JSON pointer token (RFC 6901): "~" → "~0", "/" → "~1".
std::string token(std::string_view key) {
    std::string out;
    for (char c : key) out += c == '~' ? "~0" : c == '/' ? "~1" : std::string(1, c);
    return out;
}

std::string base64(const std::string& bytes) {
    std::string out(4 * ((bytes.size() + 2) / 3) + 1, '\0');
    const int n =
        EVP_EncodeBlock(reinterpret_cast<unsigned char*>(out.data()),
                        reinterpret_cast<const unsigned char*>(bytes.data()), int(bytes.size()));
    out.resize(size_t(n));
    return out;
}

constexpr const char* kStyle = R"(
body{font-family:"DejaVu Sans",system-ui,sans-serif;margin:0 auto;max-width:1180px;padding:18px 28px;color:#1b1b1b;line-height:1.4}
h1{font-size:1.5em;margin:0.2em 0}h2{font-size:1.15em;margin-top:1.6em;border-bottom:1px solid #ccc;padding-bottom:2px}
.sub{color:#555;font-size:0.9em}
.cards{display:flex;flex-wrap:wrap;gap:10px;margin:12px 0}
.card{border:1px solid #d0d7de;border-radius:6px;padding:8px 14px;min-width:120px;background:#f6f8fa}
.card .k{font-size:0.8em;color:#555}.card .v{font-size:1.35em;font-weight:bold}
table{border-collapse:collapse;margin:8px 0;font-size:0.9em}
th,td{border:1px solid #d0d7de;padding:3px 8px;text-align:right}th{background:#f0f3f6}
td.l,th.l{text-align:left}
figure{display:inline-block;margin:8px 12px 8px 0;vertical-align:top}
figure img{max-width:100%;border:1px solid #ddd}figcaption{font-size:0.85em;color:#444}
code{font-size:0.85em;word-break:break-all}
.note{font-size:0.85em;color:#444;max-width:70em}
)";

// A page under construction: its JSON sources (read once), its body, and the numbers it shows,
// each marked with where it came from.
class Page {
  public:
    Page(fs::path dir, std::string title, std::string subtitle)
        : dir_(std::move(dir)), title_(std::move(title)), sub_(std::move(subtitle)) {}

    // The JSON file at `rel` (relative to the page), or null if absent or unreadable.
    const json& doc(const std::string& rel) {
        auto it = docs_.find(rel);
        if (it != docs_.end()) return it->second;
        json j;
        if (auto text = read_text(dir_ / rel)) {
            j = json::parse(*text, nullptr, false);
            if (j.is_discarded()) j = nullptr;
        }
        return docs_.emplace(rel, std::move(j)).first->second;
    }
    const json* value(const std::string& rel, const std::string& ptr) {
        const json& d = doc(rel);
        const json::json_pointer p(ptr);
        if (d.is_null() || !d.contains(p) || d.at(p).is_null()) return nullptr;
        return &d.at(p);
    }

    // A number from FILE#POINTER with `decimals` fixed decimals (a sign if `sign`), then `unit`.
    std::string num(const std::string& rel, const std::string& ptr, int decimals,
                    std::string_view unit = "", bool sign = false) {
        const json* v = value(rel, ptr);
        const std::string attr = fmt::format("data-json=\"{}#{}\" data-decimals=\"{}\"",
                                             escape(rel), escape(ptr), decimals);
        if (!v || !v->is_number()) return fmt::format("<span {} data-null>n/a</span>", attr);
        const double x = v->get<double>();
        const std::string text =
            sign ? fmt::format("{:+.{}f}", x, decimals) : fmt::format("{:.{}f}", x, decimals);
        return fmt::format("<span {}>{}</span>{}{}", attr, text, unit.empty() ? "" : "\u2009",
                           escape(unit));
    }
    // A string (or any scalar shown as its JSON text) from FILE#POINTER.
    std::string word(const std::string& rel, const std::string& ptr) {
        const json* v = value(rel, ptr);
        const std::string attr = fmt::format("data-json=\"{}#{}\"", escape(rel), escape(ptr));
        if (!v) return fmt::format("<span {} data-null>n/a</span>", attr);
        if (v->is_string())
            return fmt::format("<span {} data-type=\"string\">{}</span>", attr,
                               escape(v->get<std::string>()));
        return fmt::format("<span {} data-type=\"json\">{}</span>", attr, escape(v->dump()));
    }
    // A summary card: label and value.
    void card(std::string_view label, const std::string& value_html) {
        cards_ += fmt::format(
            "<div class=\"card\"><div class=\"k\">{}</div><div class=\"v\">{}</div></div>",
            escape(label), value_html);
    }
    void flush_cards() {
        if (cards_.empty()) return;
        body_ += "<div class=\"cards\">" + cards_ + "</div>\n";
        cards_.clear();
    }
    // The PNG at `rel` embedded, with a caption; nothing if the file is absent.
    void figure(const std::string& rel, std::string_view caption) {
        const auto bytes = read_text(dir_ / rel);
        if (!bytes || bytes->empty()) return;
        body_ += fmt::format(
            "<figure><img alt=\"{0}\" src=\"data:image/png;base64,{1}\"><figcaption>{0} "
            "(<code>{2}</code>)</figcaption></figure>\n",
            escape(caption), base64(*bytes), escape(rel));
    }
    void h2(std::string_view s) { body_ += fmt::format("<h2>{}</h2>\n", escape(s)); }
    void note(std::string_view html) { body_ += fmt::format("<p class=\"note\">{}</p>\n", html); }
    void add(std::string_view html) { body_ += html; }

    void write() const {
        const std::string html = fmt::format(
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
            "<meta name=\"viewport\" content=\"width=device-width, "
            "initial-scale=1\">\n<title>{0}</title>\n"
            "<style>{1}</style></head>\n<body>\n<h1>{0}</h1>\n<div class=\"sub\">{2}</div>\n{3}"
            "<p class=\"sub\">Written by photongate from the files in this directory; every figure "
            "on the page "
            "names its source (data-json).</p>\n</body></html>\n",
            escape(title_), kStyle, sub_, body_);
        write_text_atomic(dir_ / "report.html", html);
    }

  private:
    fs::path dir_;
    std::string title_, sub_, body_, cards_;
    std::map<std::string, json> docs_;
};

// Rows of a table: header cells, then one row per item.
std::string table(const std::vector<std::string>& header,
                  const std::vector<std::vector<std::string>>& rows, size_t left_columns = 1) {
    std::string t = "<table><tr>";
    for (size_t i = 0; i < header.size(); ++i)
        t += fmt::format("<th{}>{}</th>", i < left_columns ? " class=\"l\"" : "", header[i]);
    t += "</tr>\n";
    for (const auto& r : rows) {
        t += "<tr>";
        for (size_t i = 0; i < r.size(); ++i)
            t += fmt::format("<td{}>{}</td>", i < left_columns ? " class=\"l\"" : "", r[i]);
        t += "</tr>\n";
    }
    return t + "</table>\n";
}

// The accuracy summary of a compare report at `rel` (report.json): cards, pictures, slope classes.
void accuracy_sections(Page& p, const std::string& rel, const std::string& figure_dir,
                       std::string_view what) {
    if (p.doc(rel).is_null()) {
        p.h2("Accuracy");
        p.note(fmt::format("No compare report (<code>{}</code>): no truth DEM.", escape(rel)));
        return;
    }
    p.h2(fmt::format("Accuracy: {}", what));
    p.card("RMSEz", p.num(rel, "/rmse_m", 4, "m"));
    p.card("NMAD", p.num(rel, "/nmad_m", 4, "m"));
    p.card("bias (mean error)", p.num(rel, "/bias_m", 4, "m", true));
    p.card("LE90 (p90 |e|)", p.num(rel, "/p90_abs_m", 4, "m"));
    p.card("LE95 (p95 |e|)", p.num(rel, "/p95_abs_m", 4, "m"));
    p.card("coverage", p.num(rel, "/coverage", 4));
    p.card("density", p.num(rel, "/density_pts_m2", 2, "pts/m²"));
    p.card("quality level", p.word(rel, "/quality_level"));
    p.flush_cards();
    p.note("Quality level: " + p.word(rel, "/quality_level_basis") +
           ". Cells compared: " + p.num(rel, "/n_cells", 0) + " of " +
           p.num(rel, "/n_truth_cells", 0) + "; median " + p.num(rel, "/median_m", 4, "m", true) +
           ", std " + p.num(rel, "/std_m", 4, "m") + ", min " + p.num(rel, "/min_m", 3, "m", true) +
           ", max " + p.num(rel, "/max_m", 3, "m", true) +
           ". Percentiles: " + p.word(rel, "/percentile_method") + ".");
    p.figure(figure_dir + "error_map.png", "error map, DEM − truth");
    p.figure(figure_dir + "error_histogram.png", "error histogram");
    p.h2("By slope class");
    std::vector<std::vector<std::string>> rows;
    const json& d = p.doc(rel);
    const size_t n = d.contains("slope_classes") && d["slope_classes"].is_array()
                         ? d["slope_classes"].size()
                         : 0;
    for (size_t i = 0; i < n; ++i) {
        const std::string c = fmt::format("/slope_classes/{}/", i);
        rows.push_back({p.num(rel, c + "min_deg", 0) + "–" + p.num(rel, c + "max_deg", 0) + "°",
                        p.num(rel, c + "n_cells", 0), p.num(rel, c + "coverage", 3),
                        p.num(rel, c + "rmse_m", 4), p.num(rel, c + "nmad_m", 4),
                        p.num(rel, c + "bias_m", 4, "", true), p.num(rel, c + "p90_abs_m", 4),
                        p.num(rel, c + "p95_abs_m", 4)});
    }
    p.add(table({"slope (truth)", "cells", "coverage", "RMSEz (m)", "NMAD (m)", "bias (m)",
                 "LE90 (m)", "LE95 (m)"},
                rows));
    p.note("Slope: " + p.word(rel, "/slope_method") + ". Classes without cells show n/a.");
}

}  // namespace

void write_compare_page(const fs::path& dir) {
    Page p(dir, "photongate compare: " + dir.filename().string(), "");
    p.add("<p class=\"sub\">DEM <code>" + p.word("report.json", "/dem") +
          "</code> against the truth <code>" + p.word("report.json", "/truth") + "</code>; grid " +
          p.num("report.json", "/grid/width", 0) + " × " + p.num("report.json", "/grid/height", 0) +
          " cells of " + p.num("report.json", "/grid/cell_dx_m", 3, "m") + ", " +
          p.word("report.json", "/grid/resampling") + ".</p>\n");
    accuracy_sections(p, "report.json", "", "DEM against the truth");
    p.write();
}

void write_run_page(const fs::path& run_dir) {
    const std::string m = "manifest.json";
    Page p(run_dir, "photongate run: " + run_dir.filename().string(), "");
    p.add("<p class=\"sub\">Pipeline <code>" + p.word(m, "/pipeline") + "</code>; photongate " +
          p.word(m, "/photongate_version") + "; command <code>" + p.word(m, "/command_line") +
          "</code>; seeds: simulation " + p.num(m, "/seeds/simulation", 0) + ", detector " +
          p.num(m, "/seeds/detector", 0) + ".</p>\n");
    accuracy_sections(p, "report/report.json", "report/", "DEM against the truth");

    p.h2("Error budget beside the measured figures");
    if (!p.value(m, "/error_budget")) {
        p.note("No error budget for this run (see the run's log).");
    } else {
        const std::string b = "/error_budget/";
        p.add(table(
            {"", "predicted", "band", "measured"},
            {{"DEM RMSEz, flat-terrain model", p.num(m, b + "predicted_rmse_m", 4, "m"),
              p.num(m, b + "band_m/0", 4) + " – " + p.num(m, b + "band_m/1", 4, "m"),
              p.num("report/report.json", "/rmse_m", 4, "m")},
             {"DEM RMSEz, this run's terrain and navigation",
              p.num(m, b + "this_run/predicted_rmse_m", 4, "m"),
              p.num(m, b + "this_run/band_m/0", 4) + " – " +
                  p.num(m, b + "this_run/band_m/1", 4, "m"),
              p.num("report/report.json", "/rmse_m", 4, "m")},
             {"DEM bias, this run", p.num(m, b + "this_run/predicted_bias_m", 4, "m", true), "",
              p.num("report/report.json", "/bias_m", 4, "m", true)},
             {"point bias (area-weighted)",
              p.num(m, b + "point_bias_m", 4, "m", true) + " (" +
                  p.num(m, b + "area_weighted_bias_m", 4, "m", true) + ")",
              "", ""},
             {"point σz (ranging, navigation)",
              p.num(m, b + "point_sigma_m", 4, "m") + " (" + p.num(m, b + "ranging_sigma_m", 4) +
                  ", " + p.num(m, b + "navigation_sigma_m", 4, "m") + ")",
              "", ""}}));
        std::vector<std::vector<std::string>> terms;
        const json* t = p.value(m, "/error_budget/terms");
        for (size_t i = 0; t && t->is_array() && i < t->size(); ++i)
            terms.push_back({p.word(m, fmt::format("{}terms/{}/name", b, i)),
                             p.num(m, fmt::format("{}terms/{}/sigma_z_m", b, i), 4)});
        p.add(table({"term", "σz (m)"}, terms));
        p.note("Model: " + p.word(m, b + "model") + "; assumes " + p.word(m, b + "assumes") +
               ". This run: " + p.word(m, b + "this_run/model") + "; assumes " +
               p.word(m, b + "this_run/assumes") + ".");
    }

    p.h2("Stages");
    static constexpr const char* kStages[] = {"simulate", "detect", "points", "dem", "compare"};
    std::vector<std::vector<std::string>> rows;
    int reused = 0, computed = 0;
    for (const char* s : kStages) {
        const std::string k = fmt::format("/stages/{}/", s);
        if (!p.value(m, "/stages/" + std::string(s))) continue;
        const json* st = p.value(m, k + "status");
        const std::string status = st && st->is_string() ? st->get<std::string>() : "";
        reused += status == "reused" || status == "cached";
        computed += status == "computed";
        rows.push_back({s, p.word(m, k + "status"), p.num(m, k + "wall_s", 2),
                        p.num(m, k + "peak_memory_mib", 0), p.word(m, k + "throughput")});
    }
    p.add(table({"stage", "status", "wall (s)", "peak memory (MiB)", "throughput"}, rows, 2));
    p.note(fmt::format("{} stage(s) computed, {} re-used from this directory or the cache (status "
                       "reused/cached: their "
                       "wall time is the original computation's); threads ",
                       computed, reused) +
           p.num(m, "/threads", 0) + " (0 = all cores).");

    if (p.value(m, "/range_calibration") || p.value(m, "/navigation_error_realised")) {
        p.h2("Calibration and navigation");
        if (p.value(m, "/range_calibration/basis"))
            p.note("Receiver range calibration: " + p.word(m, "/range_calibration/basis"));
        if (p.value(m, "/navigation_error_realised"))
            p.note("Navigation error realised over " +
                   p.num(m, "/navigation_error_realised/pulses", 0) +
                   " pulses (reported − true body position), mean E/N/U " +
                   p.num(m, "/navigation_error_realised/mean_enu_m/0", 4) + " / " +
                   p.num(m, "/navigation_error_realised/mean_enu_m/1", 4) + " / " +
                   p.num(m, "/navigation_error_realised/mean_enu_m/2", 4, "m") + ", std " +
                   p.num(m, "/navigation_error_realised/std_enu_m/0", 4) + " / " +
                   p.num(m, "/navigation_error_realised/std_enu_m/1", 4) + " / " +
                   p.num(m, "/navigation_error_realised/std_enu_m/2", 4, "m") + ".");
    }

    p.h2("Inputs");
    rows.clear();
    const json* in = p.value(m, "/inputs");
    for (size_t i = 0; in && in->is_array() && i < in->size(); ++i) {
        const std::string k = fmt::format("/inputs/{}/", i);
        rows.push_back({p.word(m, k + "role"), "<code>" + p.word(m, k + "path") + "</code>",
                        "<code>" + p.word(m, k + "sha256") + "</code>"});
    }
    p.add(table({"role", "file", "SHA-256"}, rows, 3));
    p.note(
        "The resolved configuration of every stage is in <code>manifest.json</code> "
        "(resolved_config).");
    p.write();
}

void write_study_page(const fs::path& dir) {
    const std::string s = "study.json";
    Page p(dir, "photongate study: " + dir.filename().string(), "");
    p.add("<p class=\"sub\">Study <code>" + p.word(s, "/study") +
          "</code> over the pipeline <code>" + p.word(s, "/pipeline") + "</code>.</p>\n");
    std::vector<std::string> params;
    if (const json* ps = p.value(s, "/parameters"); ps && ps->is_array())
        for (const auto& v : *ps)
            if (v.is_string()) params.push_back(v.get<std::string>());
    p.h2("Results");
    std::vector<std::string> header{"run"};
    for (const auto& n : params) header.push_back("<code>" + escape(n) + "</code>");
    for (const char* h : {"RMSEz (m)", "predicted (m)", "NMAD (m)", "bias (m)", "coverage",
                          "density (pts/m²)", "QL", "run time (s)", "re-used"})
        header.push_back(h);
    std::vector<std::vector<std::string>> rows;
    const json* pts = p.value(s, "/points");
    for (size_t i = 0; pts && pts->is_array() && i < pts->size(); ++i) {
        const json* d = p.value(s, fmt::format("/points/{}/dir", i));
        if (!d || !d->is_string()) continue;
        const std::string run = d->get<std::string>(), rep = run + "/report/report.json",
                          man = run + "/manifest.json";
        std::vector<std::string> r{p.word(s, fmt::format("/points/{}/dir", i))};
        for (const auto& n : params)
            r.push_back(p.word(s, fmt::format("/points/{}/parameters/{}", i, token(n))));
        r.push_back(p.num(rep, "/rmse_m", 4));
        r.push_back(p.num(man, "/error_budget/predicted_rmse_m", 4));
        r.push_back(p.num(rep, "/nmad_m", 4));
        r.push_back(p.num(rep, "/bias_m", 4, "", true));
        r.push_back(p.num(rep, "/coverage", 3));
        r.push_back(p.num(man, "/density_pts_m2", 2));
        r.push_back(p.word(rep, "/quality_level"));
        double total = 0;
        std::string re;
        bool any = false;
        for (const char* st : {"simulate", "detect", "points", "dem", "compare"}) {
            const json* w = p.value(man, fmt::format("/stages/{}/wall_s", st));
            if (w && w->is_number()) total += w->get<double>(), any = true;
            const json* status = p.value(man, fmt::format("/stages/{}/status", st));
            if (status && status->is_string() && (*status == "reused" || *status == "cached"))
                re += (re.empty() ? "" : " ") + std::string(st);
        }
        r.push_back(any ? fmt::format("{:.1f}", total) : "n/a");
        r.push_back(re);
        rows.push_back(std::move(r));
    }
    p.add(table(header, rows, 1 + params.size()));
    p.note(
        "Each run's directory holds its own report.html. Run time is the sum of its stages' wall "
        "times (a re-used "
        "stage counts its original computation); <code>results.csv</code> has every column.");
    p.h2("Plots");
    for (const auto& n :
         params) {  // the plot files name the parameter with non-alphanumerics as '_'
        std::string file = n;
        for (char& c : file)
            if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
        p.figure("rmse_vs_" + file + ".png", "RMSEz against " + n);
    }
    p.figure("time_vs_rmse.png", "run time against RMSEz, and the Pareto front");
    p.write();
}

void write_replicate_page(const fs::path& dir) {
    const std::string r = "replicate_report.json";
    Page p(dir, "photongate replicate: " + dir.filename().string(), "");
    p.add("<p class=\"sub\">Real file <code>" + p.word(r, "/real/file") + "</code>: " +
          p.num(r, "/real/points", 0) + " points, LAS " + p.word(r, "/real/las_version") +
          " format " + p.num(r, "/real/point_format", 0) + ", CRS " + p.word(r, "/real/crs") +
          ", tile " + p.num(r, "/real/tile_area_m2", 0, "m²") + ".</p>\n");
    p.h2("Real against simulated");
    p.card("density, real", p.num(r, "/density_pts_m2/real", 3, "pts/m²"));
    p.card("density, simulated", p.num(r, "/density_pts_m2/simulated", 3, "pts/m²"));
    p.card("simulated / target", p.num(r, "/density_pts_m2/simulated_over_target", 3));
    p.card("sim DTM − real DTM, RMSEz", p.num(r, "/dem_difference/rmse_m", 3, "m"));
    p.card("… on open ground", p.num(r, "/dem_difference_open_ground/rmse_m", 3, "m"));
    p.card("C2C median, real → sim",
           p.num(r, "/cloud_to_cloud/real_to_simulated/median_m", 3, "m"));
    p.flush_cards();
    p.note("Density target: real × " + p.num(r, "/inferred_survey/density_scale", 2) + " = " +
           p.num(r, "/density_pts_m2/target", 3, "pts/m²") + ". Inferred survey: " +
           p.num(r, "/inferred_survey/flight_lines", 0) + " flight line(s), scan half-angle " +
           p.num(r, "/inferred_survey/scan_half_angle_deg", 1, "°") + ", speed " +
           p.num(r, "/inferred_survey/speed_mps", 1, "m/s") + ", heading " +
           p.num(r, "/inferred_survey/heading_deg", 1, "°") + ", pulse rate " +
           p.num(r, "/inferred_survey/prf_hz", 0, "Hz") + ", " +
           p.num(r, "/inferred_survey/pulses", 0) + " pulses.");
    std::vector<std::vector<std::string>> rows;
    const json* rn = p.value(r, "/return_number_fractions");
    for (size_t i = 0; rn && rn->is_array() && i < rn->size(); ++i) {
        const std::string k = fmt::format("/return_number_fractions/{}/", i);
        rows.push_back(
            {p.word(r, k + "return"), p.num(r, k + "real", 4), p.num(r, k + "simulated", 4)});
    }
    p.add(table({"return number", "real", "simulated"}, rows));
    p.figure("return_numbers.png", "return-number distribution");
    rows.clear();
    for (const char* dirn : {"real_to_simulated", "simulated_to_real"}) {
        const std::string k = fmt::format("/cloud_to_cloud/{}/", dirn);
        rows.push_back({dirn, p.num(r, k + "n", 0), p.num(r, k + "median_m", 3),
                        p.num(r, k + "mean_m", 3), p.num(r, k + "rmse_m", 3),
                        p.num(r, k + "p90_m", 3), p.num(r, k + "p95_m", 3)});
    }
    p.add(table({"cloud to cloud (3D nearest)", "points", "median (m)", "mean (m)", "RMS (m)",
                 "p90 (m)", "p95 (m)"},
                rows));
    p.figure("c2c_distance_cdf.png", "cloud-to-cloud distance distribution");
    p.h2("Simulated DTM against the real DTM");
    p.note(p.word(r, "/dem_difference_note"));
    rows = {{"whole tile", p.num(r, "/dem_difference/n_cells", 0),
             p.num(r, "/dem_difference/rmse_m", 4), p.num(r, "/dem_difference/bias_m", 4, "", true),
             p.num(r, "/dem_difference/nmad_m", 4)},
            {"open ground", p.num(r, "/dem_difference_open_ground/n_cells", 0),
             p.num(r, "/dem_difference_open_ground/rmse_m", 4),
             p.num(r, "/dem_difference_open_ground/bias_m", 4, "", true),
             p.num(r, "/dem_difference_open_ground/nmad_m", 4)}};
    p.add(table({"", "cells", "RMSEz (m)", "bias (m)", "NMAD (m)"}, rows));
    p.figure("sim/report/error_map.png", "simulated DTM − real DTM");
    p.note(
        "The simulated run is <code>sim/</code> (its own report.html has the error budget and "
        "stages).");
    p.write();
}

}  // namespace photongate::app
