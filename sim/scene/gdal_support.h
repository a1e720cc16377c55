// GDAL/OSR helpers shared by the raster readers of the scene (DEM geometry, voxel media):
// error capture into our exceptions, owning pointers, and the WGS84 geographic CRS.
#pragma once

#include <cpl_error.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>

namespace photongate::sim::gdal {

// GDALAllRegister once per process.
void init();

// Routes GDAL/OSR messages on this thread to the last-error slot instead of stderr, so they end
// up in our exceptions. CPL error handlers are per thread.
class ErrorScope {
  public:
    ErrorScope() {
        CPLPushErrorHandler(CPLQuietErrorHandler);
        CPLErrorReset();
    }
    ~ErrorScope() { CPLPopErrorHandler(); }
    ErrorScope(const ErrorScope&) = delete;
    ErrorScope& operator=(const ErrorScope&) = delete;
};

// The last GDAL error message on this thread (and resets it).
std::string message();

struct DatasetCloser {
    void operator()(GDALDataset* ds) const { GDALClose(GDALDataset::ToHandle(ds)); }
};
using DatasetPtr = std::unique_ptr<GDALDataset, DatasetCloser>;

struct TransformDeleter {
    void operator()(OGRCoordinateTransformation* ct) const {
        OGRCoordinateTransformation::DestroyCT(ct);
    }
};
using TransformPtr = std::unique_ptr<OGRCoordinateTransformation, TransformDeleter>;

// Throws ExternalError naming `file` and `what` when GDAL cannot build the transform.
TransformPtr make_transform(const OGRSpatialReference& from, const OGRSpatialReference& to,
                            const std::string& file, const char* what);

// Opens a raster read-only: InputError "file not found" or GDAL's reason when it cannot.
DatasetPtr open_raster(const std::string& file);

// Geodetic WGS84 with longitude, latitude order: 3D (EPSG:4979) so heights pass through.
OGRSpatialReference wgs84_geographic();

std::string wkt_of(const OGRSpatialReference& srs);

// Nodata test as GDAL does it: Float32 bands compare in float, so a nodata value written with
// fewer digits (e.g. -3.40282346638529e+38) still matches.
class NodataTest {
  public:
    explicit NodataTest(GDALRasterBand& band) {
        int has = FALSE;
        const double v = band.GetNoDataValue(&has);
        has_ = has && !std::isnan(v);
        value_ = v;
        as_float_ = band.GetRasterDataType() == GDT_Float32;
        if (has_ && as_float_) {
            constexpr double kMax = std::numeric_limits<float>::max();
            const double clamped = std::abs(v) > kMax && std::abs(v) < kMax * (1.0 + 1e-6)
                                       ? std::copysign(kMax, v)
                                       : v;
            has_ = std::abs(clamped) <= kMax || std::isinf(clamped);
            value_f_ = static_cast<float>(clamped);
        }
    }
    // True for nodata and for non-finite values (NaN, inf), which cannot become vertices.
    bool operator()(double v) const {
        if (!std::isfinite(v)) return true;
        if (!has_) return false;
        return as_float_ ? static_cast<float>(v) == value_f_ : v == value_;
    }

  private:
    bool has_ = false;
    bool as_float_ = false;
    double value_ = 0.0;
    float value_f_ = 0.0f;
};

}  // namespace photongate::sim::gdal
