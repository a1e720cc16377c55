// The CRS that products of a run are written in (DESIGN §7): the first scene DEM's CRS, else
// the WGS84 UTM zone of the scene origin (UPS near the poles). Returned as OGC WKT (GDAL/OSR).
#pragma once

#include <string>

#include "sim/scene/scene.h"

namespace photongate::sim {

std::string products_crs_wkt(const SceneConfig& scene);
// EPSG code of the WGS84 grid zone containing the point: UTM (326zz north, 327zz south, with
// the Norway and Svalbard exceptions) between 80°S and 84°N, UPS beyond (5041 north, 5042
// south: easting, northing), where UTM is not defined.
int utm_epsg_for(double lat_rad, double lon_rad);

}  // namespace photongate::sim
