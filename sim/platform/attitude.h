// Attitude conversions for I/O: roll, pitch, heading (SBET convention, radians) ↔ the
// enu_from_body quaternion. Everything else works with quaternions.
#pragma once

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

namespace photongate::sim {

// (roll, pitch, heading) of q_enu_from_body; heading in (−π, π].
glm::dvec3 rph_from_quat_enu_from_body(const glm::dquat& q_enu_from_body);

}  // namespace photongate::sim
