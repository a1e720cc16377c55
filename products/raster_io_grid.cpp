// GDAL part of the DEM stage (gridding, gap filling, GeoTIFF output): products/dem.h.
#include <cpl_conv.h>
#include <fmt/format.h>
#include <gdal_alg.h>
#include <gdal_priv.h>
#include <gdalgrid.h>  // ParseAlgorithmAndOptions: the same parser gdal_grid uses

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "products/dem.h"
#include "products/las_io.h"
#include "products/raster_io_gdal.h"
#include "sim/core/error.h"

namespace photongate::products {
namespace {

void register_gdal() {
    gdal::ensure_registered();
}

// GDAL grid with an algorithm string ("linear:radius=0:nodata=-9999"); `z` receives rows
// north to south.
void gdal_grid(const std::string& algorithm, const std::vector<double>& x,
               const std::vector<double>& y, const std::vector<double>& zv, double x0, double y0,
               double res, uint32_t cols, uint32_t rows, std::vector<float>& z,
               const std::string& name) {
    GDALGridAlgorithm alg;
    void* options = nullptr;
    if (ParseAlgorithmAndOptions(algorithm.c_str(), &alg, &options) != CE_None)
        throw ExternalError("gdal", "ParseAlgorithmAndOptions", algorithm);
    std::vector<float> south_up(size_t(cols) * rows);
    // GDAL puts node (i, j) at (xmin + (i + ½)·dx, ymin + (j + ½)·dy): row 0 is the south edge.
    const CPLErr err = GDALGridCreate(alg, options, GUInt32(x.size()), x.data(), y.data(),
                                      zv.data(), x0, x0 + cols * res, y0, y0 + rows * res, cols,
                                      rows, GDT_Float32, south_up.data(), nullptr, nullptr);
    CPLFree(options);
    if (err != CE_None)
        throw ExternalError("gdal", "GDALGridCreate", name + ": " + CPLGetLastErrorMsg());
    z.resize(south_up.size());
    for (uint32_t r = 0; r < rows; ++r)
        std::copy_n(south_up.begin() + size_t(rows - 1 - r) * cols, cols,
                    z.begin() + size_t(r) * cols);
}

// Cells centred on multiples of the resolution (edges half a cell off them) over the points'
// bounds; rows run north to south.
struct GridLayout {
    double x0 = 0, y1 = 0, res = 1;  // west edge, north edge, cell size
    uint32_t cols = 0, rows = 0;
};

GridLayout layout_for(const std::vector<double>& x, const std::vector<double>& y, double res,
                      const std::string& name) {
    const auto [xmin_it, xmax_it] = std::minmax_element(x.begin(), x.end());
    const auto [ymin_it, ymax_it] = std::minmax_element(y.begin(), y.end());
    const double x0 = (std::floor(*xmin_it / res + 0.5) - 0.5) * res,
                 y0 = (std::floor(*ymin_it / res + 0.5) - 0.5) * res;
    const double x1 = (std::floor(*xmax_it / res + 0.5) + 0.5) * res,
                 y1 = (std::floor(*ymax_it / res + 0.5) + 0.5) * res;
    const double ncols = std::round((x1 - x0) / res), nrows = std::round((y1 - y0) / res);
    if (ncols * nrows > 4e8)
        throw InputError(
            name, fmt::format(
                      "{:.0f} x {:.0f} cells at {} per cell is too large; use a coarser resolution",
                      ncols, nrows, res));
    return {x0, y1, res, uint32_t(ncols), uint32_t(nrows)};
}

// The values gridded with a DEM method; empty cells kDemNoData.
std::vector<float> grid_points(DemMethod method, const std::vector<double>& x,
                               const std::vector<double>& y, const std::vector<double>& v,
                               const GridLayout& g, const std::string& name) {
    std::vector<float> grid(size_t(g.cols) * g.rows, float(kDemNoData));
    const double y0 = g.y1 - g.rows * g.res;
    if (method == DemMethod::kMean || method == DemMethod::kMin) {
        std::vector<double> acc(grid.size(), 0.0);
        std::vector<uint32_t> n(grid.size(), 0);
        for (size_t i = 0; i < x.size(); ++i) {
            const int64_t c =
                std::clamp<int64_t>(int64_t(std::floor((x[i] - g.x0) / g.res)), 0, g.cols - 1);
            const int64_t r =
                std::clamp<int64_t>(int64_t(std::floor((g.y1 - y[i]) / g.res)), 0, g.rows - 1);
            const size_t k = size_t(r) * g.cols + size_t(c);
            acc[k] =
                method == DemMethod::kMean ? acc[k] + v[i] : (n[k] ? std::min(acc[k], v[i]) : v[i]);
            ++n[k];
        }
        for (size_t k = 0; k < grid.size(); ++k)
            if (n[k]) grid[k] = float(method == DemMethod::kMean ? acc[k] / n[k] : acc[k]);
    } else if (method == DemMethod::kTin) {
        gdal_grid(fmt::format("linear:radius=0:nodata={}", kDemNoData), x, y, v, g.x0, y0, g.res,
                  g.cols, g.rows, grid, name);
    } else {
        gdal_grid(fmt::format("invdistnn:power=2:radius={}:max_points=12:min_points=1:nodata={}",
                              2 * g.res, kDemNoData),
                  x, y, v, g.x0, y0, g.res, g.cols, g.rows, grid, name);
    }
    return grid;
}

}  // namespace

Raster grid_values(const std::vector<double>& x, const std::vector<double>& y,
                   const std::vector<double>& v, double res, DemMethod method, const CrsInfo& crs) {
    register_gdal();
    if (x.size() < 3 || x.size() != y.size() || x.size() != v.size() || !(res > 0))
        throw InputError(
            "grid_values",
            fmt::format("{} points: need at least 3 with values and a positive resolution",
                        x.size()));
    const GridLayout g = layout_for(x, y, res, "grid_values");
    const std::vector<float> grid = grid_points(method, x, y, v, g, "grid_values");
    Raster r;
    r.width = int(g.cols), r.height = int(g.rows);
    r.geotransform = {g.x0, res, 0.0, g.y1, 0.0, -res};
    r.crs = crs;
    r.source = "grid_values";
    r.values.resize(grid.size());
    for (size_t k = 0; k < grid.size(); ++k)
        r.values[k] = grid[k] == float(kDemNoData) ? std::nan("") : double(grid[k]);
    return r;
}

double first_return_density(const std::vector<LasPoint>& points, const Raster& area) {
    const auto& gt = area.geotransform;
    uint64_t inside = 0, valid = 0;
    for (double v : area.values) valid += std::isfinite(v);
    for (const auto& p : points) {
        if (p.return_number > 1 || p.classification == 7 || p.classification == 18) continue;
        const double c = std::floor((p.x - gt[0]) / gt[1]), r = std::floor((p.y - gt[3]) / gt[5]);
        if (c < 0 || r < 0 || c >= area.width || r >= area.height) continue;
        inside += std::isfinite(area.values[size_t(r) * size_t(area.width) + size_t(c)]);
    }
    const auto cell = cell_size_m(area);
    return valid ? double(inside) / (double(valid) * cell[0] * cell[1]) : 0.0;
}

namespace {

// photongate's own LAS files (their processing-history VLR says "photongate points") hold WGS84
// ellipsoidal heights under a 2-D CRS. GeoTIFF keys cannot say so (GDAL 3.6 would keep a 3-D
// CRS with an ellipsoidal-height axis only in a .aux.xml sidecar), so the DEM says it in its
// own metadata: the band's unit and VERTICAL_CRS, which gdalinfo and QGIS show. A compound CRS
// in a LAS file from elsewhere goes into the keys with the rest of its CRS.
bool heights_are_wgs84_ellipsoidal(const LasHeader& h) {
    const LasVlr* history = h.find_vlr("photongate", 1);
    if (!history) return false;
    const nlohmann::json j = nlohmann::json::parse(history->data.begin(), history->data.end(),
                                                   nullptr, /*allow_exceptions=*/false);
    return j.is_object() && j.value("software", "") == "photongate points";
}

}  // namespace

DemStats run_dem(const DemOptions& opt) {
    register_gdal();
    const std::string name = opt.input.string();
    LasReader las(opt.input);
    const LasHeader& h = las.header();
    std::vector<LasPoint> pts = las.read_all();
    DemStats st;
    st.points_read = pts.size();
    const bool classified = std::any_of(pts.begin(), pts.end(),
                                        [](const LasPoint& p) { return p.classification == 2; });
    auto keep = [&](const LasPoint& p) {
        if (opt.dsm) return p.return_number <= 1 && p.classification != 7 && p.classification != 18;
        if (opt.all_points || !classified) return p.classification != 7 && p.classification != 18;
        return p.classification == 2;
    };
    st.selection = opt.dsm ? "first returns"
                           : (opt.all_points || !classified ? "all points" : "class 2 (ground)");
    std::vector<double> x, y, z;
    for (const auto& p : pts)
        if (keep(p)) x.push_back(p.x), y.push_back(p.y), z.push_back(p.z);
    st.points_used = x.size();
    if (x.size() < 3)
        throw InputError(name, fmt::format("only {} points selected ({}); a DEM needs at least 3",
                                           x.size(), st.selection));
    const double res = opt.resolution;
    const GridLayout g = layout_for(x, y, res, name);
    st.cols = g.cols, st.rows = g.rows;
    std::vector<float> grid = grid_points(opt.method, x, y, z, g, name);

    // Write through a MEM dataset (gap filling works on a band), then a Cloud-Optimized GeoTIFF.
    GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
    if (!mem) throw ExternalError("gdal", "GetDriverByName", "MEM driver missing");
    std::unique_ptr<GDALDataset> ds(
        mem->Create("", int(st.cols), int(st.rows), 1, GDT_Float32, nullptr));
    if (!ds) throw ExternalError("gdal", "MEM Create", name);
    double gt[6] = {g.x0, res, 0.0, g.y1, 0.0, -res};
    ds->SetGeoTransform(gt);
    if (!h.crs.empty()) ds->SetProjection(h.crs.wkt.c_str());
    GDALRasterBand* band = ds->GetRasterBand(1);
    band->SetNoDataValue(kDemNoData);
    if (heights_are_wgs84_ellipsoidal(h)) {
        const double unit_m = h.crs.vertical_unit_m > 0 ? h.crs.vertical_unit_m : 1.0;
        band->SetUnitType(unit_m == 1.0 ? "metre" : fmt::format("{} m", unit_m).c_str());
        ds->SetMetadataItem("VERTICAL_CRS", "WGS 84 ellipsoidal height (EPSG:4979 height axis)");
        band->SetDescription("elevation, WGS 84 ellipsoidal height");
    }
    if (band->RasterIO(GF_Write, 0, 0, int(st.cols), int(st.rows), grid.data(), int(st.cols),
                       int(st.rows), GDT_Float32, 0, 0, nullptr) != CE_None)
        throw ExternalError("gdal", "RasterIO", name);
    if (opt.max_fill_cells > 0 && GDALFillNodata(band, nullptr, double(opt.max_fill_cells), 0, 0,
                                                 nullptr, nullptr, nullptr) != CE_None)
        throw ExternalError("gdal", "GDALFillNodata", name + ": " + CPLGetLastErrorMsg());
    if (band->RasterIO(GF_Read, 0, 0, int(st.cols), int(st.rows), grid.data(), int(st.cols),
                       int(st.rows), GDT_Float32, 0, 0, nullptr) != CE_None)
        throw ExternalError("gdal", "RasterIO", name);
    st.nodata_cells = uint64_t(std::count(grid.begin(), grid.end(), float(kDemNoData)));
    gdal::write_cog(*ds, opt.output.string());
    st.crs =
        h.crs.epsg ? fmt::format("EPSG:{}", *h.crs.epsg) : (h.crs.empty() ? "none" : "custom CRS");
    return st;
}

}  // namespace photongate::products
