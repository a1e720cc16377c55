#include "sim/scene/gdal_support.h"

#include <fmt/format.h>

#include <filesystem>
#include <mutex>

#include "sim/core/error.h"

namespace photongate::sim::gdal {

void init() {
    static std::once_flag once;
    std::call_once(once, [] { GDALAllRegister(); });
}

std::string message() {
    const char* msg = CPLGetLastErrorMsg();
    std::string s = (msg && *msg) ? msg : "no details from GDAL";
    CPLErrorReset();
    return s;
}

TransformPtr make_transform(const OGRSpatialReference& from, const OGRSpatialReference& to,
                            const std::string& file, const char* what) {
    CPLErrorReset();
    TransformPtr ct(OGRCreateCoordinateTransformation(&from, &to));
    if (!ct)
        throw ExternalError("gdal", "OGRCreateCoordinateTransformation",
                            fmt::format("{}: {}: {}", file, what, message()));
    return ct;
}

DatasetPtr open_raster(const std::string& file) {
    init();
    DatasetPtr ds(GDALDataset::FromHandle(
        GDALOpenEx(file.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY, nullptr, nullptr, nullptr)));
    if (!ds) {
        std::error_code ec;
        if (!file.starts_with("/vsi") && !std::filesystem::exists(file, ec))
            throw InputError(file, "file not found");
        throw InputError(file, fmt::format("GDALOpenEx: cannot open as a raster: {}", message()));
    }
    return ds;
}

OGRSpatialReference wgs84_geographic() {
    OGRSpatialReference geo;
    CPLErrorReset();
    if (geo.importFromEPSG(4979) != OGRERR_NONE && geo.importFromEPSG(4326) != OGRERR_NONE)
        throw ExternalError("gdal", "OGRSpatialReference::importFromEPSG(4326)", message());
    geo.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    return geo;
}

std::string wkt_of(const OGRSpatialReference& srs) {
    char* wkt = nullptr;
    const char* const options[] = {"FORMAT=WKT2_2019", nullptr};
    std::string out;
    if (srs.exportToWkt(&wkt, options) == OGRERR_NONE && wkt) out = wkt;
    CPLFree(wkt);
    return out;
}

}  // namespace photongate::sim::gdal
