#include "products/accuracy.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <stdexcept>

namespace photongate::products {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kNmadScale = 1.4826;  // 1 / Φ⁻¹(3/4): NMAD = σ for a normal distribution
constexpr double kDeg = std::numbers::pi / 180.0;

struct LevelBound {
    QualityLevel level;
    double rmse_m;
    double density_pts_m2;
};
// USGS Lidar Base Specification, Table 2 (non-vegetated vertical accuracy, ANPD).
constexpr LevelBound kLevels[] = {{QualityLevel::kQL0, 0.05, 8.0},
                                  {QualityLevel::kQL1, 0.10, 8.0},
                                  {QualityLevel::kQL2, 0.10, 2.0},
                                  {QualityLevel::kQL3, 0.20, 0.5}};

nlohmann::json number(double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

void put_stats(nlohmann::ordered_json& j, const ErrorStats& s) {
    j["bias_m"] = number(s.bias_m);
    j["std_m"] = number(s.std_m);
    j["rmse_m"] = number(s.rmse_m);
    j["mae_m"] = number(s.mae_m);
    j["nmad_m"] = number(s.nmad_m);
    j["p90_abs_m"] = number(s.p90_abs_m);
    j["p95_abs_m"] = number(s.p95_abs_m);
}

}  // namespace

QualityJudgement judge_quality_level(double rmse_m, std::optional<double> density_pts_m2) {
    QualityJudgement out;
    if (!std::isfinite(rmse_m)) {
        out.basis = "no RMSEz (no cells compared)";
        return out;
    }
    for (const LevelBound& b : kLevels) {
        if (rmse_m > b.rmse_m) continue;
        if (density_pts_m2 && *density_pts_m2 < b.density_pts_m2) continue;
        out.level = b.level;
        out.basis = density_pts_m2
                        ? fmt::format(
                              "RMSEz {:.4f} m <= {:.2f} m and density {:g} pts/m2 >= {:g} "
                              "pts/m2 (USGS Lidar Base Specification)",
                              rmse_m, b.rmse_m, *density_pts_m2, b.density_pts_m2)
                        : fmt::format(
                              "RMSEz only: {:.4f} m <= {:.2f} m; point density unknown, "
                              "not checked against {:g} pts/m2 (USGS Lidar Base "
                              "Specification)",
                              rmse_m, b.rmse_m, b.density_pts_m2);
        return out;
    }
    out.basis =
        density_pts_m2
            ? fmt::format(
                  "RMSEz {:.4f} m and density {:g} pts/m2 meet no level (QL3 needs "
                  "<= 0.20 m and >= 0.5 pts/m2)",
                  rmse_m, *density_pts_m2)
            : fmt::format("RMSEz only: {:.4f} m > 0.20 m (QL3); point density unknown", rmse_m);
    return out;
}

double percentile_sorted(std::span<const double> sorted, double p) {
    if (sorted.empty()) return kNan;
    const double h = double(sorted.size() - 1) * std::clamp(p, 0.0, 1.0);
    const size_t lo = size_t(std::floor(h));
    if (lo + 1 >= sorted.size()) return sorted.back();
    return sorted[lo] + (h - double(lo)) * (sorted[lo + 1] - sorted[lo]);
}

ErrorStats error_stats(std::vector<double> e) {
    ErrorStats s{};
    s.n_cells = int64_t(e.size());
    s.bias_m = s.std_m = s.rmse_m = s.mae_m = s.nmad_m = s.median_m = kNan;
    s.p90_abs_m = s.p95_abs_m = s.min_m = s.max_m = kNan;
    if (e.empty()) return s;
    const double n = double(e.size());
    double sum = 0, sum_abs = 0, sum_sq = 0;
    for (double v : e) {
        sum += v;
        sum_abs += std::abs(v);
        sum_sq += v * v;
    }
    s.bias_m = sum / n;
    s.mae_m = sum_abs / n;
    s.rmse_m = std::sqrt(sum_sq / n);
    if (e.size() >= 2) {
        double ss = 0;  // two-pass: no cancellation when the bias dominates
        for (double v : e) ss += (v - s.bias_m) * (v - s.bias_m);
        s.std_m = std::sqrt(ss / (n - 1));
    }
    std::sort(e.begin(), e.end());
    s.min_m = e.front();
    s.max_m = e.back();
    s.median_m = percentile_sorted(e, 0.5);
    std::vector<double> dev(e.size());
    for (size_t i = 0; i < e.size(); ++i) dev[i] = std::abs(e[i] - s.median_m);
    std::sort(dev.begin(), dev.end());
    s.nmad_m = kNmadScale * percentile_sorted(dev, 0.5);
    for (double& v : e) v = std::abs(v);
    std::sort(e.begin(), e.end());
    s.p90_abs_m = percentile_sorted(e, 0.90);
    s.p95_abs_m = percentile_sorted(e, 0.95);
    return s;
}

std::vector<double> horn_slope_rad(std::span<const double> z, int width, int height, double dx_m,
                                   double dy_m) {
    std::vector<double> slope(z.size(), kNan);
    auto at = [&](int c, int r) { return z[size_t(r) * size_t(width) + size_t(c)]; };
    for (int r = 1; r + 1 < height; ++r)
        for (int c = 1; c + 1 < width; ++c) {
            // a b c / d e f / g h i, row r − 1 on top.
            const double a = at(c - 1, r - 1), b = at(c, r - 1), cc = at(c + 1, r - 1);
            const double d = at(c - 1, r), e = at(c, r), f = at(c + 1, r);
            const double g = at(c - 1, r + 1), h = at(c, r + 1), i = at(c + 1, r + 1);
            if (!std::isfinite(a + b + cc + d + e + f + g + h + i)) continue;
            const double dzdx = ((cc + 2 * f + i) - (a + 2 * d + g)) / (8 * dx_m);
            const double dzdy = ((g + 2 * h + i) - (a + 2 * b + cc)) / (8 * dy_m);
            slope[size_t(r) * size_t(width) + size_t(c)] = std::atan(std::hypot(dzdx, dzdy));
        }
    return slope;
}

AccuracyReport compare_grids(std::span<const double> dem, std::span<const double> truth, int width,
                             int height, const AccuracyOptions& opt) {
    const size_t n = size_t(std::max(width, 0)) * size_t(std::max(height, 0));
    if (width <= 0 || height <= 0 || dem.size() != n || truth.size() != n)
        throw std::invalid_argument(
            fmt::format("compare_grids: grids of {} and {} cells for {} x {}", dem.size(),
                        truth.size(), width, height));
    if (!(opt.cell_dx_m > 0) || !(opt.cell_dy_m > 0))
        throw std::invalid_argument("compare_grids: cell size must be positive");
    std::vector<double> edges = opt.slope_edges_rad;
    if (edges.empty())
        for (double deg : {0.0, 5.0, 10.0, 20.0, 30.0, 90.0}) edges.push_back(deg * kDeg);
    if (edges.size() < 2 || !std::is_sorted(edges.begin(), edges.end()))
        throw std::invalid_argument("compare_grids: slope edges must be >= 2 increasing values");

    const std::vector<double> slope =
        horn_slope_rad(truth, width, height, opt.cell_dx_m, opt.cell_dy_m);
    const size_t n_classes = edges.size() - 1;
    std::vector<std::vector<double>> class_e(n_classes);
    std::vector<int64_t> class_truth(n_classes, 0);
    std::vector<double> all_e;
    AccuracyReport rep;
    for (size_t k = 0; k < n; ++k) {
        if (!std::isfinite(truth[k])) continue;
        ++rep.n_truth_cells;
        const bool both = std::isfinite(dem[k]);
        const double e = dem[k] - truth[k];
        if (both) all_e.push_back(e);
        int cls = -1;
        if (std::isfinite(slope[k]))
            for (size_t c = 0; c < n_classes; ++c)
                if (slope[k] >= edges[c] &&
                    (slope[k] < edges[c + 1] || (c + 1 == n_classes && slope[k] <= edges[c + 1]))) {
                    cls = int(c);
                    break;
                }
        if (cls < 0) {
            if (both) ++rep.n_cells_without_slope;
            continue;
        }
        ++class_truth[size_t(cls)];
        if (both) class_e[size_t(cls)].push_back(e);
    }
    rep.overall = error_stats(std::move(all_e));
    rep.coverage =
        rep.n_truth_cells ? double(rep.overall.n_cells) / double(rep.n_truth_cells) : kNan;
    for (size_t c = 0; c < n_classes; ++c) {
        SlopeClassStats sc;
        sc.min_rad = edges[c];
        sc.max_rad = edges[c + 1];
        sc.n_truth_cells = class_truth[c];
        sc.stats = error_stats(std::move(class_e[c]));
        sc.coverage = sc.n_truth_cells ? double(sc.stats.n_cells) / double(sc.n_truth_cells) : kNan;
        rep.slope_classes.push_back(std::move(sc));
    }
    rep.density_pts_m2 = opt.density_pts_m2;
    rep.quality = judge_quality_level(rep.overall.rmse_m, opt.density_pts_m2);
    return rep;
}

std::string AccuracyReport::to_json() const {
    nlohmann::ordered_json j;
    put_stats(j, overall);
    j["coverage"] = number(coverage);
    j["n_cells"] = overall.n_cells;
    j["quality_level"] = quality.level == QualityLevel::kNone
                             ? nlohmann::ordered_json()
                             : nlohmann::ordered_json(quality_level_name(quality.level));
    j["quality_level_basis"] = quality.basis;
    j["density_pts_m2"] =
        density_pts_m2 ? nlohmann::ordered_json(*density_pts_m2) : nlohmann::ordered_json();
    j["median_m"] = number(overall.median_m);
    j["min_m"] = number(overall.min_m);
    j["max_m"] = number(overall.max_m);
    j["n_truth_cells"] = n_truth_cells;
    j["n_cells_without_slope"] = n_cells_without_slope;
    j["percentile_method"] = "linear interpolation between order statistics (Hyndman-Fan type 7)";
    j["slope_method"] = "Horn 3x3 on the truth grid; cells without 8 valid neighbours unclassed";
    nlohmann::ordered_json classes = nlohmann::ordered_json::array();
    for (const SlopeClassStats& sc : slope_classes) {
        nlohmann::ordered_json c;
        c["min_deg"] = std::round(sc.min_rad / kDeg * 1e9) / 1e9;
        c["max_deg"] = std::round(sc.max_rad / kDeg * 1e9) / 1e9;
        c["n_cells"] = sc.stats.n_cells;
        c["n_truth_cells"] = sc.n_truth_cells;
        c["coverage"] = number(sc.coverage);
        put_stats(c, sc.stats);
        classes.push_back(std::move(c));
    }
    j["slope_classes"] = std::move(classes);
    return j.dump(2) + "\n";
}

}  // namespace photongate::products
