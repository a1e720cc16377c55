#include "sim/core/geodesy.h"

#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/LocalCartesian.hpp>

#include "sim/core/units.h"

namespace photongate {

struct LocalFrame::Impl {
    GeographicLib::LocalCartesian lc;
};

LocalFrame::LocalFrame(const Geodetic& origin)
    : origin_(origin),
      impl_(std::make_unique<Impl>(
          Impl{GeographicLib::LocalCartesian(origin.lat_rad / kDegToRad, origin.lon_rad / kDegToRad,
                                             origin.h_m, GeographicLib::Geocentric::WGS84())})) {}

LocalFrame::LocalFrame(const LocalFrame& o)
    : origin_(o.origin_), impl_(std::make_unique<Impl>(*o.impl_)) {}
LocalFrame& LocalFrame::operator=(const LocalFrame& o) {
    origin_ = o.origin_;
    impl_ = std::make_unique<Impl>(*o.impl_);
    return *this;
}
LocalFrame::~LocalFrame() = default;

glm::dvec3 LocalFrame::enu_from_geodetic(const Geodetic& g) const {
    glm::dvec3 p;
    impl_->lc.Forward(g.lat_rad / kDegToRad, g.lon_rad / kDegToRad, g.h_m, p.x, p.y, p.z);
    return p;
}

Geodetic LocalFrame::geodetic_from_enu(const glm::dvec3& p) const {
    double lat, lon, h;
    impl_->lc.Reverse(p.x, p.y, p.z, lat, lon, h);
    return {lat * kDegToRad, lon * kDegToRad, h};
}

glm::dvec3 LocalFrame::ecef_from_enu(const glm::dvec3& p) const {
    const Geodetic g = geodetic_from_enu(p);
    glm::dvec3 x;
    GeographicLib::Geocentric::WGS84().Forward(g.lat_rad / kDegToRad, g.lon_rad / kDegToRad, g.h_m,
                                               x.x, x.y, x.z);
    return x;
}

}  // namespace photongate
