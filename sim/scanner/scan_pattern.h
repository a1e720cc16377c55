// Scanner mounts: the instrument's rotation relative to the body as a function of the pulse
// emission time t (s). A closed family. The mount rotation is body_from_mount =
// quat_from_xyz_angles(angles(t)) and body_from_instr = boresight · mount.
//   static:      fixed angle about body x (across-track)
//   sinusoidal:  θ(t) = A·sin(2π·f·t + φ) about body x
//   triangle:    constant-speed oscillation between ±A about body x, period 1/f, phase φ
//   conical:     boresight tilted by the off-nadir angle, rotating about body z at f
#pragma once

#include <glm/vec3.hpp>
#include <variant>

#include "sim/core/config.h"

namespace photongate::sim {

struct StaticMount {
    double angle_rad = 0.0;
};
struct SinusoidalMount {
    double amplitude_rad = 0, rate_hz = 0, phase_rad = 0;
};
struct TriangleMount {
    double amplitude_rad = 0, rate_hz = 0, phase_rad = 0;
};
struct ConicalMount {
    double off_nadir_rad = 0, rate_hz = 0, phase_rad = 0;
};
using ScanPattern = std::variant<StaticMount, SinusoidalMount, TriangleMount, ConicalMount>;

// Rotation angles (about body x, y, z; applied x, then y, then z) at time t.
glm::dvec3 mount_angles_rad(const ScanPattern& p, double t_s);

// Reads "platform.mount" (absent = static at 0).
ScanPattern read_scan_pattern(std::optional<ConfigReader> r);

}  // namespace photongate::sim
