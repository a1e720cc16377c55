// Georeferencing (DESIGN §7): a detection's time after emission and its pixel's line of sight,
// with the platform pose the navigation system *reported*, the mount angles, the lever arm, the
// boresight and the source/receiver poses in the instrument frame, give a point in ENU.
//   co-axial:  R = c·t/2
//   bi-static: x = rx + R·u with |x − s| + R = c·t, so R = ((ct)² − |d|²) / (2(ct + d·u)),
//              d = rx − s (exact for any offset).
// Pure functions; thread-safe.
#pragma once

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "sim/core/frames.h"
#include "sim/sim_records.h"

namespace photongate::products {

// Where the receiver and the source were, and where the receiver looked, as reconstructed from
// a pulse record's reported (or true) body pose and the file's mounting attributes.
struct PulseGeometry {
    glm::dvec3 receiver_enu{0.0}, source_enu{0.0};
    glm::dquat q_enu_from_rx{1, 0, 0, 0};
};

enum class PoseSource { kReported, kTrue };

PulseGeometry pulse_geometry(const sim::CubeHeader& h, const sim::PulseRecord& r, PoseSource which);

// Range from the receiver along unit direction u (ENU) for a path time t (s after emission).
double range_from_time(double t_s, const glm::dvec3& receiver_enu, const glm::dvec3& source_enu,
                       const glm::dvec3& u_enu);

// The ENU point of a detection at time t in the pixel whose line of sight is los_rx.
glm::dvec3 georeference(const PulseGeometry& g, const glm::dvec3& los_rx, double t_s);

}  // namespace photongate::products
