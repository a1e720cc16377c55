#include "products/raster_io_raster.h"

#include <cpl_conv.h>
#include <cpl_error.h>
#include <cpl_string.h>
#include <fmt/format.h>
#include <gdal_priv.h>
#include <gdalwarper.h>
#include <ogr_spatialref.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>

#include "products/raster_io_gdal.h"
#include "sim/core/check.h"
#include "sim/core/error.h"
#include "sim/core/interrupt.h"

namespace photongate::products {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kGeoTiffNodata = -9999.0;
constexpr double kWgs84A_m = 6378137.0;
constexpr double kWgs84F = 1.0 / 298.257223563;

void ensure_gdal() {
    gdal::ensure_registered();
}

using gdal::DatasetPtr;
using gdal::QuietGdal;

GDALDriver* driver(const char* name) {
    ensure_gdal();
    GDALDriver* d = GetGDALDriverManager()->GetDriverByName(name);
    if (!d) throw ExternalError("gdal", "GetDriverByName", fmt::format("no {} driver", name));
    return d;
}

// A MEM copy of `r` in `type` with `nodata` as its no-data value (the values as they are: NaN
// cells must already be `nodata`).
DatasetPtr to_mem(const Raster& r, GDALDataType type = GDT_Float64, double nodata = kNan) {
    DatasetPtr ds(driver("MEM")->Create("", r.width, r.height, 1, type, nullptr));
    if (!ds) throw ExternalError("gdal", "MEM Create", QuietGdal::last_message());
    std::array<double, 6> gt = r.geotransform;
    ds->SetGeoTransform(gt.data());
    if (!r.crs.empty()) ds->SetProjection(r.crs.wkt.c_str());
    GDALRasterBand* band = ds->GetRasterBand(1);
    band->SetNoDataValue(nodata);
    if (!r.values.empty() &&
        band->RasterIO(GF_Write, 0, 0, r.width, r.height, const_cast<double*>(r.values.data()),
                       r.width, r.height, GDT_Float64, 0, 0, nullptr) != CE_None)
        throw ExternalError("gdal", "RasterIO", QuietGdal::last_message());
    return ds;
}

bool same_crs(const CrsInfo& a, const CrsInfo& b) {
    if (a.empty() || b.empty()) return a.empty() && b.empty();
    OGRSpatialReference sa, sb;
    if (sa.importFromWkt(a.wkt.c_str()) != OGRERR_NONE ||
        sb.importFromWkt(b.wkt.c_str()) != OGRERR_NONE)
        return false;
    return sa.IsSame(&sb);
}

void rename_into_place(const std::string& partial, const std::string& path) {
    std::error_code ec;
    std::filesystem::rename(partial, path, ec);
    if (ec) throw InputError(path, "cannot rename " + partial + " into place: " + ec.message());
    // What GDAL could not put in the file itself (a CRS GeoTIFF keys cannot hold) it keeps in a
    // .aux.xml sidecar: it goes with the file, or the file would lose it.
    const std::string aux = partial + ".aux.xml";
    if (std::filesystem::exists(aux, ec)) {
        std::filesystem::rename(aux, path + ".aux.xml", ec);
        if (ec) throw InputError(path, "cannot rename " + aux + " into place: " + ec.message());
    } else {
        std::filesystem::remove(path + ".aux.xml", ec);  // an older output's, no longer true
    }
}

}  // namespace

namespace {

// Opens `path` and fills everything of `r` but its values.
DatasetPtr open_raster(const std::string& path, Raster& r) {
    ensure_gdal();
    DatasetPtr ds(GDALDataset::FromHandle(
        GDALOpenEx(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY, nullptr, nullptr, nullptr)));
    if (!ds) throw InputError(path, "cannot open as a raster: " + QuietGdal::last_message());
    if (ds->GetRasterCount() < 1) throw InputError(path, "raster has no band");
    r.source = path;
    r.width = ds->GetRasterXSize();
    r.height = ds->GetRasterYSize();
    if (ds->GetGeoTransform(r.geotransform.data()) != CE_None)
        throw InputError(path, "raster has no geotransform");
    const char* wkt = ds->GetProjectionRef();
    if (wkt && *wkt) r.crs = crs_from_wkt(wkt, path, "CRS");
    return ds;
}

}  // namespace

Raster probe_raster(const std::string& path) {
    QuietGdal quiet;
    Raster r;
    open_raster(path, r);
    return r;
}

Raster read_raster(const std::string& path) {
    QuietGdal quiet;
    Raster r;
    const DatasetPtr ds = open_raster(path, r);
    GDALRasterBand* band = ds->GetRasterBand(1);
    int has_nodata = 0;
    const double nodata = band->GetNoDataValue(&has_nodata);
    r.values.resize(size_t(r.width) * size_t(r.height));
    if (band->RasterIO(GF_Read, 0, 0, r.width, r.height, r.values.data(), r.width, r.height,
                       GDT_Float64, 0, 0, nullptr) != CE_None)
        throw InputError(path, "cannot read band 1: " + QuietGdal::last_message());
    if (has_nodata && !std::isnan(nodata))
        for (double& v : r.values)
            if (v == nodata) v = kNan;
    for (double& v : r.values)
        if (!std::isfinite(v)) v = kNan;
    return r;
}

double vertical_scale_to_m(const Raster& r) {
    return r.crs.vertical_unit_m > 0 ? r.crs.vertical_unit_m : 1.0;
}

std::array<double, 2> cell_size_m(const Raster& r) {
    const auto& gt = r.geotransform;
    const double px = std::hypot(gt[1], gt[4]), py = std::hypot(gt[2], gt[5]);
    if (r.crs.empty()) return {px, py};
    if (r.crs.projected || r.crs.horizontal_unit_m > 0) {
        const double u = r.crs.horizontal_unit_m > 0 ? r.crs.horizontal_unit_m : 1.0;
        return {px * u, py * u};
    }
    // Geographic, degrees: meridian (M) and prime-vertical (N) radii at the centre latitude.
    const double lat_rad =
        (gt[3] + 0.5 * r.width * gt[4] + 0.5 * r.height * gt[5]) * std::numbers::pi / 180.0;
    const double e2 = kWgs84F * (2 - kWgs84F);
    const double w = 1 - e2 * std::sin(lat_rad) * std::sin(lat_rad);
    const double n_m = kWgs84A_m / std::sqrt(w), m_m = kWgs84A_m * (1 - e2) / (w * std::sqrt(w));
    const double deg = std::numbers::pi / 180.0;
    return {px * deg * n_m * std::cos(lat_rad), py * deg * m_m};
}

bool same_grid(const Raster& a, const Raster& b) {
    if (a.width != b.width || a.height != b.height) return false;
    const double tol = 1e-9 * std::max(std::hypot(a.geotransform[1], a.geotransform[4]),
                                       std::hypot(a.geotransform[2], a.geotransform[5]));
    for (int i = 0; i < 6; ++i) {
        const double t =
            (i == 0 || i == 3) ? tol : 1e-12 * std::max(1.0, std::abs(a.geotransform[i]));
        if (std::abs(a.geotransform[i] - b.geotransform[i]) > t) return false;
    }
    return same_crs(a.crs, b.crs);
}

Raster warp_to_grid(const Raster& src, const Raster& grid) {
    if (src.crs.empty() != grid.crs.empty()) {
        const Raster& missing = src.crs.empty() ? src : grid;
        const Raster& has = src.crs.empty() ? grid : src;
        throw InputError(missing.source.empty() ? "raster" : missing.source,
                         fmt::format("has no CRS but {} has one; cannot align them (assign the "
                                     "CRS, e.g. gdal_edit.py -a_srs, or give both without one "
                                     "on the same local grid)",
                                     has.source.empty() ? "the other raster" : has.source));
    }
    Raster out;
    out.width = grid.width;
    out.height = grid.height;
    out.geotransform = grid.geotransform;
    out.crs = grid.crs;
    out.source = src.source;
    if (same_grid(src, grid)) {
        out.values = src.values;
        return out;
    }
    QuietGdal quiet;
    DatasetPtr s = to_mem(src);
    Raster blank = out;
    blank.values.assign(size_t(out.width) * size_t(out.height), kNan);
    DatasetPtr d = to_mem(blank);

    GDALWarpOptions* wo = GDALCreateWarpOptions();
    struct Free {
        GDALWarpOptions* wo;
        ~Free() {
            if (wo->pTransformerArg) GDALDestroyGenImgProjTransformer(wo->pTransformerArg);
            GDALDestroyWarpOptions(wo);
        }
    } free_wo{wo};
    wo->hSrcDS = GDALDataset::ToHandle(s.get());
    wo->hDstDS = GDALDataset::ToHandle(d.get());
    wo->nBandCount = 1;
    wo->panSrcBands = static_cast<int*>(CPLMalloc(sizeof(int)));
    wo->panDstBands = static_cast<int*>(CPLMalloc(sizeof(int)));
    wo->panSrcBands[0] = wo->panDstBands[0] = 1;
    wo->padfSrcNoDataReal = static_cast<double*>(CPLMalloc(sizeof(double)));
    wo->padfDstNoDataReal = static_cast<double*>(CPLMalloc(sizeof(double)));
    wo->padfSrcNoDataReal[0] = wo->padfDstNoDataReal[0] = kNan;
    wo->eResampleAlg = GRA_Bilinear;
    wo->eWorkingDataType = GDT_Float64;
    wo->papszWarpOptions = CSLSetNameValue(wo->papszWarpOptions, "INIT_DEST", "NO_DATA");
    // Plain bilinear from the 4 surrounding source cells even when the source is finer than the
    // destination (GDAL otherwise widens the kernel by the scale ratio, which averages and no
    // longer reproduces a plane exactly).
    wo->papszWarpOptions = CSLSetNameValue(wo->papszWarpOptions, "XSCALE", "1");
    wo->papszWarpOptions = CSLSetNameValue(wo->papszWarpOptions, "YSCALE", "1");
    wo->pTransformerArg = GDALCreateGenImgProjTransformer2(wo->hSrcDS, wo->hDstDS, nullptr);
    if (!wo->pTransformerArg)
        throw ExternalError(
            "gdal", "GDALCreateGenImgProjTransformer2",
            fmt::format("{} onto {}: {}", src.source, grid.source, QuietGdal::last_message()));
    wo->pfnTransformer = GDALGenImgProjTransform;  // exact: no approximating transformer
    GDALWarpOperation op;
    if (op.Initialize(wo) != CE_None ||
        op.ChunkAndWarpImage(0, 0, out.width, out.height) != CE_None)
        throw ExternalError("gdal", "GDALWarpOperation", QuietGdal::last_message());
    out.values.resize(size_t(out.width) * size_t(out.height));
    if (d->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, out.width, out.height, out.values.data(),
                                      out.width, out.height, GDT_Float64, 0, 0, nullptr) != CE_None)
        throw ExternalError("gdal", "RasterIO", QuietGdal::last_message());
    for (double& v : out.values)
        if (!std::isfinite(v)) v = kNan;
    return out;
}

namespace {

// A float32 GeoTIFF (DEFLATE) of `bands` bands of r's grid, geotransform and CRS, written to a
// partial file and renamed into place; `v` holds the bands one after another.
void write_geotiff_bands(const Raster& r, int bands, const std::vector<float>& v,
                         const std::string& path) {
    QuietGdal quiet;
    const std::string partial = path + ".partial";
    const PartialFile guard(partial);
    char** opts = CSLSetNameValue(nullptr, "COMPRESS", "DEFLATE");
    if (bands > 1) opts = CSLSetNameValue(opts, "INTERLEAVE", "BAND");
    {
        DatasetPtr ds(
            driver("GTiff")->Create(partial.c_str(), r.width, r.height, bands, GDT_Float32, opts));
        CSLDestroy(opts);
        if (!ds) throw ExternalError("gdal", "GTiff Create " + partial, QuietGdal::last_message());
        std::array<double, 6> gt = r.geotransform;
        ds->SetGeoTransform(gt.data());
        if (!r.crs.empty()) ds->SetProjection(r.crs.wkt.c_str());
        const size_t cells = size_t(r.width) * size_t(r.height);
        for (int b = 0; b < bands; ++b)
            if (ds->GetRasterBand(b + 1)->RasterIO(GF_Write, 0, 0, r.width, r.height,
                                                   const_cast<float*>(v.data() + size_t(b) * cells),
                                                   r.width, r.height, GDT_Float32, 0, 0,
                                                   nullptr) != CE_None)
                throw ExternalError("gdal", "RasterIO " + partial, QuietGdal::last_message());
    }  // closed (flushed) here
    if (CPLGetLastErrorType() >= CE_Failure)
        throw ExternalError("gdal", "GTiff write " + partial, QuietGdal::last_message());
    rename_into_place(partial, path);
}

}  // namespace

void gdal::write_cog(GDALDataset& src, const std::string& path) {
    QuietGdal quiet;
    const std::string partial = path + ".partial";
    const PartialFile guard(partial);
    const char* co[] = {"COMPRESS=DEFLATE", "PREDICTOR=FLOATING_POINT", "BLOCKSIZE=512",
                        "RESAMPLING=AVERAGE", nullptr};
    std::error_code ec;
    std::filesystem::remove(partial + ".aux.xml", ec);  // a failed run's, not this file's
    {
        DatasetPtr out(driver("COG")->CreateCopy(partial.c_str(), &src, TRUE,
                                                 const_cast<char**>(co), nullptr, nullptr));
        if (!out) {
            std::filesystem::remove(partial, ec);
            throw ExternalError("gdal", "COG CreateCopy",
                                partial + ": " + QuietGdal::last_message());
        }
    }  // closed (flushed) here: a full disk may fail only now
    if (CPLGetLastErrorType() >= CE_Failure) {
        const std::string why = QuietGdal::last_message();
        std::filesystem::remove(partial, ec);
        throw ExternalError("gdal", "COG write", partial + ": " + why);
    }
    rename_into_place(partial, path);
}

void write_geotiff_f32(const Raster& r, const std::string& path) {
    Raster stored = r;
    for (double& v : stored.values)
        if (!std::isfinite(v)) v = kGeoTiffNodata;
    const DatasetPtr mem = to_mem(stored, GDT_Float32, kGeoTiffNodata);
    gdal::write_cog(*mem, path);
}

void write_geotiff_layers_f32(const Raster& grid, int layers, const std::vector<float>& values,
                              const std::string& path) {
    PG_CHECK(layers > 0 &&
             values.size() == size_t(layers) * size_t(grid.width) * size_t(grid.height));
    write_geotiff_bands(grid, layers, values, path);
}

void write_png(const RgbaImage& image, const std::string& path) {
    QuietGdal quiet;
    const std::string partial = path + ".partial";
    const PartialFile guard(partial);
    DatasetPtr mem(driver("MEM")->Create("", image.width, image.height, 4, GDT_Byte, nullptr));
    if (!mem) throw ExternalError("gdal", "MEM Create", QuietGdal::last_message());
    int bands[] = {1, 2, 3, 4};
    if (mem->RasterIO(GF_Write, 0, 0, image.width, image.height,
                      const_cast<uint8_t*>(image.rgba.data()), image.width, image.height, GDT_Byte,
                      4, bands, 4, GSpacing(4) * image.width, 1, nullptr) != CE_None)
        throw ExternalError("gdal", "RasterIO", QuietGdal::last_message());
    mem->GetRasterBand(4)->SetColorInterpretation(GCI_AlphaBand);
    {
        DatasetPtr png(driver("PNG")->CreateCopy(partial.c_str(), mem.get(), FALSE, nullptr,
                                                 nullptr, nullptr));
        if (!png)
            throw ExternalError("gdal", "PNG CreateCopy " + partial, QuietGdal::last_message());
    }
    std::error_code ec;
    std::filesystem::remove(partial + ".aux.xml", ec);
    rename_into_place(partial, path);
}

}  // namespace photongate::products
