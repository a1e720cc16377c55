// Coordinate frames, defined once. All frames are right-handed.
//
//   _enu    local tangent plane at the scene origin (GeographicLib LocalCartesian): x east, y
//   north,
//           z up, metres, double. The world frame of the simulator.
//   _scene  Embree's float frame: ENU minus the scene origin's ENU position (which is the ENU
//           origin itself, so only the precision changes). Used only at the trace boundary.
//   _body   platform body: x forward, y right, z down. Attitude roll φ, pitch θ, heading ψ
//           (heading clockwise from north), SBET convention: ned_from_body = Rz(ψ)·Ry(θ)·Rx(φ).
//   _instr  scanner head: at zero mount angles equal to _body rotated by the boresight angles;
//           +z is the boresight (down when the platform is level).
//   _src    laser source: +z along the beam axis; placed and pointed in _instr.
//   _rx     receiver: +z along the optical axis; focal-plane rows along +x, columns along +y.
//
// Transforms are named destination_from_source and compose right to left:
// enu_from_instr = enu_from_body * body_from_instr.
#pragma once

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

namespace photongate {

// A rigid transform: p_dst = rotation · p_src + translation. Quaternions are unit, double.
struct RigidTransform {
    glm::dquat rotation{1.0, 0.0, 0.0, 0.0};
    glm::dvec3 translation{0.0};

    glm::dvec3 apply_point(const glm::dvec3& p) const { return rotation * p + translation; }
    glm::dvec3 apply_dir(const glm::dvec3& d) const { return rotation * d; }
    RigidTransform operator*(const RigidTransform& o) const {
        return {rotation * o.rotation, rotation * o.translation + translation};
    }
    RigidTransform inverse() const {
        const glm::dquat inv = glm::conjugate(rotation);
        return {inv, -(inv * translation)};
    }
};

inline glm::dquat quat_about_x(double a) {
    return glm::angleAxis(a, glm::dvec3(1, 0, 0));
}
inline glm::dquat quat_about_y(double a) {
    return glm::angleAxis(a, glm::dvec3(0, 1, 0));
}
inline glm::dquat quat_about_z(double a) {
    return glm::angleAxis(a, glm::dvec3(0, 0, 1));
}

// enu_from_ned: swap x/y, negate z (a rotation: the 180° turn about the (1,1,0)/√2 axis).
inline glm::dquat enu_from_ned() {
    return glm::angleAxis(3.14159265358979323846, glm::normalize(glm::dvec3(1, 1, 0)));
}

// Attitude as in SBET-style navigation: ned_from_body = Rz(heading)·Ry(pitch)·Rx(roll), radians.
inline glm::dquat quat_enu_from_body_rph(double roll_rad, double pitch_rad, double heading_rad) {
    return enu_from_ned() * quat_about_z(heading_rad) * quat_about_y(pitch_rad) *
           quat_about_x(roll_rad);
}

// Rotations given as three angles about the local x, y, z axes (applied x first), radians:
// dst_from_src = Rz(az)·Ry(ay)·Rx(ax). Used for boresight and source/receiver pointing.
inline glm::dquat quat_from_xyz_angles(const glm::dvec3& angles_rad) {
    return quat_about_z(angles_rad.z) * quat_about_y(angles_rad.y) * quat_about_x(angles_rad.x);
}

}  // namespace photongate
