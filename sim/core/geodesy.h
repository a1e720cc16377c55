// Geodesy: the local ENU tangent plane at the scene origin (GeographicLib LocalCartesian, WGS84).
// Earth curvature is exact: conversions are done point by point. Thread-safe after construction.
#pragma once

#include <glm/vec3.hpp>
#include <memory>

namespace photongate {

// Geodetic position on WGS84: latitude and longitude in radians, ellipsoidal height in metres.
struct Geodetic {
    double lat_rad = 0.0;
    double lon_rad = 0.0;
    double h_m = 0.0;
};

class LocalFrame {
  public:
    explicit LocalFrame(const Geodetic& origin);
    LocalFrame(const LocalFrame&);
    LocalFrame& operator=(const LocalFrame&);
    ~LocalFrame();

    const Geodetic& origin() const { return origin_; }
    glm::dvec3 enu_from_geodetic(const Geodetic& g) const;
    Geodetic geodetic_from_enu(const glm::dvec3& p_enu) const;
    glm::dvec3 ecef_from_enu(const glm::dvec3& p_enu) const;

  private:
    struct Impl;
    Geodetic origin_;
    std::unique_ptr<Impl> impl_;
};

}  // namespace photongate
