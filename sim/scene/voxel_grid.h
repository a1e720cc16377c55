// A voxel grid of densities for a participating medium (DESIGN §4, "media"; docs/scene.md,
// "Voxel media"): nx × ny × nz cells, each homogeneous, that are unit cubes in grid
// coordinates g, an affine image of ENU:
//   p_enu = origin_enu + M·g,   g = M⁻¹·(p_enu − origin_enu),
// M's columns the ENU steps of one cell along i and j and one layer along k. A ray o + t·d is
// g(o) + t·M⁻¹d in grid space, so the cells it crosses and their parameter intervals come out
// of a 3D DDA there (Amanatides & Woo 1987) with t the same as in ENU.
// An HDF5 grid is laid out in ENU (M diagonal: exact). A GeoTIFF grid is in its raster's CRS,
// bands bottom-up; M is the secant of CRS → ENU across the grid, and the load fails when that
// affine fit is off by more than a tenth of a voxel anywhere on the grid's outline (a grid far
// larger than the curvature allows at its voxel size).
// Read-only after construction: thread-safe to share.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>
#include <limits>
#include <string>
#include <vector>

#include "sim/core/geodesy.h"
#include "sim/scene/mesh.h"

namespace photongate::sim {

class VoxelGrid {
  public:
    // values[(k·ny + j)·nx + i], each ≥ 0 and finite.
    VoxelGrid(int nx, int ny, int nz, const glm::dvec3& origin_enu, const glm::dmat3& enu_from_grid,
              std::vector<float> values);
    int nx() const { return n_[0]; }
    int ny() const { return n_[1]; }
    int nz() const { return n_[2]; }
    float value(int i, int j, int k) const { return values_[(size_t(k) * n_[1] + j) * n_[0] + i]; }
    // The value of the cell holding p (0 outside the grid).
    double at(const glm::dvec3& p_enu) const;
    // ENU axis-aligned bounds of the grid's parallelepiped.
    const glm::dvec3& lo_enu() const { return lo_; }
    const glm::dvec3& hi_enu() const { return hi_; }
    double cell_volume_m3() const { return cell_volume_; }
    // The grid's parallelepiped: origin_enu() + enu_from_grid()·g, g in [0, nx] × [0, ny] × [0,
    // nz].
    const glm::dvec3& origin_enu() const { return origin_; }
    const glm::dmat3& enu_from_grid() const { return enu_from_grid_; }
    double max_value() const { return max_; }
    // Σ value · cell volume (for leaf area density: the one-sided leaf area, m²).
    double integral() const { return integral_; }
    uint64_t nonzero_cells() const { return nonzero_; }

    // Calls fn(t_a, t_b, value) for each run of cells of one value > 0 that o + t·d crosses for
    // t in [t0, t1), in order of t (neighbouring cells of equal value come as one run).
    template <class F>
    void traverse(const glm::dvec3& o, const glm::dvec3& d, double t0, double t1, F&& fn) const;

  private:
    int n_[3];
    glm::dvec3 origin_, lo_, hi_;
    glm::dmat3 enu_from_grid_, grid_from_enu_;
    std::vector<float> values_;
    double cell_volume_ = 0.0, max_ = 0.0, integral_ = 0.0;
    uint64_t nonzero_ = 0;
};

// Where a voxel grid's values come from (a `voxels` medium's keys).
struct VoxelSource {
    std::filesystem::path path;
    std::string dataset;       // HDF5: the 3D dataset [k][j][i]; the GeoTIFF has one band per layer
    double voxel_m = 1.0;      // layer thickness
    double cell_m = 1.0;       // HDF5: the horizontal cell size (a GeoTIFF's is its geotransform's)
    glm::dvec3 min_enu{0.0};   // HDF5: the grid's lowest corner (west, south, bottom) in ENU
    double bottom_m = 0.0;     // GeoTIFF: height of band 1's bottom (the DEMs' heights' convention)
    double max_value = 1e308;  // values above are an error (e.g. LAD > 100 m²/m³)
    std::string what;          // "leaf area density (m²/m³)", for messages
};

// Reads a grid: HDF5 (.h5, .hdf5) or any GDAL raster. Nodata and NaN cells are 0; negative,
// infinite or too-large values, a missing file or dataset, a raster without CRS or
// geotransform, are InputErrors naming the file (and band or cell).
VoxelGrid load_voxel_grid(const VoxelSource& src, const LocalFrame& frame);

// The inside of a closed triangle mesh (ENU) as a grid of value 1 on cubes of voxel_m: a voxel
// is inside when its centre is, by the parity of the mesh's crossings of the vertical line
// through it (column centres nudged by 1e-6 of a voxel off the grid, so no line runs exactly
// along an edge of a mesh built on the same grid). A column with an odd number of crossings is
// an InputError naming `what` (the mesh is not closed), as is a mesh with nothing inside.
VoxelGrid voxelize_closed_mesh(const TriangleMesh& mesh, double voxel_m, const std::string& what);

// ---- inline ----

template <class F>
void VoxelGrid::traverse(const glm::dvec3& o, const glm::dvec3& d, double t0, double t1,
                         F&& fn) const {
    const glm::dvec3 go = grid_from_enu_ * (o - origin_), gd = grid_from_enu_ * d;
    double ta = t0, tb = t1;
    for (int a = 0; a < 3; ++a) {
        if (std::abs(gd[a]) < 1e-300) {
            if (go[a] < 0.0 || go[a] >= n_[a]) return;
            continue;
        }
        double lo = -go[a] / gd[a], hi = (n_[a] - go[a]) / gd[a];
        if (lo > hi) std::swap(lo, hi);
        ta = std::max(ta, lo), tb = std::min(tb, hi);
    }
    if (!(ta < tb)) return;
    constexpr double kInf = std::numeric_limits<double>::infinity();
    int cell[3], step[3];
    double t_next[3], t_delta[3];
    const glm::dvec3 p = go + ta * gd;
    for (int a = 0; a < 3; ++a) {
        cell[a] = std::clamp(int(std::floor(p[a])), 0, n_[a] - 1);
        if (gd[a] > 1e-300) {
            step[a] = 1, t_delta[a] = 1.0 / gd[a], t_next[a] = (cell[a] + 1 - go[a]) / gd[a];
        } else if (gd[a] < -1e-300) {
            step[a] = -1, t_delta[a] = -1.0 / gd[a], t_next[a] = (cell[a] - go[a]) / gd[a];
        } else {
            step[a] = 0, t_delta[a] = kInf, t_next[a] = kInf;
        }
    }
    double t = ta, run_t0 = ta;
    float run_v = 0.0f;
    for (;;) {
        const float v = value(cell[0], cell[1], cell[2]);
        if (v != run_v) {
            if (run_v > 0.0f && t > run_t0) fn(run_t0, t, double(run_v));
            run_v = v, run_t0 = t;
        }
        const int a = t_next[0] < t_next[1] ? (t_next[0] < t_next[2] ? 0 : 2)
                                            : (t_next[1] < t_next[2] ? 1 : 2);
        if (!(t_next[a] < tb)) {
            t = tb;
            break;
        }
        t = std::max(t, t_next[a]);
        cell[a] += step[a];
        if (cell[a] < 0 || cell[a] >= n_[a]) break;
        t_next[a] += t_delta[a];
    }
    if (run_v > 0.0f && t > run_t0) fn(run_t0, t, double(run_v));
}

}  // namespace photongate::sim
