#include "apps/pipeline/replicate.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>

#include "apps/pipeline/pipeline.h"
#include "apps/pipeline/report_page.h"
#include "products/accuracy.h"
#include "products/compare_stage.h"
#include "products/dem.h"
#include "products/las_io.h"
#include "products/plot.h"
#include "products/point_cloud.h"
#include "products/raster_io_raster.h"
#include "products/raster_io_transform.h"
#include "sim/core/error.h"
#include "sim/core/geodesy.h"
#include "sim/core/log.h"
#include "sim/core/text_file.h"
#include "sim/core/units.h"
#include "sim/scene/crs.h"

namespace photongate::app {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

// The linear-mode waveform receiver of examples/detectors/linear_waveform.json, built in so the
// command needs no file from the source tree.
constexpr const char* kDefaultDetector = R"({
  "mode": "linear", "quantum_efficiency": 0.38, "dark_count_rate_hz": 1e6, "gain": 100,
  "excess_noise_k": 0.02, "impulse_response_fwhm_ns": 2.0, "thermal_noise_electrons": 600,
  "sample_period_ns": 1.0, "adc_bits": 12, "threshold_sigma": 5,
  "discriminator": "constant_fraction", "cfd_fraction": 0.5, "max_returns": 4,
  "min_return_separation_ns": 20, "seed": 1
})";

bool is_noise(const products::LasPoint& p) {
    return p.classification == 7 || p.classification == 18;
}

constexpr double kLeafReflectance = 0.45, kLeafTransmittance = 0.40;  // broadleaf at 1064 nm

// The scene's canopy from the real cloud, the way voxel-based leaf area density estimation does
// it (MacArthur & Horn 1969 per column; Béland et al. 2014 for voxels): columns wide enough to
// hold ~30 returns at the tile's point density (at least 2 DSM cells), profiles in 1 m layers of
// height above each cell's ground; voxels on the DSM's grid in 1 m layers of absolute height,
// leaves only in tall cells (DSM > 2 m above the DTM), from 2 m above their ground up to their DSM.
// In a column, each return in a tall cell weighs 1/(its pulse's number of returns) (the pulse's
// energy shared among them); returns less than 2 m above the DTM count as the ground's (the
// canopy-height-model convention: below that, ground and low vegetation are not told apart, and
// leaves there made the simulated ground filter take their volume returns for ground). From the top
// down, the energy entering layer k over the A_k tall cells that reach it is E_in·A_k/A_tall, the
// share of it that passes is P_k = (E_in·A_k/A_tall − E_k + ½)/(E_in·A_k/A_tall + ½) (half a
// return's energy added below: one return in the last layer a column's returns reach does not make
// it opaque), and LAD_k = −ln P_k · cos θ̄ / (G·Δz) on those cells, G = ½ (spherical leaves), θ̄ the
// mean scan angle, P_k at least 0.05. A column that
// stops nearly all its energy (ground share < 5 %) on a flat top (its tall cells' DSM within
// 0.25 m rms of a plane: a roof, not a crown) is solid: the DSM on its tall cells, a height field.
struct VoxelCanopy {
    products::Raster grid;  // the columns' grid in the working CRS (values unused)
    int layers = 0;
    double layer_m = 1.0, bottom_m = 0.0, column_m = 0.0, mean_cos_scan = 1.0;
    std::vector<float> lad;  // [layer][row][col], layer 0 at bottom_m
    products::Raster solid;  // the DSM over the solid columns' cells, NaN elsewhere
    uint64_t tall_cells = 0, voxel_columns = 0, solid_columns = 0, solid_cells = 0,
             nonzero_voxels = 0;
    double leaf_area_m2 = 0.0;

    double grid_cell_m2() const { return std::abs(grid.geotransform[1] * grid.geotransform[5]); }
    json report() const {
        return {{"column_m", column_m},
                {"layer_m", layer_m},
                {"layers", layers},
                {"bottom_m", bottom_m},
                {"tall_cells", tall_cells},
                {"voxel_columns", voxel_columns},
                {"nonzero_voxels", nonzero_voxels},
                {"solid_columns", solid_columns},
                {"leaf_area_m2", leaf_area_m2},
                {"mean_lai_over_tall_cells",
                 tall_cells ? json(leaf_area_m2 / (grid_cell_m2() * double(tall_cells))) : json()},
                {"mean_cos_scan_angle", mean_cos_scan},
                {"leaves",
                 {{"angle_distribution", "spherical"},
                  {"reflectance", kLeafReflectance},
                  {"transmittance", kLeafTransmittance}}},
                {"basis",
                 "cells > 2 m tall (DSM over DTM), statistics per column: leaf area density per 1 "
                 "m layer from the "
                 "returns' energy (1/number of returns each) passing each layer, P = (E_in - E_k + "
                 "1/2) / (E_in + 1/2), "
                 "LAD = -ln(P) cos(scan) / (G dz), G = 0.5, on the tall cells up to their DSM; "
                 "columns with < 5 % ground energy and a flat top (DSM within 0.25 m rms of a "
                 "plane) are solid (the DSM as a height field)"}};
    }
};

VoxelCanopy build_voxel_canopy(const std::vector<products::LasPoint>& points,
                               const products::Raster& dsm, const products::Raster& dtm) {
    constexpr double kReturnsPerColumn = 30, kTall_m = 2.0, kAboveGround_m = 2.0, kMinPass = 0.05,
                     kG = 0.5;
    constexpr double kRoofRms_m = 0.25;
    VoxelCanopy vc;
    const auto& gt = dsm.geotransform;
    const double res = std::abs(gt[1]);
    const int w = dsm.width, h = dsm.height;
    uint64_t valid = 0;
    for (double v : dsm.values) valid += std::isfinite(v);
    uint64_t n_points = 0;
    double cos_sum = 0.0;
    for (const auto& p : points)
        if (!is_noise(p)) ++n_points, cos_sum += std::cos(p.scan_angle_rad);
    vc.mean_cos_scan = n_points ? std::clamp(cos_sum / double(n_points), 0.2, 1.0) : 1.0;
    const double density = double(n_points) / std::max(1.0, double(valid) * res * res);
    const int f =
        std::max(2, int(std::ceil(std::sqrt(kReturnsPerColumn / std::max(density, 1e-6)) / res)));
    vc.column_m = f * res;
    // Voxels on the DSM's grid; the statistics per column of f × f cells.
    vc.grid.width = w, vc.grid.height = h, vc.grid.crs = dsm.crs, vc.grid.geotransform = gt;
    vc.solid = dsm;
    std::fill(vc.solid.values.begin(), vc.solid.values.end(), std::nan(""));
    const int cx = (w + f - 1) / f, cy = (h + f - 1) / f;
    const size_t n_col = size_t(cx) * cy, n_cell = size_t(w) * h;
    auto column_of = [&](size_t cell) {
        return size_t(int(cell / w) / f) * cx + int(cell % w) / f;
    };
    std::vector<char> tall(n_cell, 0);
    double z_lo = 1e300, z_hi = -1e300;
    for (size_t k = 0; k < n_cell; ++k)
        if (std::isfinite(dsm.values[k]) && std::isfinite(dtm.values[k]) &&
            dsm.values[k] - dtm.values[k] > kTall_m) {
            tall[k] = 1, ++vc.tall_cells;
            z_lo = std::min(z_lo, dtm.values[k] + kAboveGround_m),
            z_hi = std::max(z_hi, dsm.values[k]);
        }
    if (!vc.tall_cells) return vc;
    vc.bottom_m = std::floor(z_lo);
    // The grid spans the tile's relief plus its canopy in 1 m layers; beyond 300 (4 bytes a cell
    // each) the top is cut, and said.
    const int wanted = std::max(1, int(std::ceil(z_hi + 1.0 - vc.bottom_m)));
    vc.layers = std::min(wanted, 300);
    if (wanted > vc.layers)
        log::warn("replicate",
                  "the canopy grid needs {} layers of 1 m (relief and canopy); only the lowest 300 "
                  "are kept",
                  wanted);
    // The columns' profiles are in height above each cell's ground (on a slope a column's cells
    // stand at different heights), layer j covering [j, j + 1)·Δz above the DTM.
    double hag_max = 0.0;
    for (size_t k = 0; k < n_cell; ++k)
        if (tall[k]) hag_max = std::max(hag_max, dsm.values[k] - dtm.values[k]);
    const int nz = std::clamp(int(std::ceil(hag_max + 1.0)), 1, 300);
    auto layer_of = [&](double above_ground) {
        return std::clamp(int(std::floor(above_ground / vc.layer_m)), 0, nz - 1);
    };
    // Per column and layer: returns' energy in tall cells, and how many tall cells reach the layer.
    std::vector<double> energy(size_t(nz) * n_col, 0.0), ground_energy(n_col, 0.0);
    std::vector<uint32_t> reach(size_t(nz) * n_col, 0), tall_cells(n_col, 0), returns(n_col, 0);
    for (size_t k = 0; k < n_cell; ++k) {
        if (!tall[k]) continue;
        const size_t col = column_of(k);
        ++tall_cells[col];
        for (int z = 0; z <= layer_of(dsm.values[k] - dtm.values[k] + 0.5); ++z)
            ++reach[size_t(z) * n_col + col];
    }
    for (const auto& p : points) {
        if (is_noise(p)) continue;
        const int c = int(std::floor((p.x - gt[0]) / gt[1])),
                  r = int(std::floor((p.y - gt[3]) / gt[5]));
        if (c < 0 || r < 0 || c >= w || r >= h) continue;
        const size_t cell = size_t(r) * w + c;
        if (!tall[cell]) continue;
        const size_t col = column_of(cell);
        const int n_ret = std::max({1, int(p.number_of_returns), int(p.return_number)});
        ++returns[col];
        if (p.z - dtm.values[cell] < kAboveGround_m)
            ground_energy[col] += 1.0 / n_ret;
        else
            energy[size_t(layer_of(p.z - dtm.values[cell])) * n_col + col] += 1.0 / n_ret;
    }
    // How flat each column's tall cells are: the rms residual of their DSM about a least-squares
    // plane (a roof: centimetres; a crown's top: a metre and more).
    std::vector<double> plane_rms(n_col, 1e300);
    {
        // Sums in each column's own coordinates (cells from its corner, heights from its first
        // tall cell), so the normal equations stay well conditioned on any raster.
        std::vector<std::array<double, 10>> m(
            n_col, std::array<double, 10>{});  // Σ1 x y z xx xy yy xz yz zz
        std::vector<double> z0(n_col, std::nan(""));
        for (size_t k = 0; k < n_cell; ++k) {
            if (!tall[k]) continue;
            const size_t col = column_of(k);
            if (std::isnan(z0[col])) z0[col] = dsm.values[k];
            const double x = double(int(k % w) % f), y = double(int(k / w) % f),
                         z = dsm.values[k] - z0[col];
            auto& a = m[col];
            a[0] += 1, a[1] += x, a[2] += y, a[3] += z, a[4] += x * x, a[5] += x * y, a[6] += y * y,
                a[7] += x * z, a[8] += y * z, a[9] += z * z;
        }
        for (size_t col = 0; col < n_col; ++col) {
            const auto& a = m[col];
            if (a[0] < 4) continue;
            const glm::dmat3 n(a[0], a[1], a[2], a[1], a[4], a[5], a[2], a[5], a[6]);
            // A line of cells (or fewer than three off a line) fits no plane: not a roof.
            if (std::abs(glm::determinant(n)) < 1e-6 * a[0] * a[0] * a[0]) continue;
            const glm::dvec3 c =
                glm::inverse(n) * glm::dvec3(a[3], a[7], a[8]);  // z = c0 + c1 x + c2 y
            const double sse = a[9] - glm::dot(c, glm::dvec3(a[3], a[7], a[8]));
            plane_rms[col] = std::sqrt(std::max(0.0, sse) / a[0]);
        }
    }
    // Columns: solid, or a leaf area density profile from the top down, each layer's on the tall
    // cells that reach it (the energy entering them is their share of the column's).
    std::vector<char> solid_col(n_col, 0);
    std::vector<float> col_lad(size_t(nz) * n_col, 0.0f);
    for (size_t col = 0; col < n_col; ++col) {
        if (!tall_cells[col] || returns[col] < 3) continue;
        double e_in = ground_energy[col];
        for (int z = 0; z < nz; ++z) e_in += energy[size_t(z) * n_col + col];
        if (ground_energy[col] < 0.05 * e_in && plane_rms[col] < kRoofRms_m) {
            solid_col[col] = 1, ++vc.solid_columns;
            continue;
        }
        bool any = false;
        for (int z = nz - 1; z >= 0 && e_in > 0.0; --z) {
            const double e = energy[size_t(z) * n_col + col];
            const uint32_t a = reach[size_t(z) * n_col + col];
            if (e <= 0.0) continue;
            if (a == 0) {  // returns above every cell's DSM (the TIN under a crown's top points)
                e_in -= e;
                continue;
            }
            // Half a return's energy added below the layer (a continuity correction): the last
            // layer a column's returns reach does not read as opaque from one return.
            const double entering = e_in * double(a) / double(tall_cells[col]);
            const double pass = std::max(kMinPass, (entering - e + 0.5) / (entering + 0.5));
            col_lad[size_t(z) * n_col + col] =
                float(-std::log(pass) * vc.mean_cos_scan / (kG * vc.layer_m));
            e_in -= e;
            any = true;
        }
        vc.voxel_columns += any;
    }
    const int n_layers = vc.layers;
    vc.lad.assign(size_t(n_layers) * n_cell, 0.0f);
    for (size_t k = 0; k < n_cell; ++k) {
        if (!tall[k]) continue;
        const size_t col = column_of(k);
        if (solid_col[col]) {
            vc.solid.values[k] = dsm.values[k], ++vc.solid_cells;
            continue;
        }
        // The grid's absolute layers: each takes the profile at its middle's height above this
        // cell's ground, from 2 m above it up to the cell's DSM.
        for (int z = 0; z < n_layers; ++z) {
            const double mid = vc.bottom_m + (z + 0.5) * vc.layer_m;
            const double above = mid - dtm.values[k];
            if (above < kAboveGround_m || mid > dsm.values[k] + 0.5) continue;
            const float u = col_lad[size_t(layer_of(above)) * n_col + col];
            if (u <= 0.0f) continue;
            vc.lad[size_t(z) * n_cell + k] = u;
            vc.leaf_area_m2 += u * vc.layer_m * res * res;
            ++vc.nonzero_voxels;
        }
    }
    // The DEM geometry makes triangles from 2 x 2 blocks of cells with at least 3 valid: solid
    // cells that form none give no surface.
    bool any_block = false;
    for (int r = 0; r + 1 < h && !any_block; ++r)
        for (int c = 0; c + 1 < w && !any_block; ++c) {
            const size_t k = size_t(r) * w + c;
            any_block = int(std::isfinite(vc.solid.values[k])) +
                            int(std::isfinite(vc.solid.values[k + 1])) +
                            int(std::isfinite(vc.solid.values[k + w])) +
                            int(std::isfinite(vc.solid.values[k + w + 1])) >=
                        3;
        }
    if (!any_block) vc.solid_cells = 0;
    if (!vc.nonzero_voxels) vc.voxel_columns = 0;
    return vc;
}

struct Cloud {
    std::vector<products::LasPoint> points;  // working CRS, metres
    products::CrsInfo crs;
};

double percentile(std::vector<double> v, double p) {
    if (v.empty()) return std::nan("");
    std::sort(v.begin(), v.end());
    return products::percentile_sorted(v, p);
}

json distance_stats(const std::vector<double>& d) {
    std::vector<double> f;
    for (double x : d)
        if (std::isfinite(x)) f.push_back(x);
    if (f.empty()) return json{{"n", 0}};
    double s = 0, s2 = 0;
    for (double x : f) s += x, s2 += x * x;
    return json{{"n", f.size()},
                {"mean_m", s / f.size()},
                {"rmse_m", std::sqrt(s2 / f.size())},
                {"median_m", percentile(f, 0.5)},
                {"p90_m", percentile(f, 0.9)},
                {"p95_m", percentile(f, 0.95)}};
}

// The cell of `r` holding (x, y) in its CRS, or -1 outside the grid.
int64_t cell_of(const products::Raster& r, double x, double y) {
    const auto& gt = r.geotransform;
    const double fc = (x - gt[0]) / gt[1], fr = (y - gt[3]) / gt[5];
    if (!(fc >= 0 && fr >= 0 && fc < r.width && fr < r.height)) return -1;
    return int64_t(fr) * r.width + int64_t(fc);
}

// Cover of a DSM cell from its height above the DTM: open ground (< 0.5 m), low objects
// (0.5-2 m) and tall ones (> 2 m: the scene's canopy layer, trees and buildings alike).
enum class Cover { kNone, kOpen, kLow, kTall };
constexpr double kOpenMaxHeight_m = 0.5, kTallMinHeight_m = 2.0;

std::vector<Cover> covers(const products::Raster& dsm, const products::Raster& dtm_on_dsm) {
    std::vector<Cover> c(dsm.values.size(), Cover::kNone);
    for (size_t k = 0; k < c.size(); ++k) {
        const double h = dsm.values[k] - dtm_on_dsm.values[k];
        if (!std::isfinite(h)) continue;
        c[k] = h < kOpenMaxHeight_m    ? Cover::kOpen
               : h <= kTallMinHeight_m ? Cover::kLow
                                       : Cover::kTall;
    }
    return c;
}

// Least-squares velocity (east, north) of points against GPS time, if the times spread.
std::optional<glm::dvec2> velocity_from_gps(const std::vector<size_t>& idx,
                                            const std::vector<const products::LasPoint*>& sample,
                                            const std::vector<glm::dvec3>& enu) {
    if (idx.empty()) return std::nullopt;
    // Times relative to the first: adjusted standard GPS time (~1e8 s) squared would cancel.
    const double t0 = sample[idx[0]]->gps_time_s;
    double st = 0, st2 = 0, se = 0, sn = 0, ste = 0, stn = 0;
    for (size_t i : idx) {
        const double t = sample[i]->gps_time_s - t0;
        st += t, st2 += t * t, se += enu[i].x, sn += enu[i].y, ste += t * enu[i].x,
            stn += t * enu[i].y;
    }
    const double n = double(idx.size());
    const double var_t = st2 / n - (st / n) * (st / n);
    if (!(var_t > 1e-6)) return std::nullopt;
    const glm::dvec2 v((ste / n - st / n * se / n) / var_t, (stn / n - st / n * sn / n) / var_t);
    const double speed = glm::length(v);
    if (!(speed > 5 && speed < 400)) return std::nullopt;
    return v;
}

glm::dvec2 along_of(double heading) {
    return {std::sin(heading), std::cos(heading)};
}
glm::dvec2 right_of(double heading) {
    return {std::cos(heading), -std::sin(heading)};
}

// The nadir track and altitude of one flight line from its points' scan angles: a point at
// across-track position c (to the right of the heading) and height z, seen at scan angle θ, lies
// at c = c0 + s·(H − z)·tan θ. s is the file's sign convention (+1 is LAS's "positive to the
// right"; some producers store the opposite), so both are fitted and the one giving H above the
// points with the smaller residual kept. Usable when tan θ spreads, H is 50-6000 m above the
// points and its standard error is below 30 % of that.
struct NadirFit {
    bool ok = false;
    double c0_m = 0, altitude_m = 0, above_points_m = 0, se_altitude_m = 0, residual_m = 0;
    int sign = 1;
};

NadirFit fit_nadir(const std::vector<size_t>& idx,
                   const std::vector<const products::LasPoint*>& sample,
                   const std::vector<glm::dvec3>& enu, double heading) {
    const glm::dvec2 right = right_of(heading);
    NadirFit best;
    if (idx.size() < 20) return best;
    double zmean = 0;
    for (size_t i : idx) zmean += enu[i].z;
    zmean /= double(idx.size());
    for (int s : {1, -1}) {
        double sx = 0, sxx = 0, sy = 0, sxy = 0;
        const double n = double(idx.size());
        for (size_t i : idx) {
            const double t = std::tan(sample[i]->scan_angle_rad),
                         c = glm::dot(glm::dvec2(enu[i]), right);
            const double y = c + s * enu[i].z * t;
            sx += t, sxx += t * t, sy += y, sxy += t * y;
        }
        const double var_x = sxx / n - (sx / n) * (sx / n);
        if (!(var_x > 1e-8)) continue;
        const double b = (sxy / n - sx / n * sy / n) / var_x, c0 = sy / n - b * sx / n;
        double r2 = 0;
        for (size_t i : idx) {
            const double t = std::tan(sample[i]->scan_angle_rad),
                         c = glm::dot(glm::dvec2(enu[i]), right);
            const double e = c + s * enu[i].z * t - c0 - b * t;
            r2 += e * e;
        }
        NadirFit f;
        f.sign = s, f.c0_m = c0, f.altitude_m = s * b, f.above_points_m = f.altitude_m - zmean;
        f.residual_m = std::sqrt(r2 / std::max(1.0, n - 2));
        f.se_altitude_m = f.residual_m / std::sqrt(n * var_x);
        f.ok = f.above_points_m >= 50 && f.above_points_m <= 6000 &&
               f.se_altitude_m < 0.3 * f.above_points_m;
        if (f.ok && (!best.ok || f.residual_m < best.residual_m)) best = f;
    }
    return best;
}

struct Stats1 {
    size_t n = 0;
    double mean = 0, std = 0, rmse = 0, median = 0, nmad = 0, p05 = 0, p95 = 0, p95_abs = 0,
           max_abs = 0;
};

Stats1 stats_of(std::vector<double> v) {
    Stats1 s;
    s.n = v.size();
    if (v.empty()) return s;
    double sum = 0, s2 = 0, mx = 0;
    std::vector<double> a;
    for (double x : v)
        sum += x, s2 += x * x, mx = std::max(mx, std::abs(x)), a.push_back(std::abs(x));
    s.mean = sum / double(s.n);
    s.rmse = std::sqrt(s2 / double(s.n));
    s.std = std::sqrt(std::max(0.0, s2 / double(s.n) - s.mean * s.mean));
    std::sort(v.begin(), v.end());
    std::sort(a.begin(), a.end());
    s.median = products::percentile_sorted(v, 0.5);
    s.p05 = products::percentile_sorted(v, 0.05);
    s.p95 = products::percentile_sorted(v, 0.95);
    s.p95_abs = products::percentile_sorted(a, 0.95);
    s.max_abs = mx;
    std::vector<double> dev;
    for (double x : v) dev.push_back(std::abs(x - s.median));
    std::sort(dev.begin(), dev.end());
    s.nmad = 1.4826 * products::percentile_sorted(dev, 0.5);
    return s;
}

// Points of one class or cover over the tile: counts per m² of the tile, return numbers and
// heights above the real DTM.
json group_stats(const std::vector<const products::LasPoint*>& pts, double area_m2,
                 const products::Raster& dtm) {
    std::vector<double> rn(4, 0.0), h;
    double first = 0;
    for (const auto* p : pts) {
        rn[size_t(std::clamp<int>(p->return_number, 1, 4) - 1)] += 1;
        first += p->return_number <= 1;
        const int64_t k = cell_of(dtm, p->x, p->y);
        if (k >= 0 && std::isfinite(dtm.values[size_t(k)]))
            h.push_back(p->z - dtm.values[size_t(k)]);
    }
    const double n = double(pts.size());
    json fr = json::array();
    for (double x : rn) fr.push_back(n > 0 ? x / n : 0.0);
    const Stats1 s = stats_of(h);
    json hj =
        s.n ? json{{"mean_m", s.mean}, {"median_m", s.median}, {"p05_m", s.p05}, {"p95_m", s.p95}}
            : json();
    return json{{"points", pts.size()},
                {"density_pts_m2", area_m2 > 0 ? n / area_m2 : 0.0},
                {"first_return_density_pts_m2", area_m2 > 0 ? first / area_m2 : 0.0},
                {"return_number_fractions_1_2_3_4plus", fr},
                {"height_above_real_dtm", hj}};
}

// Points (not noise) whose cell of the DSM grid holds a valid DSM value: the tile.
std::vector<const products::LasPoint*> on_tile(const std::vector<products::LasPoint>& v,
                                               const products::Raster& dsm) {
    std::vector<const products::LasPoint*> o;
    for (const auto& p : v) {
        const int64_t k = cell_of(dsm, p.x, p.y);
        if (k >= 0 && std::isfinite(dsm.values[size_t(k)]) && !is_noise(p)) o.push_back(&p);
    }
    return o;
}

}  // namespace

std::string run_replicate(const ReplicateOptions& opt) {
    const fs::path& out = opt.output_dir;
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec) throw InputError(out.string(), "cannot create the output directory: " + ec.message());
    fs::remove(out / "replicate_report.json", ec);
    const std::string name = opt.las.string();
    // A supplied DTM is read at the end: check it now, not after the simulation.
    if (opt.truth_dtm && products::probe_raster(opt.truth_dtm->string()).crs.empty() &&
        opt.assume_crs.empty())
        throw UsageError(opt.truth_dtm->string() + " has no CRS; pass --assume-crs");

    // 1. The real cloud, in a metric working CRS.
    products::LasReader reader(opt.las);
    const products::LasHeader h = reader.header();
    products::CrsInfo crs = h.crs;
    if (crs.empty()) {
        if (opt.assume_crs.empty())
            throw UsageError(
                name + " has no CRS; pass --assume-crs EPSG:n (the CRS its coordinates are in)");
        crs = products::crs_from_definition(opt.assume_crs, "--assume-crs", "value");
    }
    Cloud real;
    real.points = reader.read_all();
    if (real.points.size() < 100)
        throw InputError(name, fmt::format("{} points: too few to replicate", real.points.size()));
    const double zscale = crs.vertical_unit_m > 0 ? crs.vertical_unit_m : 1.0;
    // Metric horizontally: keep the file's CRS, but drop a vertical part in other units once the
    // heights are converted to metres (else the files would say feet).
    const bool metric = crs.projected && crs.horizontal_unit == products::CrsUnit::kMetre &&
                        (zscale == 1.0 || crs.horizontal_epsg.has_value());
    glm::dvec3 lo(1e300), hi(-1e300);
    for (const auto& p : real.points)
        lo = glm::min(lo, glm::dvec3(p.x, p.y, p.z)), hi = glm::max(hi, glm::dvec3(p.x, p.y, p.z));
    const products::CrsToGeodetic to_geo(crs, name);
    const Geodetic centre = to_geo(0.5 * (lo + hi));
    if (metric) {
        real.crs = zscale == 1.0
                       ? crs
                       : products::crs_from_definition(fmt::format("EPSG:{}", *crs.horizontal_epsg),
                                                       "replicate", "working CRS");
        if (zscale != 1.0)
            for (auto& p : real.points) p.z *= zscale;
    } else {
        real.crs = products::crs_from_definition(
            fmt::format("EPSG:{}", sim::utm_epsg_for(centre.lat_rad, centre.lon_rad)), "replicate",
            "working CRS");
        const products::GeodeticToCrs to_utm(real.crs, "replicate working CRS");
        for (auto& p : real.points) {
            const glm::dvec3 q = to_utm(to_geo({p.x, p.y, p.z}));
            p.x = q.x, p.y = q.y, p.z = q.z;
        }
    }
    {
        products::LasWriteOptions w;
        w.version_minor = 4;
        w.point_format = 6;
        w.crs = real.crs.wkt;
        glm::dvec3 rlo(1e300), rhi(-1e300);
        for (const auto& p : real.points)
            rlo = glm::min(rlo, glm::dvec3(p.x, p.y, p.z)),
            rhi = glm::max(rhi, glm::dvec3(p.x, p.y, p.z));
        w.offset = glm::floor(0.5 * (rlo + rhi));  // ±2147 km at 1 mm steps either side
        w.gps_time_type = h.gps_time_type();
        products::LasWriter writer(out / "real.las", w);
        for (const auto& p : real.points) {
            products::LasPoint q = p;
            q.return_number = std::clamp<uint8_t>(q.return_number, 1, 15);
            q.number_of_returns =
                std::clamp<uint8_t>(std::max(q.number_of_returns, q.return_number), 1, 15);
            writer.write(q);
        }
        writer.finish();
    }
    log::info("replicate", "{}: {} points, working CRS {} ({})", name, real.points.size(),
              real.crs.epsg ? fmt::format("EPSG:{}", *real.crs.epsg) : std::string("from the file"),
              metric ? "the file's own" : "UTM of the centre");

    // 2. Truth surfaces.
    products::DemOptions d;
    d.input = out / "real.las";
    d.resolution = opt.resolution_m;
    d.method = products::DemMethod::kTin;
    d.output = out / "real_dtm.tif";
    const products::DemStats dtm_st = products::run_dem(d);
    d.output = out / "real_dsm.tif";
    d.dsm = true;
    d.max_fill_cells = 10;
    products::run_dem(d);
    const products::Raster dsm = products::read_raster((out / "real_dsm.tif").string());
    // Canopy: a voxel grid of leaf area density where the cloud shows vegetation, and a height
    // field where it shows solid objects (see VoxelCanopy).
    const products::Raster dtm_on_dsm =
        products::warp_to_grid(products::read_raster((out / "real_dtm.tif").string()), dsm);
    const VoxelCanopy canopy = build_voxel_canopy(real.points, dsm, dtm_on_dsm);
    // The leaf area density in tiles of at most 1 km (each tile is placed in the scene's ENU frame
    // as one affine grid, which the earth's curvature limits to about 2 km at 1 m voxels:
    // docs/scene.md); tiles without leaves are left out.
    std::vector<std::string> lad_tiles;
    if (canopy.voxel_columns) {
        const auto& g = canopy.grid;
        const int t = std::max(1, int(1000.0 / std::abs(g.geotransform[1])));
        const size_t plane = size_t(g.width) * g.height;
        for (int ty = 0; ty * t < g.height; ++ty)
            for (int tx = 0; tx * t < g.width; ++tx) {
                products::Raster tile;
                tile.width = std::min(t, g.width - tx * t),
                tile.height = std::min(t, g.height - ty * t);
                tile.crs = g.crs;
                tile.geotransform = g.geotransform;
                tile.geotransform[0] += tx * t * g.geotransform[1] + ty * t * g.geotransform[2];
                tile.geotransform[3] += tx * t * g.geotransform[4] + ty * t * g.geotransform[5];
                std::vector<float> v(size_t(canopy.layers) * tile.width * tile.height);
                bool any = false;
                for (int k = 0; k < canopy.layers; ++k)
                    for (int r = 0; r < tile.height; ++r)
                        for (int c = 0; c < tile.width; ++c) {
                            const float x = canopy.lad[size_t(k) * plane +
                                                       size_t(ty * t + r) * g.width + (tx * t + c)];
                            v[(size_t(k) * tile.height + r) * tile.width + c] = x;
                            any = any || x > 0.0f;
                        }
                if (!any) continue;
                const std::string name = fmt::format("real_canopy_lad_{}_{}.tif", tx, ty);
                products::write_geotiff_layers_f32(tile, canopy.layers, v, (out / name).string());
                lad_tiles.push_back(name);
            }
    }
    if (canopy.solid_cells)
        products::write_geotiff_f32(canopy.solid, (out / "real_canopy.tif").string());

    // 3-4. Scene origin and flight geometry, in the scene's ENU frame.
    double hsum = 0;
    size_t hn = 0;
    for (double v : dsm.values)
        if (std::isfinite(v)) hsum += v, ++hn;
    const auto& dgt = dsm.geotransform;
    const double cell_area_m2 = std::abs(dgt[1] * dgt[5] - dgt[2] * dgt[4]);
    const double tile_area_m2 = double(hn) * cell_area_m2;
    const products::CrsToGeodetic work_to_geo(real.crs, "replicate working CRS");
    glm::dvec2 wlo(1e300), whi(-1e300);
    for (const auto& p : real.points)
        wlo = glm::min(wlo, glm::dvec2(p.x, p.y)), whi = glm::max(whi, glm::dvec2(p.x, p.y));
    const Geodetic origin = [&] {
        Geodetic o = work_to_geo({0.5 * (wlo.x + whi.x), 0.5 * (wlo.y + whi.y), 0.0});
        o.h_m = hn ? hsum / double(hn) : 0.0;
        return o;
    }();
    const LocalFrame frame(origin);
    const size_t step = std::max<size_t>(1, real.points.size() / 50000);
    std::vector<glm::dvec3> enu;
    std::vector<const products::LasPoint*> sample;
    for (size_t i = 0; i < real.points.size(); i += step) {
        const auto& p = real.points[i];
        enu.push_back(frame.enu_from_geodetic(work_to_geo({p.x, p.y, p.z})));
        sample.push_back(&p);
    }
    const double density = products::first_return_density(real.points, dsm);
    if (!(density > 0))
        throw InputError(name, "no first returns over the tile: nothing to replicate");
    const double target_density = density * opt.density_scale;
    // Scan angles.
    std::vector<double> scan;
    for (const auto* p : sample) scan.push_back(std::abs(p->scan_angle_rad));
    const double scan_p99 = percentile(scan, 0.99);
    const bool has_scan = scan_p99 > 0.5 * kDegToRad;
    // Flight lines: point source ids holding >= 5 % of the points (the 6 largest).
    std::map<uint16_t, std::vector<size_t>> by_id;
    for (size_t i = 0; i < sample.size(); ++i) by_id[sample[i]->point_source_id].push_back(i);
    std::vector<std::pair<uint16_t, std::vector<size_t>>> groups;
    for (auto& [id, idx] : by_id)
        if (idx.size() >= 0.05 * sample.size()) groups.emplace_back(id, std::move(idx));
    std::sort(groups.begin(), groups.end(),
              [](const auto& a, const auto& b) { return a.second.size() > b.second.size(); });
    if (groups.size() > 6) groups.resize(6);
    const bool ids_are_lines = !groups.empty();
    // Heading and speed: GPS time along the largest line, else the tile's long axis at 60 m/s.
    double heading = 0, speed = 60.0;
    std::string heading_basis;
    if (ids_are_lines)
        if (const auto v = velocity_from_gps(groups[0].second, sample, enu)) {
            heading = std::atan2(v->x, v->y), speed = glm::length(*v);
            heading_basis =
                fmt::format("GPS time along point source {}: {:.1f} m/s", groups[0].first, speed);
        }
    if (heading_basis.empty()) {
        glm::dvec2 elo(1e300), ehi(-1e300);
        for (const auto& e : enu)
            elo = glm::min(elo, glm::dvec2(e)), ehi = glm::max(ehi, glm::dvec2(e));
        heading = (ehi.x - elo.x) >= (ehi.y - elo.y) ? kPi / 2 : 0.0;
        heading_basis = "no usable GPS time: along the tile's long axis, 60 m/s assumed";
    }
    auto extent = [&](double hd) {
        std::array<double, 4> e{1e300, -1e300, 1e300, -1e300};  // along lo, hi; across lo, hi
        for (const auto& p : enu) {
            const double a = glm::dot(glm::dvec2(p), along_of(hd)),
                         c = glm::dot(glm::dvec2(p), right_of(hd));
            e[0] = std::min(e[0], a), e[1] = std::max(e[1], a), e[2] = std::min(e[2], c),
            e[3] = std::max(e[3], c);
        }
        return e;
    };
    const double spacing = 1.0 / std::sqrt(std::max(1e-6, target_density));
    const double margin = std::max(10.0, 3 * spacing);  // along track, before and after the tile
    // The simulated lines: where the file's scan angles place each line's nadir track and altitude,
    // those; else strips that tile the extent across the heading exactly, one per line.
    struct SimLine {
        glm::dvec2 start;
        double altitude_m, heading_rad, speed_mps, length_m, ground_width_m;
        json basis;
    };
    std::vector<SimLine> sim_lines;
    double amplitude = 0;
    std::string geometry_basis;
    if (has_scan && ids_are_lines) {
        for (const auto& [id, idx] : groups) {
            const auto v = velocity_from_gps(idx, sample, enu);
            const double hd = v ? std::atan2(v->x, v->y) : heading,
                         sp = v ? glm::length(*v) : speed;
            const NadirFit f = fit_nadir(idx, sample, enu, hd);
            if (!f.ok) {
                sim_lines.clear();
                geometry_basis = fmt::format(
                    "scan angles of point source {} give no usable nadir track (see fit); ", id);
                break;
            }
            const auto e = extent(hd);
            double amp = 0;
            for (const auto& p : enu) {
                const double c = glm::dot(glm::dvec2(p), right_of(hd));
                amp = std::max(amp, std::abs(std::atan2(c - f.c0_m, f.altitude_m - p.z)));
            }
            amplitude = std::max(amplitude, amp);
            SimLine l;
            l.start = along_of(hd) * (e[0] - margin) + right_of(hd) * f.c0_m;
            l.altitude_m = f.altitude_m, l.heading_rad = hd, l.speed_mps = sp,
            l.length_m = e[1] - e[0] + 2 * margin;
            l.ground_width_m = 2 * f.above_points_m * std::tan(amp);
            l.basis = {{"point_source_id", id},
                       {"nadir_across_track_m", f.c0_m},
                       {"altitude_above_points_m", f.above_points_m},
                       {"altitude_se_m", f.se_altitude_m},
                       {"fit_residual_m", f.residual_m},
                       {"scan_angle_sign", f.sign > 0 ? "LAS convention (positive right)"
                                                      : "opposite of LAS (positive left)"},
                       {"heading_deg", hd / kDegToRad},
                       {"heading_basis", v ? "GPS time of this line" : "the largest line's"}};
            sim_lines.push_back(l);
        }
        if (!sim_lines.empty()) {
            amplitude = std::min(amplitude + 0.5 * kDegToRad, 60 * kDegToRad);
            geometry_basis =
                "each line's nadir track and altitude fitted to across-track position against "
                "tan(scan angle) "
                "(c = c0 + s (H - z) tan theta); scan amplitude: the widest angle at which a line "
                "sees the tile";
        }
    }
    int n_strips = 0;
    double strip = 0;
    if (sim_lines.empty()) {
        const double half_angle =
            has_scan ? std::clamp(scan_p99, 3 * kDegToRad, 30 * kDegToRad) : 15 * kDegToRad;
        const auto e = extent(heading);
        n_strips = std::clamp(int(groups.size()), 1, 6);
        strip = (e[3] - e[2]) / n_strips;
        const double altitude_above = std::clamp(0.5 * strip / std::tan(half_angle), 150.0, 2500.0);
        amplitude = std::atan(0.51 * strip / altitude_above);  // the swath is the strip (+2 %)
        for (int k = 0; k < n_strips; ++k) {
            SimLine l;
            l.start = along_of(heading) * (e[0] - margin) +
                      right_of(heading) * (e[2] + (k + 0.5) * strip);
            l.altitude_m = altitude_above, l.heading_rad = heading, l.speed_mps = speed,
            l.length_m = e[1] - e[0] + 2 * margin;
            l.ground_width_m = 1.02 * strip;
            l.basis = {{"strip", k}, {"heading_deg", heading / kDegToRad}};
            sim_lines.push_back(l);
        }
        geometry_basis += fmt::format(
            "{} strip(s) of {:.1f} m tiling the tile's extent across the heading ({}), altitude "
            "for a {:.1f} deg half-angle ({})",
            n_strips, strip,
            ids_are_lines ? "one per point source id holding >= 5 % of the points"
                          : "no point source id holds 5 % of the points",
            half_angle / kDegToRad,
            has_scan ? "99th percentile of |scan angle|"
                     : "no scan angles in the file: 15 deg assumed");
    }
    // A line of pulse rate P over a swath W on the ground gives P / (v W) per m²; the lines add
    // up over the tile. This first guess ignores missed returns and the swath's share off the tile:
    // a pilot run at a fraction of that rate measures the density reached, and the final rate is
    // rescaled by it (first-return density is proportional to the pulse rate).
    double inv = 0, line_time_s = 0;
    for (const auto& l : sim_lines)
        inv += 1.0 / (l.speed_mps * std::max(1.0, l.ground_width_m)),
            line_time_s += l.length_m / l.speed_mps;
    if (n_strips) inv = 1.0 / (speed * strip);  // strips side by side, not on top of each other
    const double prf_guess = target_density / inv;
    const double scan_rate = std::clamp(speed / (2 * spacing), 0.5, 400.0);
    auto denoise_radius = [](double first_return_density) {
        return std::clamp(std::sqrt(8.0 / (kPi * first_return_density)), 0.5, 20.0);
    };
    auto check_pulses = [&](double prf) {
        const double pulses = prf * line_time_s;
        if (prf < 1 || prf > 5e6)
            throw UsageError(fmt::format(
                "replicating {} needs a pulse rate of {:.0f} Hz, outside [1, 5e6]", name, prf));
        if (pulses > double(opt.max_pulses))
            throw UsageError(fmt::format(
                "replicating {} needs {:.0f} pulses (> --max-pulses {}); lower --density-scale",
                name, pulses, opt.max_pulses));
        return pulses;
    };

    json geometry =
        json::array({{{"type", "dem"}, {"path", "real_dtm.tif"}, {"material", "terrain"}}});
    if (canopy.solid_cells)
        geometry.push_back({{"type", "dem"}, {"path", "real_canopy.tif"}, {"material", "canopy"}});
    json media = json::array();
    for (const std::string& tile : lad_tiles)
        media.push_back({{"type", "voxels"},
                         {"leaf_area_density_m2_m3", tile},
                         {"voxel_m", canopy.layer_m},
                         {"bottom_m", canopy.bottom_m},
                         {"leaf_angle_distribution", "spherical"},
                         {"leaf_reflectance", kLeafReflectance},
                         {"leaf_transmittance", kLeafTransmittance}});
    json flight_lines = json::array();
    for (const auto& l : sim_lines)
        flight_lines.push_back({{"start_enu_m", {l.start.x, l.start.y, l.altitude_m}},
                                {"heading_deg", l.heading_rad / kDegToRad},
                                {"speed_mps", l.speed_mps},
                                {"length_m", l.length_m},
                                {"turn_s", 5}});
    auto scene_for = [&](double prf) {
        return json{
            {"scene",
             {{"origin",
               {{"lat_deg", origin.lat_rad / kDegToRad},
                {"lon_deg", origin.lon_rad / kDegToRad},
                {"h_m", origin.h_m}}},
              {"geometry", geometry},
              {"materials",
               {{"terrain", {{"brdf", "lambertian"}, {"reflectance", 0.3}}},
                {"canopy", {{"brdf", "lambertian"}, {"reflectance", 0.4}}}}},
              {"atmosphere", {{"extinction_per_m", 5e-5}}},
              {"media", media}}},
            {"instrument",
             {{"source",
               {{"wavelength_nm", 1064},
                {"pulse_energy_uj", 10},
                {"pulse_shape", "gaussian"},
                {"pulse_fwhm_ns", 3.0},
                {"beam_profile", "gaussian"},
                {"divergence_mrad", 0.3},
                {"prf_hz", prf}}},
              {"receiver",
               {{"aperture_diameter_m", 0.1},
                {"optics_transmission", 0.7},
                {"focal_plane", {{"rows", 1}, {"cols", 1}, {"ifov_urad", 400}}}}},
              {"gate", {{"mode", "range_tracking"}, {"window_ns", 400}, {"delta_ns", 0.5}}}}},
            {"platform",
             {{"flight_lines", flight_lines},
              {"mount",
               {{"type", "triangle"},
                {"amplitude_deg", amplitude / kDegToRad},
                {"scan_rate_hz", scan_rate}}}}},
            {"simulation",
             {{"photons_per_pulse", opt.photons_per_pulse},
              {"seed", opt.seed},
              {"max_bounces", 1}}}};
    };
    if (opt.detector) {
        fs::copy_file(*opt.detector, out / "detector.json", fs::copy_options::overwrite_existing,
                      ec);
        if (ec) throw InputError(opt.detector->string(), "cannot copy: " + ec.message());
    } else {
        write_text_atomic(out / "detector.json", std::string(kDefaultDetector) + "\n");
    }
    // Linear-mode false alarms (thermal noise crossing the threshold) land anywhere in the gate;
    // below the ground they would become the lowest points and pass the ground filter as pits.
    // A radius outlier filter removes them as a producer's noise classification does: R holds
    // 8 first returns of the target density on a surface, and a surface point with fewer than
    // 2 neighbours in R is rare (P(Poisson(8) < 2) = 0.3 %; 9 % at the tile's edge).
    auto pipeline_for = [&](const std::string& scene_file, double radius_m) {
        return json{
            {"scene", scene_file},
            {"detector", "detector.json"},
            {"points",
             {{"crs", real.crs.epsg ? fmt::format("EPSG:{}", *real.crs.epsg) : real.crs.wkt},
              {"denoise", {{"radius_m", radius_m}, {"min_neighbors", 2}}},
              {"ground", {{"cell_m", 1.0}, {"max_window_m", 20}, {"slope", 1.0}}}}},
            {"dem", {{"resolution_m", opt.resolution_m}, {"method", "tin"}}},
            {"compare", {{"truth", "real_dtm.tif"}}}};
    };
    auto simulate = [&](double prf, double density_aimed, const std::string& tag) {
        write_text_atomic(out / (tag + "_scene.json"), "// Written by photongate replicate from " +
                                                           name + "\n" + scene_for(prf).dump(2) +
                                                           "\n");
        write_text_atomic(
            out / (tag + "_pipeline.json"),
            pipeline_for(tag + "_scene.json", denoise_radius(density_aimed)).dump(2) + "\n");
        const Pipeline p = Pipeline::load(out / (tag + "_pipeline.json"), {}, std::nullopt);
        RunOptions ro;
        ro.output_dir = out / tag;
        ro.threads = opt.threads;
        ro.progress = opt.progress;
        ro.force = opt.force;
        ro.command_line = "photongate replicate " + name;
        return run_pipeline(p, ro);
    };

    // 5. Pilot, then the survey at the rescaled pulse rate.
    const double pilot_fraction = std::clamp(4000.0 / (target_density * tile_area_m2), 0.25, 1.0);
    const double pilot_prf = prf_guess * pilot_fraction;
    const double pilot_pulses = check_pulses(pilot_prf);
    log::info("replicate",
              "pilot: {} line(s), scan +-{:.1f} deg at {:.1f} Hz, PRF {:.0f} Hz ({:.0f} pulses)",
              sim_lines.size(), amplitude / kDegToRad, scan_rate, pilot_prf, pilot_pulses);
    simulate(pilot_prf, target_density * pilot_fraction, "pilot");
    double pilot_density = 0;
    {
        products::LasReader r(out / "pilot" / "points.las");
        pilot_density = products::first_return_density(r.read_all(), dsm);
    }
    if (!(pilot_density > 0))
        throw InputError(
            name,
            fmt::format("the pilot survey ({:.0f} pulses) gave no first returns over the tile",
                        pilot_pulses));
    const double prf = pilot_prf * target_density / pilot_density;
    const double pulses = check_pulses(prf);
    log::info("replicate",
              "pilot density {:.3f} pts/m2 for {:.3f} aimed at: PRF {:.0f} Hz ({:.0f} pulses) for "
              "{:.3f} pts/m2",
              pilot_density, target_density * pilot_fraction, prf, pulses, target_density);
    const RunSummary run = simulate(prf, target_density, "sim");
    fs::copy_file(out / "sim_scene.json", out / "scene.json", fs::copy_options::overwrite_existing,
                  ec);
    fs::copy_file(out / "sim_pipeline.json", out / "pipeline.json",
                  fs::copy_options::overwrite_existing, ec);

    // 6. Compare, over the tile (the real DSM's valid cells).
    Cloud simc;
    {
        products::LasReader r(out / "sim" / "points.las");
        simc.points = r.read_all();
    }
    const double sim_density = products::first_return_density(simc.points, dsm);
    const auto real_tile = on_tile(real.points, dsm), sim_tile = on_tile(simc.points, dsm);
    auto xyz = [](const std::vector<const products::LasPoint*>& v, size_t stride) {
        std::vector<glm::dvec3> o;
        for (size_t i = 0; i < v.size(); i += stride) o.push_back({v[i]->x, v[i]->y, v[i]->z});
        return o;
    };
    const auto real_xyz = xyz(real_tile, std::max<size_t>(1, real_tile.size() / 200000));
    const auto sim_xyz = xyz(sim_tile, std::max<size_t>(1, sim_tile.size() / 200000));
    const auto real_to_sim = products::kth_nearest_distance(sim_xyz, real_xyz, 1);
    const auto sim_to_real = products::kth_nearest_distance(real_xyz, sim_xyz, 1);
    auto fractions = [](const std::vector<const products::LasPoint*>& v) {
        std::vector<double> f(7, 0.0);
        for (const auto* p : v) f[size_t(std::clamp<int>(p->return_number, 1, 7) - 1)] += 1;
        for (double& x : f) x = v.empty() ? 0.0 : x / double(v.size());
        return f;
    };
    const auto rf = fractions(real_tile), sf = fractions(sim_tile);
    // Whether the real file's return numbers are a survey's: a file whose points carry return
    // numbers above their own number of returns (Topography: number_of_returns 1 everywhere,
    // return numbers to 4), or whose non-ground points are all first returns while its ground
    // points are mostly later ones, holds a selection of the returns (a thinned product); its
    // return-number fractions are that selection's and not comparable with a simulated survey.
    uint64_t above_count = 0, ground = 0, ground_later = 0, other = 0, other_later = 0;
    for (const auto* p : real_tile) {
        above_count += p->return_number > p->number_of_returns;
        if (p->classification == 2)
            ++ground, ground_later += p->return_number > 1;
        else
            ++other, other_later += p->return_number > 1;
    }
    const double n_tile_pts = double(std::max<size_t>(1, real_tile.size()));
    const double above_fraction = double(above_count) / n_tile_pts;
    const double ground_later_fraction = ground ? double(ground_later) / double(ground) : 0.0;
    const double other_later_fraction = other ? double(other_later) / double(other) : 0.0;
    const bool selected = ground >= 100 && other >= 100 && other_later_fraction < 1e-3 &&
                          ground_later_fraction > 0.05;
    const bool numbering_comparable = above_fraction < 0.01 && !selected;
    if (!numbering_comparable)
        log::warn("replicate",
                  "{}: the return numbers are not a survey's ({:.1f} % of the points above their "
                  "number of returns; later returns {:.1f} % of ground, {:.2f} % of other "
                  "points): return-number fractions are reported but not comparable",
                  name, 100 * above_fraction, 100 * ground_later_fraction,
                  100 * other_later_fraction);

    // Per class and per cover.
    const products::Raster real_dtm = products::read_raster((out / "real_dtm.tif").string());
    const std::vector<Cover> cover = covers(dsm, dtm_on_dsm);
    auto cover_of = [&](const products::LasPoint* p) {
        const int64_t k = cell_of(dsm, p->x, p->y);
        return k < 0 ? Cover::kNone : cover[size_t(k)];
    };
    double cover_area[4] = {0, 0, 0, 0};
    for (Cover c : cover) cover_area[int(c)] += cell_area_m2;
    struct Group {
        const char* name;
        std::function<bool(const products::LasPoint*)> in;
        bool by_class;
    };
    const std::vector<Group> class_groups = {
        {"ground (class 2)", [](const products::LasPoint* p) { return p->classification == 2; },
         true},
        {"buildings (class 6)", [](const products::LasPoint* p) { return p->classification == 6; },
         true},
        {"vegetation (classes 3-5)",
         [](const products::LasPoint* p) {
             return p->classification >= 3 && p->classification <= 5;
         },
         true},
        {"other classes (0, 1, 8+; not noise)",
         [](const products::LasPoint* p) { return p->classification < 2 || p->classification > 6; },
         true}};
    json per_class = json::array();
    for (const auto& g : class_groups) {
        std::vector<const products::LasPoint*> r, s;
        for (const auto* p : real_tile)
            if (g.in(p)) r.push_back(p);
        for (const auto* p : sim_tile)
            if (g.in(p)) s.push_back(p);
        per_class.push_back({{"class", g.name},
                             {"real", group_stats(r, tile_area_m2, real_dtm)},
                             {"simulated", group_stats(s, tile_area_m2, real_dtm)}});
    }
    json per_cover = json::array();
    const std::pair<Cover, const char*> cover_names[] = {
        {Cover::kOpen, "open (real DSM < 0.5 m above the real DTM)"},
        {Cover::kLow, "low (0.5-2 m)"},
        {Cover::kTall, "tall (> 2 m: the scene's canopy layer, trees and buildings)"},
        {Cover::kNone, "no real DTM under the DSM cell (outside the ground points' hull)"}};
    for (const auto& [c, label] : cover_names) {
        std::vector<const products::LasPoint*> r, s;
        for (const auto* p : real_tile)
            if (cover_of(p) == c) r.push_back(p);
        for (const auto* p : sim_tile)
            if (cover_of(p) == c) s.push_back(p);
        const double a = cover_area[int(c)];
        per_cover.push_back({{"cover", label},
                             {"area_m2", a},
                             {"real", group_stats(r, a, real_dtm)},
                             {"simulated", group_stats(s, a, real_dtm)}});
    }
    // Multiple returns (return number >= 2) per m²: over the tall cells, where the scene has its
    // voxel canopy (and solid height field), and elsewhere.
    double m_real[2] = {0, 0}, m_sim[2] = {0, 0};
    for (const auto* p : real_tile)
        if (p->return_number >= 2) m_real[cover_of(p) == Cover::kTall] += 1;
    for (const auto* p : sim_tile)
        if (p->return_number >= 2) m_sim[cover_of(p) == Cover::kTall] += 1;
    const double a_tall = cover_area[int(Cover::kTall)], a_else = tile_area_m2 - a_tall;
    const double d_total = (m_real[0] + m_real[1] - m_sim[0] - m_sim[1]) / tile_area_m2;
    const double d_tall = (m_real[1] - m_sim[1]) / tile_area_m2;
    json multi = {
        {"real_pts_m2", (m_real[0] + m_real[1]) / tile_area_m2},
        {"simulated_pts_m2", (m_sim[0] + m_sim[1]) / tile_area_m2},
        {"over_tall_cells",
         {{"area_m2", a_tall}, {"real_points", m_real[1]}, {"simulated_points", m_sim[1]}}},
        {"elsewhere",
         {{"area_m2", a_else}, {"real_points", m_real[0]}, {"simulated_points", m_sim[0]}}},
        {"difference_real_minus_simulated_pts_m2", d_total},
        {"difference_over_tall_cells_pts_m2", d_tall},
        {"share_of_difference_over_tall_cells",
         std::abs(d_total) > 0 ? json(d_tall / d_total) : json()},
        {"note",
         "second and later returns per m2 of the tile; over tall cells the scene has a voxel "
         "canopy "
         "of leaf area density estimated from the real returns (inferred_survey.canopy), elsewhere "
         "the difference comes from low objects, building edges and the real file's own return "
         "numbering"}};

    // The simulated DTM against the real one where the real ground is open: no real DSM cell
    // within 2 m stands 0.5 m or more above the real DTM (so neither TIN interpolates under or
    // beside an object there).
    json open_ground;
    {
        const products::Raster sim_dem = products::warp_to_grid(
            products::read_raster((out / "sim" / "dem.tif").string()), real_dtm);
        const products::Raster dsm_on_dtm = products::warp_to_grid(dsm, real_dtm);
        const int w = real_dtm.width, hgt = real_dtm.height;
        const int rad = int(std::ceil(2.0 / std::abs(real_dtm.geotransform[1]) - 1e-9));
        std::vector<uint8_t> blocked(real_dtm.values.size(), 0);
        for (size_t k = 0; k < blocked.size(); ++k) {
            const double hh = dsm_on_dtm.values[k] - real_dtm.values[k];
            blocked[k] = !(hh < kOpenMaxHeight_m);
        }
        std::vector<double> e;
        size_t n_open = 0;
        for (int r = 0; r < hgt; ++r)
            for (int c = 0; c < w; ++c) {
                const size_t k = size_t(r) * w + c;
                if (!std::isfinite(real_dtm.values[k])) continue;
                bool open = true;
                for (int dr = -rad; dr <= rad && open; ++dr)
                    for (int dc = -rad; dc <= rad && open; ++dc) {
                        const int rr = r + dr, cc = c + dc;
                        open = rr >= 0 && cc >= 0 && rr < hgt && cc < w &&
                               !blocked[size_t(rr) * w + cc];
                    }
                if (!open) continue;
                ++n_open;
                if (std::isfinite(sim_dem.values[k]))
                    e.push_back(sim_dem.values[k] - real_dtm.values[k]);
            }
        const Stats1 s = stats_of(e);
        open_ground = {{"definition", fmt::format("real DTM cells with no real DSM cell within {} "
                                                  "cell(s) ({:.1f} m) standing {:.1f} m or "
                                                  "more above the real DTM (nor nodata)",
                                                  rad, rad * std::abs(real_dtm.geotransform[1]),
                                                  kOpenMaxHeight_m)},
                       {"open_cells", n_open},
                       {"n_cells", s.n},
                       {"coverage", n_open ? double(s.n) / double(n_open) : 0.0},
                       {"share_of_tile",
                        hn ? double(n_open) / double(std::count_if(
                                                  real_dtm.values.begin(), real_dtm.values.end(),
                                                  [](double v) { return std::isfinite(v); }))
                           : 0.0}};
        if (s.n)
            open_ground.update({{"bias_m", s.mean},
                                {"std_m", s.std},
                                {"rmse_m", s.rmse},
                                {"median_m", s.median},
                                {"nmad_m", s.nmad},
                                {"p95_abs_m", s.p95_abs},
                                {"max_abs_m", s.max_abs}});
    }

    std::optional<json> given;
    if (opt.truth_dtm) {
        products::Raster t = products::read_raster(opt.truth_dtm->string());
        if (t.crs.empty()) {
            if (opt.assume_crs.empty())
                throw UsageError(opt.truth_dtm->string() + " has no CRS; pass --assume-crs");
            t.crs = products::crs_from_definition(opt.assume_crs, "--assume-crs", "value");
        }
        products::write_geotiff_f32(t, (out / "given_dtm.tif").string());
        const auto res = products::run_compare(
            {out / "real_dtm.tif", out / "given_dtm.tif", out / "real_vs_given_dtm", std::nullopt});
        given = json::parse(res.report_json);
    }

    json rep;
    rep["real"] = {{"file", name},
                   {"points", real.points.size()},
                   {"las_version", fmt::format("{}.{}", h.version_major, h.version_minor)},
                   {"point_format", h.point_format},
                   {"crs", crs.epsg ? json(fmt::format("EPSG:{}", *crs.epsg)) : json(crs.wkt)},
                   {"crs_assumed", h.crs.empty()},
                   {"working_crs", real.crs.epsg ? json(fmt::format("EPSG:{}", *real.crs.epsg))
                                                 : json(real.crs.wkt)},
                   {"ground_points_in_dtm", dtm_st.points_used},
                   {"tile_area_m2", tile_area_m2}};
    json lines_j = json::array();
    for (const auto& l : sim_lines) {
        json b = l.basis;
        b["altitude_m"] = l.altitude_m, b["speed_mps"] = l.speed_mps, b["length_m"] = l.length_m,
        b["ground_swath_m"] = l.ground_width_m;
        lines_j.push_back(b);
    }
    rep["inferred_survey"] = {
        {"first_return_density_pts_m2", density},
        {"scan_half_angle_deg", amplitude / kDegToRad},
        {"scan_angles_in_file", has_scan},
        {"flight_lines", sim_lines.size()},
        {"geometry_basis", geometry_basis},
        {"lines", lines_j},
        {"canopy", canopy.report()},
        {"heading_deg", heading / kDegToRad},
        {"speed_mps", speed},
        {"heading_basis", heading_basis},
        {"scan_rate_hz", scan_rate},
        {"prf_first_guess_hz", prf_guess},
        {"pilot",
         {{"prf_hz", pilot_prf},
          {"pulses", uint64_t(pilot_pulses)},
          {"fraction_of_target", pilot_fraction},
          {"first_return_density_pts_m2", pilot_density},
          {"basis",
           "a pilot survey at a fraction of the first-guess rate measures the first-return "
           "density it reaches over the tile (misses, returns below threshold, swath off the "
           "tile); the final rate is rescaled by target / reached"}}},
        {"prf_hz", prf},
        {"pulses", uint64_t(pulses)},
        {"detection_probability_basis",
         "the simulated receiver's own (10 uJ, 0.1 m aperture, the detector file); "
         "the pulse rate absorbs what it misses"},
        {"noise_filter",
         {{"radius_m", denoise_radius(target_density)},
          {"min_neighbors", 2},
          {"basis", "radius holding 8 first returns of the aimed density on a surface"}}},
        {"density_scale", opt.density_scale}};
    rep["density_pts_m2"] = {{"real", density},
                             {"simulated", sim_density},
                             {"simulated_over_real", sim_density / density},
                             {"target", target_density},
                             {"simulated_over_target", sim_density / target_density}};
    json rn = json::array();
    for (size_t i = 0; i < rf.size(); ++i)
        rn.push_back({{"return", i + 1}, {"real", rf[i]}, {"simulated", sf[i]}});
    rep["return_number_fractions"] = rn;
    rep["return_numbering"] = {
        {"comparable", numbering_comparable},
        {"real_points_above_their_number_of_returns", above_fraction},
        {"real_ground_later_returns", ground_later_fraction},
        {"real_other_later_returns", other_later_fraction},
        {"basis",
         "the real return numbers are a survey's unless more than 1 % of the points carry a "
         "return number above their number of returns, or the non-ground points (at least 100) "
         "are all first returns (< 0.1 % later) while more than 5 % of the ground points are "
         "later returns (a product that kept first returns and ground only)"}};
    rep["per_class"] = per_class;
    rep["per_cover"] = per_cover;
    rep["multiple_returns"] = multi;
    rep["cloud_to_cloud"] = {{"real_to_simulated", distance_stats(real_to_sim)},
                             {"simulated_to_real", distance_stats(sim_to_real)}};
    rep["dem_difference"] = run.report_json ? json::parse(*run.report_json) : json();
    rep["dem_difference_note"] =
        "simulated DTM (sim/dem.tif) against the real DTM (real_dtm.tif) over the whole tile; the "
        "same numbers as "
        "photongate compare sim/dem.tif --truth real_dtm.tif";
    rep["dem_difference_open_ground"] = open_ground;
    if (given) rep["real_dtm_vs_given_dtm"] = *given;

    // Plots.
    {
        products::PlotSpec s;
        s.title = "return-number distribution: real vs simulated";
        s.x_label = "return number";
        s.y_label = "fraction of points";
        products::PlotSeries a, b;
        a.label = "real", b.label = "simulated";
        for (size_t i = 0; i < rf.size(); ++i)
            a.x.push_back(double(i + 1)), a.y.push_back(rf[i]), b.x.push_back(double(i + 1)),
                b.y.push_back(sf[i]);
        s.series = {a, b};
        products::render_plot(s).save_all(out / "return_numbers", opt.figures);
    }
    {
        products::PlotSpec s;
        s.title = "cloud-to-cloud distance (3D nearest neighbour)";
        s.x_label = "distance (m)";
        s.y_label = "fraction of points within";
        s.log_x = true;
        for (const auto& [label, dist] :
             {std::pair{"real to simulated", &real_to_sim}, {"simulated to real", &sim_to_real}}) {
            std::vector<double> v;
            for (double x : *dist)
                if (std::isfinite(x)) v.push_back(std::max(x, 1e-3));
            std::sort(v.begin(), v.end());
            products::PlotSeries c;
            c.label = label;
            c.markers = false;
            const size_t n = v.size();
            for (size_t k = 0; k < 200 && n; ++k) {
                const size_t i = std::min(n - 1, k * n / 200);
                c.x.push_back(v[i]), c.y.push_back(double(i + 1) / double(n));
            }
            s.series.push_back(c);
        }
        products::render_plot(s).save_all(out / "c2c_distance_cdf", opt.figures);
    }
    const std::string text = rep.dump(2) + "\n";
    write_text_atomic(out / "replicate_report.json", text);
    write_replicate_page(out);
    return text;
}

}  // namespace photongate::app
