#include "products/georef.h"

#include <cmath>
#include <glm/geometric.hpp>

#include "sim/core/units.h"

namespace photongate::products {

PulseGeometry pulse_geometry(const sim::CubeHeader& h, const sim::PulseRecord& r,
                             PoseSource which) {
    const RigidTransform enu_from_body =
        which == PoseSource::kReported
            ? RigidTransform{r.reported_q_enu_from_body, r.reported_position_enu}
            : RigidTransform{r.q_enu_from_body, r.platform_position_enu};
    const RigidTransform body_from_instr{
        h.q_body_from_boresight * quat_from_xyz_angles(r.mount_angles_rad), h.lever_arm_body_m};
    const RigidTransform enu_from_instr = enu_from_body * body_from_instr;
    PulseGeometry g;
    const RigidTransform enu_from_rx =
        enu_from_instr * RigidTransform{h.q_instr_from_rx, h.receiver_position_instr_m};
    g.receiver_enu = enu_from_rx.translation;
    g.q_enu_from_rx = enu_from_rx.rotation;
    g.source_enu = enu_from_instr.apply_point(h.source_position_instr_m);
    return g;
}

double range_from_time(double t, const glm::dvec3& rx, const glm::dvec3& s, const glm::dvec3& u) {
    const double L = kSpeedOfLight_mps * t;
    const glm::dvec3 d = rx - s;
    const double dd = glm::dot(d, d);
    if (dd == 0.0) return 0.5 * L;
    return (L * L - dd) / (2.0 * (L + glm::dot(d, u)));
}

glm::dvec3 georeference(const PulseGeometry& g, const glm::dvec3& los_rx, double t) {
    const glm::dvec3 u = g.q_enu_from_rx * los_rx;
    return g.receiver_enu + range_from_time(t, g.receiver_enu, g.source_enu, u) * u;
}

}  // namespace photongate::products
