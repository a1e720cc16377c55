#include "sim/scene/voxel_grid.h"

#include <fmt/format.h>

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include "sim/core/check.h"
#include "sim/core/error.h"
#include "sim/core/h5.h"
#include "sim/core/units.h"
#include "sim/scene/gdal_support.h"

namespace photongate::sim {

VoxelGrid::VoxelGrid(int nx, int ny, int nz, const glm::dvec3& origin_enu,
                     const glm::dmat3& enu_from_grid, std::vector<float> values)
    : n_{nx, ny, nz},
      origin_(origin_enu),
      enu_from_grid_(enu_from_grid),
      values_(std::move(values)) {
    PG_CHECK(nx > 0 && ny > 0 && nz > 0 && values_.size() == size_t(nx) * size_t(ny) * size_t(nz));
    cell_volume_ = std::abs(glm::determinant(enu_from_grid_));
    PG_CHECK(cell_volume_ > 0.0);
    grid_from_enu_ = glm::inverse(enu_from_grid_);
    lo_ = glm::dvec3(std::numeric_limits<double>::infinity()), hi_ = -lo_;
    for (int c = 0; c < 8; ++c) {
        const glm::dvec3 g((c & 1) ? nx : 0, (c & 2) ? ny : 0, (c & 4) ? nz : 0);
        const glm::dvec3 p = origin_ + enu_from_grid_ * g;
        lo_ = glm::min(lo_, p), hi_ = glm::max(hi_, p);
    }
    double sum = 0.0;
    for (const float v : values_) {
        PG_CHECK(v >= 0.0f && std::isfinite(v));
        sum += v;
        max_ = std::max(max_, double(v));
        nonzero_ += v > 0.0f;
    }
    integral_ = sum * cell_volume_;
}

double VoxelGrid::at(const glm::dvec3& p_enu) const {
    const glm::dvec3 g = grid_from_enu_ * (p_enu - origin_);
    int c[3];
    for (int a = 0; a < 3; ++a) {
        if (!(g[a] >= 0.0 && g[a] < n_[a])) return 0.0;
        c[a] = std::min(int(g[a]), n_[a] - 1);
    }
    return value(c[0], c[1], c[2]);
}

namespace {

constexpr uint64_t kMaxCells = uint64_t{1} << 30;  // 4 GiB of float32

// One checked value: nodata → 0; negative, infinite or above the limit → an error.
template <class Where>
float checked(double v, bool nodata, const VoxelSource& src, Where&& where) {
    if (nodata) return 0.0f;
    if (!(v >= 0.0) || v > src.max_value)
        throw InputError(src.path.string(), fmt::format("{}: {} = {} is outside [0, {}]", where(),
                                                        src.what, v, src.max_value));
    return float(v);
}

VoxelGrid load_hdf5(const VoxelSource& src) {
    const std::string file = src.path.string();
    const h5::File f = h5::File::open(src.path);
    if (!f.exists(src.dataset))
        throw InputError(
            file, fmt::format("no dataset '{}' (expected a 3D float dataset [layer][north][east])",
                              src.dataset));
    const std::vector<uint64_t> dims = f.dims(src.dataset);
    if (dims.size() != 3 || dims[0] == 0 || dims[1] == 0 || dims[2] == 0)
        throw InputError(
            file,
            fmt::format(
                "dataset '{}' has {} dimensions; expected 3 ([layer][north][east]), none empty",
                src.dataset, dims.size()));
    if (dims[0] > kMaxCells || dims[1] > kMaxCells || dims[2] > kMaxCells ||
        dims[0] * dims[1] > kMaxCells || dims[0] * dims[1] * dims[2] > kMaxCells)
        throw InputError(
            file, fmt::format("dataset '{}' of {} x {} x {} cells is too large (limit {} cells)",
                              src.dataset, dims[0], dims[1], dims[2], kMaxCells));
    std::vector<float> v = f.read<float>(src.dataset);
    const int nz = int(dims[0]), ny = int(dims[1]), nx = int(dims[2]);
    for (size_t c = 0; c < v.size(); ++c)
        v[c] = checked(v[c], std::isnan(v[c]), src, [&] {
            return fmt::format("{}[{}][{}][{}]", src.dataset, c / (size_t(nx) * ny), (c / nx) % ny,
                               c % nx);
        });
    const double h = src.cell_m, s = src.voxel_m;
    return VoxelGrid(nx, ny, nz, src.min_enu, glm::dmat3(h, 0, 0, 0, h, 0, 0, 0, s), std::move(v));
}

VoxelGrid load_raster(const VoxelSource& src, const LocalFrame& frame) {
    const std::string file = src.path.string();
    gdal::init();
    gdal::ErrorScope error_scope;
    const gdal::DatasetPtr ds = gdal::open_raster(file);
    const int nx = ds->GetRasterXSize(), ny = ds->GetRasterYSize(), nz = ds->GetRasterCount();
    if (nz < 1) throw InputError(file, "raster has no bands (one band per layer expected)");
    if (uint64_t(nx) * uint64_t(ny) * uint64_t(nz) > kMaxCells)
        throw InputError(file, fmt::format("{} x {} x {} cells is too large (limit {} cells)", nx,
                                           ny, nz, kMaxCells));
    double gt[6];
    if (ds->GetGeoTransform(gt) != CE_None) throw InputError(file, "raster has no geotransform");
    if (!(std::isfinite(gt[1] * gt[5] - gt[2] * gt[4]) && gt[1] * gt[5] - gt[2] * gt[4] != 0.0))
        throw InputError(file, fmt::format("geotransform [{}, {}, {}, {}, {}, {}] is singular",
                                           gt[0], gt[1], gt[2], gt[3], gt[4], gt[5]));
    const OGRSpatialReference* file_srs = ds->GetSpatialRef();
    if (!file_srs || file_srs->IsEmpty())
        throw InputError(
            file,
            fmt::format("raster has no CRS; assign one with e.g. gdal_edit.py -a_srs EPSG:32617 {}",
                        src.path.filename().string()));
    OGRSpatialReference raster_srs(*file_srs);
    if (raster_srs.IsCompound() && raster_srs.StripVertical() != OGRERR_NONE)
        throw ExternalError("gdal", "OGRSpatialReference::StripVertical",
                            fmt::format("{}: {}", file, gdal::message()));
    raster_srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    const gdal::TransformPtr to_geo = gdal::make_transform(
        raster_srs, gdal::wgs84_geographic(), file, "from the raster CRS to WGS84 geographic");
    // Grid coordinates (column, row, layer) → ENU through the CRS, point by point.
    auto enu_of = [&](const glm::dvec3& g) {
        double x = gt[0] + g.x * gt[1] + g.y * gt[2], y = gt[3] + g.x * gt[4] + g.y * gt[5];
        double z = src.bottom_m + g.z * src.voxel_m;
        if (!to_geo->Transform(1, &x, &y, &z) || !std::isfinite(x) || !std::isfinite(y))
            throw InputError(
                file,
                fmt::format("grid point (column {}, row {}) cannot be transformed to WGS84: {}",
                            g.x, g.y, gdal::message()));
        return frame.enu_from_geodetic({y * kDegToRad, x * kDegToRad, z});
    };
    // The secant across the grid through its centre, then the fit checked on its outline.
    const glm::dvec3 n(nx, ny, nz), c = 0.5 * n;
    glm::dmat3 m;
    for (int a = 0; a < 3; ++a) {
        glm::dvec3 g0 = c, g1 = c;
        g0[a] = 0.0, g1[a] = n[a];
        m[a] = (enu_of(g1) - enu_of(g0)) / n[a];
    }
    glm::dvec3 origin = enu_of(c) - m * c;
    const double cell = std::min({glm::length(m[0]), glm::length(m[1]), glm::length(m[2])});
    // The residual (the earth's curvature, the projection's scale change) is zero at the centre
    // and largest at the corners: the origin moves by the middle of its range, halving the worst.
    std::vector<glm::dvec3> probes, residual;
    for (int k = 0; k <= 2; ++k)
        for (int j = 0; j <= 4; ++j)
            for (int i = 0; i <= 4; ++i) {
                probes.emplace_back(0.25 * i * nx, 0.25 * j * ny, 0.5 * k * nz);
                residual.push_back(enu_of(probes.back()) - (origin + m * probes.back()));
            }
    glm::dvec3 r_lo(std::numeric_limits<double>::infinity()), r_hi = -r_lo;
    for (const glm::dvec3& r : residual) r_lo = glm::min(r_lo, r), r_hi = glm::max(r_hi, r);
    origin += 0.5 * (r_lo + r_hi);
    double worst = 0.0;
    for (const glm::dvec3& r : residual)
        worst = std::max(worst, glm::length(r - 0.5 * (r_lo + r_hi)));
    if (worst > 0.1 * cell)
        throw InputError(
            file,
            fmt::format(
                "the grid ({} x {} cells of {:.3g} m) is too large to be one affine grid in the "
                "scene's ENU frame: {:.3g} m off at its outline, more than a tenth of a voxel; "
                "split it into smaller tiles",
                nx, ny, cell, worst));
    std::vector<float> v(size_t(nx) * ny * nz);
    std::vector<double> row(size_t(nx) * ny);
    for (int k = 0; k < nz; ++k) {
        GDALRasterBand* band = ds->GetRasterBand(k + 1);
        if (!band)
            throw ExternalError("gdal", fmt::format("GDALDataset::GetRasterBand({})", k + 1), file);
        const gdal::NodataTest nodata(*band);
        int has_scale = FALSE, has_offset = FALSE;
        const double scale = band->GetScale(&has_scale), offset = band->GetOffset(&has_offset);
        CPLErrorReset();
        if (band->RasterIO(GF_Read, 0, 0, nx, ny, row.data(), nx, ny, GDT_Float64, 0, 0, nullptr) !=
            CE_None)
            throw InputError(file, fmt::format("band {}: GDALRasterBand::RasterIO failed: {}",
                                               k + 1, gdal::message()));
        for (size_t q = 0; q < row.size(); ++q) {
            const bool none = std::isnan(row[q]) || (std::isfinite(row[q]) && nodata(row[q]));
            const double value = row[q] * (has_scale ? scale : 1.0) + (has_offset ? offset : 0.0);
            v[size_t(k) * row.size() + q] = checked(value, none, src, [&] {
                return fmt::format("band {}, row {}, column {}", k + 1, q / nx, q % nx);
            });
        }
    }
    return VoxelGrid(nx, ny, nz, origin, m, std::move(v));
}

}  // namespace

VoxelGrid load_voxel_grid(const VoxelSource& src, const LocalFrame& frame) {
    const std::string ext = src.path.extension().string();
    if (ext == ".h5" || ext == ".hdf5") return load_hdf5(src);
    return load_raster(src, frame);
}

VoxelGrid voxelize_closed_mesh(const TriangleMesh& mesh, double voxel_m, const std::string& what) {
    PG_CHECK(voxel_m > 0.0);
    glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi = -lo;
    for (const glm::dvec3& v : mesh.vertices_enu) lo = glm::min(lo, v), hi = glm::max(hi, v);
    if (!(hi.x > lo.x && hi.y > lo.y && hi.z > lo.z))
        throw InputError(what, "the mesh encloses no volume (flat or empty)");
    const glm::dvec3 n_f = glm::ceil((hi - lo) / voxel_m);
    if (n_f.x * n_f.y * n_f.z > double(kMaxCells))
        throw InputError(
            what,
            fmt::format("{} x {} x {} voxels of {} m is too large (limit {} cells); raise voxel_m",
                        n_f.x, n_f.y, n_f.z, voxel_m, kMaxCells));
    if (n_f.x * n_f.y > 1e8)
        throw InputError(
            what, fmt::format("{} x {} columns of {} m is too many (limit 1e8); raise voxel_m",
                              n_f.x, n_f.y, voxel_m));
    const int nx = int(n_f.x), ny = int(n_f.y), nz = int(n_f.z);
    constexpr double kNudge = 1e-6;
    auto column_x = [&](int i) { return lo.x + (i + 0.5 + kNudge) * voxel_m; };
    auto column_y = [&](int j) { return lo.y + (j + 0.5 + 1.7 * kNudge) * voxel_m; };
    // Each triangle's crossings of the vertical lines through the column centres it covers.
    std::vector<std::vector<double>> crossings(size_t(nx) * ny);
    for (const glm::u32vec3& t : mesh.triangles) {
        const glm::dvec3 &a = mesh.vertices_enu[t.x], &b = mesh.vertices_enu[t.y],
                         &c = mesh.vertices_enu[t.z];
        const double area =
            (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);  // twice the signed xy area
        if (area == 0.0) continue;                                  // vertical: no crossing
        const int i0 =
            std::max(0, int(std::floor((std::min({a.x, b.x, c.x}) - lo.x) / voxel_m - 0.5)));
        const int i1 =
            std::min(nx - 1, int(std::ceil((std::max({a.x, b.x, c.x}) - lo.x) / voxel_m - 0.5)));
        const int j0 =
            std::max(0, int(std::floor((std::min({a.y, b.y, c.y}) - lo.y) / voxel_m - 0.5)));
        const int j1 =
            std::min(ny - 1, int(std::ceil((std::max({a.y, b.y, c.y}) - lo.y) / voxel_m - 0.5)));
        for (int j = j0; j <= j1; ++j)
            for (int i = i0; i <= i1; ++i) {
                const double x = column_x(i), y = column_y(j);
                // Edge functions, each computed the same way from its own edge in every triangle
                // that shares it, and a point on an edge counted by one side only (top-left rule
                // on the counter-clockwise orientation): a line through a shared edge crosses once.
                const double s = area > 0.0 ? 1.0 : -1.0;
                auto edge = [&](const glm::dvec3& p, const glm::dvec3& q) {
                    const double e = s * ((q.x - p.x) * (y - p.y) - (q.y - p.y) * (x - p.x));
                    if (e != 0.0) return e > 0.0;
                    const double dx = s * (q.x - p.x), dy = s * (q.y - p.y);
                    return dy < 0.0 || (dy == 0.0 && dx > 0.0);  // top or left edge
                };
                if (!edge(b, c) || !edge(c, a) || !edge(a, b)) continue;
                const double w0 = ((b.x - x) * (c.y - y) - (c.x - x) * (b.y - y)) / area;
                const double w1 = ((c.x - x) * (a.y - y) - (a.x - x) * (c.y - y)) / area;
                crossings[size_t(j) * nx + i].push_back(w0 * a.z + w1 * b.z +
                                                        (1.0 - w0 - w1) * c.z);
            }
    }
    std::vector<float> v(size_t(nx) * ny * nz, 0.0f);
    uint64_t inside = 0;
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            std::vector<double>& z = crossings[size_t(j) * nx + i];
            if (z.size() % 2)
                throw InputError(what, fmt::format("the mesh is not closed: the vertical line at "
                                                   "({:.3f}, {:.3f}) m ENU crosses "
                                                   "it {} times (an odd number)",
                                                   column_x(i), column_y(j), z.size()));
            std::sort(z.begin(), z.end());
            for (size_t m = 0; m + 1 < z.size(); m += 2)
                for (int k = 0; k < nz; ++k) {
                    const double zc = lo.z + (k + 0.5) * voxel_m;
                    if (zc > z[m] && zc < z[m + 1])
                        v[(size_t(k) * ny + j) * nx + i] = 1.0f, ++inside;
                }
        }
    if (!inside)
        throw InputError(
            what,
            fmt::format("no voxel of {} m has its centre inside the mesh; lower voxel_m", voxel_m));
    return VoxelGrid(nx, ny, nz, lo, glm::dmat3(voxel_m, 0, 0, 0, voxel_m, 0, 0, 0, voxel_m),
                     std::move(v));
}

}  // namespace photongate::sim
