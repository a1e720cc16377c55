// The platform: its true pose as a function of time (static, a navigation file or generated
// flight lines, plus optional jitter), the pose a real system would report (true + GNSS/INS
// errors), the lever arm and boresight between body and instrument, and the scanner mount.
// Poses are ENU positions and enu_from_body rotations. Read-only after reading: thread-safe.
#pragma once

#include <array>
#include <optional>
#include <variant>

#include "sim/core/config.h"
#include "sim/core/frames.h"
#include "sim/core/geodesy.h"
#include "sim/platform/noise.h"
#include "sim/platform/trajectory.h"
#include "sim/scanner/scan_pattern.h"

namespace photongate::sim {

// A platform held at one pose.
struct StaticPose {
    glm::dvec3 position_enu{0.0};
    double roll_rad = 0, pitch_rad = 0, heading_rad = 0;
};

using PlatformMotion = std::variant<StaticPose, SampledTrajectory, FlightPlan>;

// Correlated errors on roll, pitch, heading (rad) and east, north, up (m).
struct PoseNoise {
    std::array<SpectralNoise, 3> attitude, position;
    bool active = false;
};

// What a GNSS/INS would report: true + bias + white noise (per pulse) + correlated drift.
struct NavigationError {
    glm::dvec3 position_bias_m{0.0}, position_sigma_m{0.0};      // east, north, up
    glm::dvec3 attitude_bias_rad{0.0}, attitude_sigma_rad{0.0};  // roll, pitch, heading
    PoseNoise drift;
    bool active = false;
};

struct PlatformConfig {
    PlatformMotion motion;
    glm::dvec3 lever_arm_body{0.0};  // instrument origin in the body frame, m
    glm::dquat q_body_from_boresight{1, 0, 0, 0};
    ScanPattern mount;
    PoseNoise jitter;            // applied to the true pose
    NavigationError navigation;  // reported = true + these
    uint64_t seed = 0;
};

// Reads "platform". `frame` converts trajectory files to ENU; `seed` keys the noise processes.
PlatformConfig read_platform(ConfigReader r, const LocalFrame& frame, uint64_t seed);

// Everything about the platform and instrument at one emission time.
struct PlatformState {
    RigidTransform enu_from_body;   // true, with jitter
    RigidTransform enu_from_instr;  // true
    glm::dvec3 mount_angles_rad{0.0};
    RigidTransform reported_enu_from_body;  // what the navigation system reports
    int32_t flight_line = -1;               // −1 when not on a generated line
};

// Throws InputError when t is outside the trajectory.
PlatformState platform_state(const PlatformConfig& p, double t_s, uint64_t pulse = 0);

// The time spans the motion covers (one per flight line; one for a trajectory; none = always).
std::vector<std::pair<double, double>> platform_time_spans(const PlatformConfig& p);

}  // namespace photongate::sim
