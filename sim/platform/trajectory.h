// Platform trajectories: where the body is and how it is oriented at any time on the
// trajectory's time axis (e.g. GPS seconds of week). Two kinds, one interface:
//   SampledTrajectory  a navigation file (CSV: time_s, lat_deg, lon_deg, h_m, roll_deg,
//                      pitch_deg, heading_deg), positions converted to ENU at load and
//                      interpolated linearly or by cubic Hermite (Catmull–Rom tangents);
//                      attitude by quaternion slerp. Times outside the samples are errors.
//   FlightPlan         straight lines at constant ground speed and altitude, level flight.
// Read-only after construction: thread-safe.
#pragma once

#include <filesystem>
#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>
#include <string>
#include <vector>

#include "sim/core/geodesy.h"

namespace photongate::sim {

struct Pose {
    glm::dvec3 position_enu{0.0};
    glm::dquat q_enu_from_body{1, 0, 0, 0};
};

struct PoseSample {
    double t_s = 0.0;
    Pose pose;
};

class SampledTrajectory {
  public:
    SampledTrajectory() = default;
    SampledTrajectory(std::vector<PoseSample> samples, bool cubic, std::string source);
    // Throws InputError when t is outside [t_begin, t_end].
    Pose at(double t_s) const;
    double t_begin() const { return samples_.front().t_s; }
    double t_end() const { return samples_.back().t_s; }
    const std::vector<PoseSample>& samples() const { return samples_; }
    const std::string& source() const { return source_; }

  private:
    std::vector<PoseSample> samples_;
    bool cubic_ = true;
    std::string source_;
};

// Reads a trajectory CSV (a header row names the columns, any order; '#' starts a comment).
SampledTrajectory load_trajectory_csv(const std::filesystem::path& path, const LocalFrame& frame,
                                      bool cubic);

// One straight, level flight line; the body's heading is the line's.
struct FlightLine {
    glm::dvec3 start_enu{0.0};
    double heading_rad = 0.0, speed_mps = 50.0, length_m = 100.0;
    double start_s = 0.0;  // when the platform is at start_enu
    uint32_t id = 0;
    double end_s() const { return start_s + length_m / speed_mps; }
    glm::dvec3 direction_enu() const;
};

class FlightPlan {
  public:
    FlightPlan() = default;
    explicit FlightPlan(std::vector<FlightLine> lines) : lines_(std::move(lines)) {}
    // Index of the line flown at t, or -1 (before, between or after the lines).
    int line_at(double t_s) const;
    // Throws InputError when no line is flown at t.
    Pose at(double t_s) const;
    const std::vector<FlightLine>& lines() const { return lines_; }

  private:
    std::vector<FlightLine> lines_;
};

}  // namespace photongate::sim
