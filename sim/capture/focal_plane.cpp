#include "sim/capture/focal_plane.h"

#include <glm/geometric.hpp>

#include "sim/core/frames.h"

namespace photongate::sim {

glm::dvec3 FocalPlane::los_rx(double row, double col) const {
    return glm::normalize(glm::dvec3(u_of(row), v_of(col), 1.0));
}

ReceiverConfig read_receiver(ConfigReader r) {
    ReceiverConfig c;
    c.aperture_diameter_m = r.meters("aperture_diameter_m", std::nullopt, Range::open_closed(0, 10),
                                     "receiver aperture diameter")
                                .value();
    c.optics_transmission = r.number("optics_transmission", 1.0, Range::closed(0, 1),
                                     "receiver optics transmission (filter excluded)");
    c.filter_bandwidth_m =
        r.si("filter_bandwidth_nm", 0.0, Range::closed(0, 1000),
             "optical filter bandwidth, passing the solar background (required with the sun up)");
    c.position_instr = r.vec3("position_instr_m", glm::dvec3(0.0), Range::closed(-100, 100),
                              "receiver position in the instrument frame");
    c.q_instr_from_rx = quat_from_xyz_angles(
        r.vec3("pointing_instr_deg", glm::dvec3(0.0), Range::closed(-180, 180),
               "optical axis rotation about instrument x, y, z (applied in that order)"));
    ConfigReader fp = r.child("focal_plane", "detector array geometry");
    c.focal_plane.rows =
        uint32_t(fp.integer("rows", 1, Range::closed(1, 4096), "pixel rows (along rx +x)"));
    c.focal_plane.cols =
        uint32_t(fp.integer("cols", 1, Range::closed(1, 4096), "pixel columns (along rx +y)"));
    const bool has_xy = fp.has("ifov_x_urad") || fp.has("ifov_y_urad");
    if (has_xy && fp.has("ifov_urad"))
        fp.fail("ifov_urad", "give either ifov_urad or ifov_x_urad/ifov_y_urad, not both");
    if (has_xy) {
        c.focal_plane.ifov_x_rad = fp.radians("ifov_x_urad", std::nullopt,
                                              Range::open_closed(0, 1e5), "pixel IFOV along rows")
                                       .value();
        c.focal_plane.ifov_y_rad =
            fp.radians("ifov_y_urad", std::nullopt, Range::open_closed(0, 1e5),
                       "pixel IFOV along columns")
                .value();
        fp.declare_consumed("ifov_urad");
    } else {
        c.focal_plane.ifov_x_rad = c.focal_plane.ifov_y_rad =
            fp.radians("ifov_urad", std::nullopt, Range::open_closed(0, 1e5),
                       "pixel instantaneous field of view")
                .value();
        fp.declare_consumed("ifov_x_urad");
        fp.declare_consumed("ifov_y_urad");
    }
    return c;
}

}  // namespace photongate::sim
