// Geodetic (WGS84) → a target CRS, through GDAL/OSR (part of the products stage's GDAL
// wrapper, STYLE §1). Heights stay ellipsoidal; they are converted to the CRS's vertical unit.
// Not thread-safe (OGRCoordinateTransformation is not): one per thread.
#pragma once

#include <glm/vec3.hpp>
#include <memory>
#include <span>
#include <string>

#include "products/raster_io.h"
#include "sim/core/geodesy.h"

namespace photongate::products {

class GeodeticToCrs {
  public:
    // `crs` must be a non-empty CrsInfo; `what` names the CRS in messages.
    GeodeticToCrs(const CrsInfo& crs, const std::string& what);
    ~GeodeticToCrs();
    GeodeticToCrs(const GeodeticToCrs&) = delete;
    GeodeticToCrs& operator=(const GeodeticToCrs&) = delete;
    // x, y in the CRS's axis units (easting, northing or lon, lat in degrees), z = ellipsoidal
    // height in the vertical unit. Throws ExternalError if OSR cannot transform the point.
    glm::dvec3 operator()(const Geodetic& g) const;
    // The same for many points with one OSR call (its per-call set-up paid once, not per point):
    // out[i] = (*this)(in[i]); out.size() must equal in.size().
    void transform(std::span<const Geodetic> in, std::span<glm::dvec3> out) const;
    // The same without the error: false if OSR cannot transform some point (out is then
    // unspecified), for callers with a fallback (the points stage's CRS patches).
    bool try_transform(std::span<const Geodetic> in, std::span<glm::dvec3> out) const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// The inverse: CRS coordinates (axis units; z in the CRS's vertical unit) → geodetic WGS84,
// h = z converted to metres (the datum's heights are kept as they are: a geoid height stays one).
class CrsToGeodetic {
  public:
    CrsToGeodetic(const CrsInfo& crs, const std::string& what);
    ~CrsToGeodetic();
    CrsToGeodetic(const CrsToGeodetic&) = delete;
    CrsToGeodetic& operator=(const CrsToGeodetic&) = delete;
    Geodetic operator()(const glm::dvec3& p) const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace photongate::products
