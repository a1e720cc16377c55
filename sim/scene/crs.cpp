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
    if (lat > 84.0) return 5041;   // WGS 84 / UPS North (E,N)
    if (lat < -80.0) return 5042;  // WGS 84 / UPS South (E,N)
    int zone = int(std::floor((lon + 180.0) / 6.0)) + 1;
    zone = std::clamp(zone, 1, 60);
    // The grid's exceptions: zone 32 widened over south-west Norway, and Svalbard's 31/33/35/37.
    if (lat >= 56.0 && lat < 64.0 && lon >= 3.0 && lon < 12.0) zone = 32;
    if (lat >= 72.0) {
        if (lon >= 0.0 && lon < 9.0)
            zone = 31;
        else if (lon >= 9.0 && lon < 21.0)
            zone = 33;
        else if (lon >= 21.0 && lon < 33.0)
            zone = 35;
        else if (lon >= 33.0 && lon < 42.0)
            zone = 37;
    }
    return (lat >= 0 ? 32600 : 32700) + zone;
}

std::string products_crs_wkt(const SceneConfig& scene) {
    static std::once_flag once;
    std::call_once(once, [] { GDALAllRegister(); });
    for (const auto& g : scene.geometry) {
        if (const auto* dem = std::get_if<DemGeometry>(&g)) {
            GDALDataset* ds =
                static_cast<GDALDataset*>(GDALOpen(dem->path.string().c_str(), GA_ReadOnly));
            if (!ds) throw InputError(dem->path.string(), "GDAL cannot open the DEM");
            std::string wkt = ds->GetProjectionRef() ? ds->GetProjectionRef() : "";
            GDALClose(ds);
            if (!wkt.empty()) return wkt;
        }
    }
    OGRSpatialReference srs;
    const int epsg = utm_epsg_for(scene.origin.lat_rad, scene.origin.lon_rad);
    if (srs.importFromEPSG(epsg) != OGRERR_NONE)
        throw ExternalError("gdal", "OGRSpatialReference::importFromEPSG",
                            "EPSG:" + std::to_string(epsg));
    char* wkt = nullptr;
    const char* options[] = {"FORMAT=WKT2_2019", nullptr};
    srs.exportToWkt(&wkt, options);
    std::string out = wkt ? wkt : "";
    CPLFree(wkt);
    return out;
}

}  // namespace photongate::sim
