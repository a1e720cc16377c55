#include "sim/platform/platform.h"

namespace photongate::sim {

PlatformConfig read_platform(ConfigReader r) {
    PlatformConfig p;
    if (r.has("flight_lines") || r.has("trajectory")) {
        const char* key = r.has("flight_lines") ? "flight_lines" : "trajectory";
        r.declare_consumed(key);
        r.fail(key, "moving platforms are not implemented yet; use platform.static");
    }
    ConfigReader s = r.child("static", "a platform held at one pose");
    StaticPose pose;
    pose.position_enu = s.vec3("position_enu_m", std::nullopt, Range::closed(-5e4, 5e4), "platform position");
    pose.roll_rad = s.radians("roll_deg", 0.0, Range::closed(-180, 180), "roll (right wing down positive)").value();
    pose.pitch_rad = s.radians("pitch_deg", 0.0, Range::closed(-90, 90), "pitch (nose up positive)").value();
    pose.heading_rad = s.radians("heading_deg", 0.0, Range::closed(-360, 360), "heading, clockwise from north").value();
    p.motion = pose;
    p.lever_arm_body = r.vec3("lever_arm_body_m", glm::dvec3(0.0), Range::closed(-100, 100),
                              "instrument origin in the body frame");
    p.q_body_from_boresight = quat_from_xyz_angles(r.vec3("boresight_deg", glm::dvec3(0.0), Range::closed(-180, 180),
                                                          "instrument mounting rotation about body x, y, z"));
    p.mount = read_scan_pattern(r.optional_child("mount", "scanner mount"));
    return p;
}

PlatformState platform_state(const PlatformConfig& p, double t) {
    PlatformState s;
    const auto& pose = std::get<StaticPose>(p.motion);
    s.enu_from_body = {quat_enu_from_body_rph(pose.roll_rad, pose.pitch_rad, pose.heading_rad), pose.position_enu};
    s.mount_angles_rad = mount_angles_rad(p.mount, t);
    const RigidTransform body_from_instr{p.q_body_from_boresight * quat_from_xyz_angles(s.mount_angles_rad),
                                         p.lever_arm_body};
    s.enu_from_instr = s.enu_from_body * body_from_instr;
    return s;
}

}  // namespace photongate::sim
