#include "sim/scene/dem_loader.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "sim/core/error.h"
#include "sim/core/units.h"
#include "sim/scene/gdal_support.h"

namespace photongate::sim {
namespace {

using gdal::DatasetPtr;
using gdal::make_transform;
using gdal::NodataTest;
using gdal::TransformPtr;
using gdal::wgs84_geographic;
using gdal::wkt_of;

constexpr uint32_t kNoVertex = std::numeric_limits<uint32_t>::max();
constexpr int kRegionSamplesPerEdge = 16;
constexpr size_t kStripCells = size_t{1} << 20;  // cells per RasterIO call (8 MiB of doubles)

// Metres per unit of the band values, from GDAL's unit string (empty = metres).
double metres_per_elevation_unit(const std::string& unit, const std::string& file) {
    std::string u;
    for (char c : unit) u += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (u.empty() || u == "m" || u == "metre" || u == "meter" || u == "metres" || u == "meters")
        return 1.0;
    if (u == "ft" || u == "foot" || u == "feet" || u == "international foot" ||
        u == "foot (international)")
        return 0.3048;
    if (u == "us-ft" || u == "ftus" || u == "us survey foot" || u == "us_survey_foot" ||
        u == "foot_us" || u == "us foot")
        return 1200.0 / 3937.0;
    throw InputError(file, fmt::format("band 1 has elevation unit '{}', expected metres or feet "
                                       "(fix with gdal_edit.py -units m)",
                                       unit));
}

// A pixel window of the raster, inclusive bounds.
struct Window {
    int x0 = 0, y0 = 0, x1 = -1, y1 = -1;
    int cols() const { return x1 - x0 + 1; }
    int rows() const { return y1 - y0 + 1; }
};

std::string raster_bounds(const double gt[6], int width, int height) {
    double min_x = INFINITY, max_x = -INFINITY, min_y = INFINITY, max_y = -INFINITY;
    for (int corner = 0; corner < 4; ++corner) {
        const double px = (corner & 1) ? width : 0, py = (corner & 2) ? height : 0;
        const double x = gt[0] + px * gt[1] + py * gt[2], y = gt[3] + px * gt[4] + py * gt[5];
        min_x = std::min(min_x, x), max_x = std::max(max_x, x);
        min_y = std::min(min_y, y), max_y = std::max(max_y, y);
    }
    return fmt::format("x [{}, {}], y [{}, {}] in the DEM CRS ({} x {} cells)", min_x, max_x, min_y,
                       max_y, width, height);
}

// The pixel window whose cell centres cover `region`: the region's boundary is sampled, taken
// ENU -> geodetic -> raster CRS -> pixel, and the bounding window is grown by one cell.
Window window_for_region(const EnuRect& region, const LocalFrame& frame,
                         OGRCoordinateTransformation& raster_from_geo, const double gt[6],
                         int width, int height, const std::string& file) {
    if (!(std::isfinite(region.min_e) && std::isfinite(region.max_e) &&
          std::isfinite(region.min_n) && std::isfinite(region.max_n)) ||
        region.min_e > region.max_e || region.min_n > region.max_n)
        throw ConfigError(
            fmt::format("{}: dem region E [{}, {}] m, N [{}, {}] m: must be finite "
                        "with min <= max",
                        file, region.min_e, region.max_e, region.min_n, region.max_n));
    double gt_copy[6], inv[6];
    std::copy(gt, gt + 6, gt_copy);  // GDAL 3.6 takes a non-const pointer
    if (!GDALInvGeoTransform(gt_copy, inv))
        throw InputError(file, "geotransform is not invertible");

    constexpr int kN = 4 * kRegionSamplesPerEdge;
    double xs[kN], ys[kN], zs[kN];
    int ok[kN];
    for (int k = 0; k < kN; ++k) {
        const int edge = k / kRegionSamplesPerEdge;
        const double t = double(k % kRegionSamplesPerEdge) / kRegionSamplesPerEdge;
        const double de = region.max_e - region.min_e, dn = region.max_n - region.min_n;
        const glm::dvec3 p_enu = edge == 0   ? glm::dvec3{region.min_e + t * de, region.min_n, 0}
                                 : edge == 1 ? glm::dvec3{region.max_e, region.min_n + t * dn, 0}
                                 : edge == 2 ? glm::dvec3{region.max_e - t * de, region.max_n, 0}
                                             : glm::dvec3{region.min_e, region.max_n - t * dn, 0};
        const Geodetic g = frame.geodetic_from_enu(p_enu);
        xs[k] = g.lon_rad / kDegToRad;
        ys[k] = g.lat_rad / kDegToRad;
        zs[k] = g.h_m;
    }
    CPLErrorReset();
    if (!raster_from_geo.Transform(kN, xs, ys, zs, ok)) std::fill(ok, ok + kN, FALSE);
    double min_px = INFINITY, max_px = -INFINITY, min_py = INFINITY, max_py = -INFINITY;
    for (int k = 0; k < kN; ++k) {
        if (!ok[k] || !std::isfinite(xs[k]) || !std::isfinite(ys[k])) continue;
        const double px = inv[0] + xs[k] * inv[1] + ys[k] * inv[2];
        const double py = inv[3] + xs[k] * inv[4] + ys[k] * inv[5];
        min_px = std::min(min_px, px), max_px = std::max(max_px, px);
        min_py = std::min(min_py, py), max_py = std::max(max_py, py);
    }
    const std::string region_text = fmt::format("E [{}, {}] m, N [{}, {}] m", region.min_e,
                                                region.max_e, region.min_n, region.max_n);
    if (!std::isfinite(min_px) || !std::isfinite(min_py))
        throw InputError(file, fmt::format("cannot transform the region {} to the DEM CRS: {}",
                                           region_text, gdal::message()));

    // Clip in double first: a far-away region can map to pixel numbers beyond int.
    const double x0 = std::max(std::floor(min_px) - 1.0, 0.0);
    const double x1 = std::min(std::floor(max_px) + 1.0, double(width - 1));
    const double y0 = std::max(std::floor(min_py) - 1.0, 0.0);
    const double y1 = std::min(std::floor(max_py) + 1.0, double(height - 1));
    if (x0 > x1 || y0 > y1)
        throw InputError(file, fmt::format("DEM does not cover the region {}: the region maps to "
                                           "pixels x [{:.1f}, {:.1f}], y [{:.1f}, {:.1f}]; the "
                                           "raster spans {}",
                                           region_text, min_px, max_px, min_py, max_py,
                                           raster_bounds(gt, width, height)));
    return {int(x0), int(y0), int(x1), int(y1)};
}

// Drops vertices no triangle uses and renumbers the triangles.
void compact_vertices(TriangleMesh& mesh) {
    std::vector<uint32_t> remap(mesh.vertices_enu.size(), kNoVertex);
    for (const glm::u32vec3& t : mesh.triangles) remap[t.x] = remap[t.y] = remap[t.z] = 0;
    uint32_t n = 0;
    for (size_t v = 0; v < remap.size(); ++v) {
        if (remap[v] == kNoVertex) continue;
        remap[v] = n;
        mesh.vertices_enu[n++] = mesh.vertices_enu[v];
    }
    mesh.vertices_enu.resize(n);
    mesh.vertices_enu.shrink_to_fit();
    for (glm::u32vec3& t : mesh.triangles) t = {remap[t.x], remap[t.y], remap[t.z]};
}

}  // namespace

TriangleMesh load_dem(const DemLoadOptions& opt, const LocalFrame& frame, DemLoadStats* stats) {
    const std::string file = opt.path.string();
    gdal::init();
    gdal::ErrorScope error_scope;

    const DatasetPtr ds = gdal::open_raster(file);
    if (ds->GetRasterCount() < 1) throw InputError(file, "DEM has no raster bands");
    GDALRasterBand* band = ds->GetRasterBand(1);
    if (!band) throw ExternalError("gdal", "GDALDataset::GetRasterBand(1)", file);
    const int width = ds->GetRasterXSize(), height = ds->GetRasterYSize();

    double gt[6];
    if (ds->GetGeoTransform(gt) != CE_None)
        throw InputError(file,
                         "DEM has no geotransform (GDALDataset::GetGeoTransform failed); "
                         "ground control points alone are not supported");
    const double det = gt[1] * gt[5] - gt[2] * gt[4];
    if (!(std::isfinite(det) && det != 0.0))
        throw InputError(file, fmt::format("geotransform [{}] is singular", fmt::join(gt, ", ")));

    const OGRSpatialReference* file_srs = ds->GetSpatialRef();
    if (!file_srs || file_srs->IsEmpty())
        throw InputError(file, fmt::format("DEM has no CRS; assign one with e.g. gdal_edit.py "
                                           "-a_srs EPSG:32617 {}",
                                           opt.path.filename().string()));

    // Heights are ellipsoidal by contract (height_offset_m handles geoids), so only the
    // horizontal CRS takes part in the transform; a vertical CRS only supplies the unit.
    OGRSpatialReference raster_srs(*file_srs);
    double metres_per_unit = metres_per_elevation_unit(band->GetUnitType(), file);
    if (raster_srs.IsCompound()) {
        const double vertical_unit_m = raster_srs.GetTargetLinearUnits("VERT_CS", nullptr);
        if (std::string(band->GetUnitType()).empty() && vertical_unit_m > 0.0)
            metres_per_unit = vertical_unit_m;
        if (raster_srs.StripVertical() != OGRERR_NONE)
            throw ExternalError("gdal", "OGRSpatialReference::StripVertical",
                                fmt::format("{}: {}", file, gdal::message()));
    }
    raster_srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    const OGRSpatialReference geo_srs = wgs84_geographic();
    TransformPtr geo_from_raster =
        make_transform(raster_srs, geo_srs, file, "from the DEM CRS to WGS84 geographic");

    Window win{0, 0, width - 1, height - 1};
    if (opt.region) {
        TransformPtr raster_from_geo =
            make_transform(geo_srs, raster_srs, file, "from WGS84 geographic to the DEM CRS");
        win = window_for_region(*opt.region, frame, *raster_from_geo, gt, width, height, file);
    }
    const size_t cols = size_t(win.cols()), rows = size_t(win.rows());
    if (cols * rows >= kNoVertex)
        throw InputError(file, fmt::format("window of {} x {} cells is too large for one mesh "
                                           "(limit 4294967294 cells); set a region",
                                           cols, rows));

    int has_scale = FALSE, has_offset = FALSE;
    const double band_scale = band->GetScale(&has_scale);
    const double band_offset = band->GetOffset(&has_offset);
    const double value_scale = has_scale ? band_scale : 1.0;
    const double value_offset = has_offset ? band_offset : 0.0;
    const NodataTest is_nodata(*band);

    // Cell (i, j) = column i, row j of the window. Quad corners a=(i,j) b=(i+1,j) c=(i,j+1)
    // d=(i+1,j+1) split along a-d. With rows running south (det < 0) (a,c,d),(a,d,b) are
    // counter-clockwise seen from above; otherwise the winding is flipped.
    const bool north_up = det < 0.0;
    TriangleMesh mesh;
    mesh.name = opt.path.filename().string();
    uint64_t nodata_cells = 0;
    std::vector<uint32_t> prev_row(cols, kNoVertex), cur_row(cols, kNoVertex);
    std::vector<double> xs(cols), ys(cols), zs(cols);
    std::vector<int> ok(cols), valid_col(cols);

    const size_t strip_rows = std::clamp<size_t>(kStripCells / cols, 1, rows);
    std::vector<double> strip(strip_rows * cols);
    for (size_t strip_j0 = 0; strip_j0 < rows; strip_j0 += strip_rows) {
        const size_t n_rows = std::min(strip_rows, rows - strip_j0);
        const int y_first = win.y0 + int(strip_j0);
        CPLErrorReset();
        if (band->RasterIO(GF_Read, win.x0, y_first, int(cols), int(n_rows), strip.data(),
                           int(cols), int(n_rows), GDT_Float64, 0, 0, nullptr) != CE_None)
            throw InputError(file,
                             fmt::format("GDALRasterBand::RasterIO failed reading rows "
                                         "{}..{}: {}",
                                         y_first, y_first + int(n_rows) - 1, gdal::message()));

        for (size_t r = 0; r < n_rows; ++r) {
            const size_t j = strip_j0 + r;
            const double py = win.y0 + double(j) + 0.5;
            const double* values = &strip[r * cols];
            int n_valid = 0;
            for (size_t i = 0; i < cols; ++i) {
                cur_row[i] = kNoVertex;
                const double v = values[i];
                if (is_nodata(v)) {
                    ++nodata_cells;
                    continue;
                }
                const double px = win.x0 + double(i) + 0.5;
                xs[n_valid] = gt[0] + px * gt[1] + py * gt[2];
                ys[n_valid] = gt[3] + px * gt[4] + py * gt[5];
                zs[n_valid] =
                    (v * value_scale + value_offset) * metres_per_unit + opt.height_offset_m;
                valid_col[n_valid++] = int(i);
            }
            if (n_valid > 0) {
                CPLErrorReset();
                if (!geo_from_raster->Transform(n_valid, xs.data(), ys.data(), zs.data(),
                                                ok.data()))
                    std::fill(ok.begin(), ok.begin() + n_valid, FALSE);
                for (int k = 0; k < n_valid; ++k) {
                    if (!ok[k] || !std::isfinite(xs[k]) || !std::isfinite(ys[k]))
                        throw InputError(file, fmt::format("cell (column {}, row {}) cannot be "
                                                           "transformed to WGS84: {}",
                                                           win.x0 + valid_col[k], win.y0 + int(j),
                                                           gdal::message()));
                    cur_row[valid_col[k]] = uint32_t(mesh.vertices_enu.size());
                    mesh.vertices_enu.push_back(
                        frame.enu_from_geodetic({ys[k] * kDegToRad, xs[k] * kDegToRad, zs[k]}));
                }
            }
            if (j > 0) {
                for (size_t i = 0; i + 1 < cols; ++i) {
                    const uint32_t a = prev_row[i], b = prev_row[i + 1];
                    const uint32_t c = cur_row[i], d = cur_row[i + 1];
                    if (a == kNoVertex || d == kNoVertex) continue;
                    if (c != kNoVertex)
                        mesh.triangles.push_back(north_up ? glm::u32vec3{a, c, d}
                                                          : glm::u32vec3{a, d, c});
                    if (b != kNoVertex)
                        mesh.triangles.push_back(north_up ? glm::u32vec3{a, d, b}
                                                          : glm::u32vec3{a, b, d});
                }
            }
            std::swap(prev_row, cur_row);
        }
    }

    if (mesh.triangles.empty())
        throw InputError(file, fmt::format("no triangles: the window of {} x {} cells at pixel "
                                           "({}, {}) has {} nodata cells",
                                           cols, rows, win.x0, win.y0, nodata_cells));
    compact_vertices(mesh);
    mesh.material.assign(mesh.triangles.size(), opt.material);

    if (stats) {
        stats->cells_read = uint64_t(cols) * rows;
        stats->triangles = mesh.triangles.size();
        stats->nodata_cells = nodata_cells;
        stats->window_x0 = win.x0;
        stats->window_y0 = win.y0;
        stats->window_cols = int(cols);
        stats->window_rows = int(rows);
        stats->crs_wkt = wkt_of(*file_srs);
    }
    return mesh;
}

}  // namespace photongate::sim
