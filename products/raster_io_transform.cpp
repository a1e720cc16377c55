#include "products/raster_io_transform.h"

#include <fmt/format.h>
#include <ogr_spatialref.h>

#include "sim/core/check.h"
#include "sim/core/error.h"
#include "sim/core/units.h"

namespace photongate::products {

struct GeodeticToCrs::Impl {
    OGRSpatialReference geo, target;
    std::unique_ptr<OGRCoordinateTransformation> ct;
    double vertical_unit_m = 1.0;
    std::string what;
};

GeodeticToCrs::GeodeticToCrs(const CrsInfo& crs, const std::string& what)
    : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    m.what = what;
    if (crs.empty()) throw InputError(what, "no CRS to transform to");
    m.geo.SetWellKnownGeogCS("WGS84");
    m.geo.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    if (m.target.importFromWkt(crs.wkt.c_str()) != OGRERR_NONE)
        throw ExternalError("gdal", "OGRSpatialReference::importFromWkt",
                            what + ": cannot parse the CRS");
    m.target.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    m.ct.reset(OGRCreateCoordinateTransformation(&m.geo, &m.target));
    if (!m.ct)
        throw ExternalError("gdal", "OGRCreateCoordinateTransformation",
                            what + ": no transformation from WGS84");
    m.vertical_unit_m = crs.vertical_unit_m > 0 ? crs.vertical_unit_m : 1.0;
}

GeodeticToCrs::~GeodeticToCrs() = default;

glm::dvec3 GeodeticToCrs::operator()(const Geodetic& g) const {
    double x = g.lon_rad / kDegToRad, y = g.lat_rad / kDegToRad, z = 0.0;
    if (!impl_->ct->Transform(1, &x, &y, &z))
        throw ExternalError("gdal", "OGRCoordinateTransformation::Transform",
                            fmt::format("{}: lat {:.9f}, lon {:.9f}", impl_->what,
                                        g.lat_rad / kDegToRad, g.lon_rad / kDegToRad));
    return {x, y, g.h_m / impl_->vertical_unit_m};
}

namespace {

// One OSR call for a block; the index of the first point it could not transform, or n.
size_t transform_block(OGRCoordinateTransformation& ct, double vertical_unit_m,
                       std::span<const Geodetic> in, std::span<glm::dvec3> out) {
    PG_CHECK_OP(in.size(), ==, out.size());
    const size_t n = in.size();
    if (n == 0) return 0;
    std::vector<double> x(n), y(n), z(n, 0.0);
    std::vector<int> ok(n, 0);
    for (size_t i = 0; i < n; ++i)
        x[i] = in[i].lon_rad / kDegToRad, y[i] = in[i].lat_rad / kDegToRad;
    ct.Transform(int(n), x.data(), y.data(), z.data(), ok.data());  // ok[i] per point
    for (size_t i = 0; i < n; ++i) {
        if (!ok[i]) return i;
        out[i] = {x[i], y[i], in[i].h_m / vertical_unit_m};
    }
    return n;
}

}  // namespace

void GeodeticToCrs::transform(std::span<const Geodetic> in, std::span<glm::dvec3> out) const {
    const size_t bad = transform_block(*impl_->ct, impl_->vertical_unit_m, in, out);
    if (bad < in.size())
        throw ExternalError("gdal", "OGRCoordinateTransformation::Transform",
                            fmt::format("{}: lat {:.9f}, lon {:.9f}", impl_->what,
                                        in[bad].lat_rad / kDegToRad, in[bad].lon_rad / kDegToRad));
}

bool GeodeticToCrs::try_transform(std::span<const Geodetic> in, std::span<glm::dvec3> out) const {
    return transform_block(*impl_->ct, impl_->vertical_unit_m, in, out) == in.size();
}

struct CrsToGeodetic::Impl {
    OGRSpatialReference geo, source;
    std::unique_ptr<OGRCoordinateTransformation> ct;
    double vertical_unit_m = 1.0;
    std::string what;
};

CrsToGeodetic::CrsToGeodetic(const CrsInfo& crs, const std::string& what)
    : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    m.what = what;
    if (crs.empty()) throw InputError(what, "no CRS to transform from");
    m.geo.SetWellKnownGeogCS("WGS84");
    m.geo.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    if (m.source.importFromWkt(crs.wkt.c_str()) != OGRERR_NONE)
        throw ExternalError("gdal", "OGRSpatialReference::importFromWkt",
                            what + ": cannot parse the CRS");
    m.source.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    m.ct.reset(OGRCreateCoordinateTransformation(&m.source, &m.geo));
    if (!m.ct)
        throw ExternalError("gdal", "OGRCreateCoordinateTransformation",
                            what + ": no transformation to WGS84");
    m.vertical_unit_m = crs.vertical_unit_m > 0 ? crs.vertical_unit_m : 1.0;
}

CrsToGeodetic::~CrsToGeodetic() = default;

Geodetic CrsToGeodetic::operator()(const glm::dvec3& p) const {
    double x = p.x, y = p.y, z = 0.0;
    if (!impl_->ct->Transform(1, &x, &y, &z))
        throw ExternalError("gdal", "OGRCoordinateTransformation::Transform",
                            fmt::format("{}: x {:.3f}, y {:.3f}", impl_->what, p.x, p.y));
    return Geodetic{y * kDegToRad, x * kDegToRad, p.z * impl_->vertical_unit_m};
}

}  // namespace photongate::products
