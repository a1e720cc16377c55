// The platform: its pose as a function of time (true trajectory), the lever arm and boresight
// between body and instrument, and the scanner mount. Poses are ENU positions and
// enu_from_body rotations. Read-only after reading, so thread-safe.
#pragma once

#include <optional>
#include <variant>

#include "sim/core/config.h"
#include "sim/core/frames.h"
#include "sim/scanner/scan_pattern.h"

namespace photongate::sim {

// A platform held at one pose.
struct StaticPose {
    glm::dvec3 position_enu{0.0};
    double roll_rad = 0, pitch_rad = 0, heading_rad = 0;
};

using PlatformMotion = std::variant<StaticPose>;

struct PlatformConfig {
    PlatformMotion motion;
    glm::dvec3 lever_arm_body{0.0};            // instrument origin in the body frame, m
    glm::dquat q_body_from_boresight{1, 0, 0, 0};
    ScanPattern mount;
};

PlatformConfig read_platform(ConfigReader r);

// Everything about the platform and instrument at one emission time.
struct PlatformState {
    RigidTransform enu_from_body;
    RigidTransform enu_from_instr;
    glm::dvec3 mount_angles_rad{0.0};
};

PlatformState platform_state(const PlatformConfig& p, double t_s);

}  // namespace photongate::sim
