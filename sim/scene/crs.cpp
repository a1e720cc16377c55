#include "sim/scene/crs.h"

#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <algorithm>
#include <cmath>
#include <mutex>

#include "sim/core/error.h"

namespace photongate::sim {

int utm_epsg_for(double lat_rad, double lon_rad) {
    const double lon = lon_rad / kDegToRad, lat = lat_rad / kDegToRad;
    int zone = int(std::floor((lon + 180.0) / 6.0)) + 1;
    zone = std::clamp(zone, 1, 60);
    return (lat >= 0 ? 32600 : 32700) + zone;
}

std::string products_crs_wkt(const SceneConfig& scene) {
    static std::once_flag once;
    std::call_once(once, [] { GDALAllRegister(); });
    for (const auto& g : scene.geometry) {
        if (const auto* dem = std::get_if<DemGeometry>(&g)) {
            GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen(dem->path.string().c_str(), GA_ReadOnly));
            if (!ds) throw InputError(dem->path.string(), "GDAL cannot open the DEM");
            std::string wkt = ds->GetProjectionRef() ? ds->GetProjectionRef() : "";
            GDALClose(ds);
            if (!wkt.empty()) return wkt;
        }
    }
    OGRSpatialReference srs;
    const int epsg = utm_epsg_for(scene.origin.lat_rad, scene.origin.lon_rad);
    if (srs.importFromEPSG(epsg) != OGRERR_NONE)
        throw ExternalError("gdal", "OGRSpatialReference::importFromEPSG", "EPSG:" + std::to_string(epsg));
    char* wkt = nullptr;
    const char* options[] = {"FORMAT=WKT2_2019", nullptr};
    srs.exportToWkt(&wkt, options);
    std::string out = wkt ? wkt : "";
    CPLFree(wkt);
    return out;
}

}  // namespace photongate::sim
