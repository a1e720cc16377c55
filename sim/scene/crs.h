// The CRS that products of a run are written in (DESIGN §7): the first scene DEM's CRS, else
// the WGS84 UTM zone of the scene origin. Returned as OGC WKT (GDAL/OSR).
#pragma once

#include <string>

#include "sim/scene/scene.h"

namespace photongate::sim {

std::string products_crs_wkt(const SceneConfig& scene);
// EPSG code of the WGS84 / UTM zone containing the point (326zz north, 327zz south).
int utm_epsg_for(double lat_rad, double lon_rad);

}  // namespace photongate::sim
