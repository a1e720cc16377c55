#include "sim/platform/attitude.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

#include "sim/core/frames.h"

namespace photongate::sim {

glm::dvec3 rph_from_quat_enu_from_body(const glm::dquat& q) {
    // ned_from_body = Rz(ψ)·Ry(θ)·Rx(φ): R(2,0) = −sin θ, R(2,1) = sin φ cos θ, R(2,2) = cos φ cos
    // θ, R(1,0) = sin ψ cos θ, R(0,0) = cos ψ cos θ (row, column).
    const glm::dmat3 m = glm::mat3_cast(glm::conjugate(enu_from_ned()) * q);  // glm: m[column][row]
    const double r20 = m[0][2], r21 = m[1][2], r22 = m[2][2], r10 = m[0][1], r00 = m[0][0];
    const double pitch = std::asin(std::clamp(-r20, -1.0, 1.0));
    return {std::atan2(r21, r22), pitch, std::atan2(r10, r00)};
}

}  // namespace photongate::sim
