#include "sim/platform/platform.h"

#include <fmt/format.h>

#include <glm/geometric.hpp>

#include "sim/platform/attitude.h"

namespace photongate::sim {
namespace {

// Noise channels: distinct per process and axis so no two share random numbers.
constexpr uint32_t kJitterChannel = 0x10, kDriftChannel = 0x20;

PoseNoise read_pose_noise(std::optional<ConfigReader> r, uint64_t seed, uint32_t channel,
                          const char* what) {
    PoseNoise n;
    if (!r) return n;
    const glm::dvec3 att = r->vec3("attitude_sigma_deg", glm::dvec3(0.0), Range::closed(0, 10),
                                   "standard deviation of roll, pitch, heading");
    const glm::dvec3 pos = r->vec3("position_sigma_m", glm::dvec3(0.0), Range::closed(0, 100),
                                   "standard deviation of east, north, up");
    const std::string model = r->choice("model", "gauss_markov", {"gauss_markov", "band_limited"},
                                        "spectrum of the process");
    SpectralNoise::Spectrum spectrum = SpectralNoise::Spectrum::kGaussMarkov;
    double a = 0, b = 0;
    if (model == "gauss_markov") {
        a = r->seconds("correlation_s", 1.0, Range::open_closed(0, 1e6),
                       "correlation time of the process")
                .value();
        r->declare_consumed("band_hz");
    } else {
        spectrum = SpectralNoise::Spectrum::kBandLimited;
        const auto band =
            r->numbers("band_hz", std::vector<double>{0.5, 5.0}, Range::closed(0, 1e5), 2,
                       "[low, high] frequency band of the vibration");
        if (band.size() != 2 || !(band[1] > band[0]))
            r->fail("band_hz", "must be [low, high] with high > low");
        a = band[0], b = band[1];
        r->declare_consumed("correlation_s");
    }
    for (int k = 0; k < 3; ++k) {
        n.attitude[k] = SpectralNoise(att[k], spectrum, a, b, seed, channel + k);
        n.position[k] = SpectralNoise(pos[k], spectrum, a, b, seed, channel + 3 + k);
    }
    n.active = att != glm::dvec3(0.0) || pos != glm::dvec3(0.0);
    (void)what;
    return n;
}

NavigationError read_navigation(std::optional<ConfigReader> r, uint64_t seed) {
    NavigationError e;
    if (!r) return e;
    e.position_bias_m = r->vec3("position_bias_m", glm::dvec3(0.0), Range::closed(-100, 100),
                                "GNSS bias, east, north, up");
    e.position_sigma_m = r->vec3("position_sigma_m", glm::dvec3(0.0), Range::closed(0, 100),
                                 "GNSS white noise per pulse, east, north, up");
    e.attitude_bias_rad = r->vec3("attitude_bias_deg", glm::dvec3(0.0), Range::closed(-10, 10),
                                  "INS bias, roll, pitch, heading");
    e.attitude_sigma_rad = r->vec3("attitude_sigma_deg", glm::dvec3(0.0), Range::closed(0, 10),
                                   "INS white noise per pulse, roll, pitch, heading");
    e.drift = read_pose_noise(
        r->optional_child("drift", "correlated GNSS/INS error (same keys as jitter)"), seed,
        kDriftChannel, "drift");
    e.active = e.position_bias_m != glm::dvec3(0.0) || e.position_sigma_m != glm::dvec3(0.0) ||
               e.attitude_bias_rad != glm::dvec3(0.0) || e.attitude_sigma_rad != glm::dvec3(0.0) ||
               e.drift.active;
    return e;
}

// A platform position in ENU: east and north within 50 km of the scene origin, up to 1000 km
// high (airborne to spaceborne: the tracer brings far ray origins to the scene in double,
// sim/trace/embree_scene.h).
glm::dvec3 read_platform_position(ConfigReader& r, std::string_view key, std::string_view help) {
    const glm::dvec3 p =
        r.vec3(key, std::nullopt, Range::closed(-1e6, 1e6),
               std::string(help) + "; east and north within ±50 km, up from -50 km to 1000 km");
    if (std::abs(p.x) > 5e4 || std::abs(p.y) > 5e4)
        r.fail(key, fmt::format("east {:g} m, north {:g} m: must be within ±50 km of the scene "
                                "origin (up may be up to 1000 km)",
                                p.x, p.y));
    if (p.z < -5e4)
        r.fail(key,
               fmt::format(
                   "up {:g} m: must be at least -50 km (the platform flies above the scene)", p.z));
    return p;
}

std::vector<FlightLine> read_flight_lines(ConfigReader& r) {
    std::vector<FlightLine> lines;
    double next_start = 0.0;
    for (ConfigReader l : r.objects("flight_lines", 1, "straight, level flight lines")) {
        FlightLine base;
        base.start_enu =
            read_platform_position(l, "start_enu_m", "where the line starts (z = altitude)");
        base.heading_rad = l.radians("heading_deg", std::nullopt, Range::closed(-360, 360),
                                     "track, clockwise from north")
                               .value();
        base.speed_mps = l.si("speed_mps", std::nullopt, Range::open_closed(0, 1e4),
                              "ground speed (to orbital speeds)");
        base.length_m =
            l.meters("length_m", std::nullopt, Range::open_closed(0, 1e5), "line length").value();
        const bool has_start = l.has("start_s");
        const double start =
            l.seconds("start_s", next_start, Range::closed(-1e9, 1e9), "time at the line's start")
                .value();
        const int64_t count =
            l.integer("count", 1, Range::closed(1, 1000), "parallel lines generated from this one");
        const double spacing =
            l.meters("spacing_m", 0.0, Range::closed(0, 1e5),
                     "distance between parallel lines, to the right of the track")
                .value();
        if (count > 1 && spacing <= 0) l.fail("spacing_m", "must be > 0 when count > 1");
        const bool alternate =
            l.boolean("alternate", true, "fly every other parallel line in the opposite direction");
        const double turn =
            l.seconds("turn_s", 10.0, Range::closed(0, 1e5), "time between consecutive lines")
                .value();
        double t = start;
        (void)has_start;
        const glm::dvec3 right(std::cos(base.heading_rad), -std::sin(base.heading_rad), 0.0);
        for (int64_t k = 0; k < count; ++k) {
            FlightLine line = base;
            line.start_enu = base.start_enu + double(k) * spacing * right;
            if (alternate && k % 2 == 1) {
                line.start_enu += base.length_m * base.direction_enu();
                line.heading_rad = base.heading_rad + kPi;
            }
            line.start_s = t;
            line.id = uint32_t(lines.size());
            if (!lines.empty() && line.start_s < lines.back().end_s())
                l.fail("start_s",
                       fmt::format("line {} starts at {:g} s, before line {} ends at {:g} s",
                                   line.id, line.start_s, line.id - 1, lines.back().end_s()));
            lines.push_back(line);
            t = line.end_s() + turn;
        }
        next_start = t;
    }
    return lines;
}

void add_noise(const PoseNoise& n, double t, glm::dvec3& rph, glm::dvec3& p) {
    if (!n.active) return;
    for (int k = 0; k < 3; ++k) rph[k] += n.attitude[k](t), p[k] += n.position[k](t);
}

}  // namespace

PlatformConfig read_platform(ConfigReader r, const LocalFrame& frame, uint64_t seed) {
    PlatformConfig p;
    p.seed = seed;
    const int kinds = r.has("static") + r.has("flight_lines") + r.has("trajectory");
    if (kinds != 1) {
        r.declare_consumed("static");
        const char* key =
            kinds == 0 ? "static" : (r.has("trajectory") ? "trajectory" : "flight_lines");
        r.fail(key,
               "give exactly one of platform.static, platform.flight_lines, platform.trajectory");
    }
    if (auto s = r.optional_child("static", "a platform held at one pose")) {
        StaticPose pose;
        pose.position_enu = read_platform_position(*s, "position_enu_m", "platform position");
        pose.roll_rad =
            s->radians("roll_deg", 0.0, Range::closed(-180, 180), "roll (right wing down positive)")
                .value();
        pose.pitch_rad =
            s->radians("pitch_deg", 0.0, Range::closed(-90, 90), "pitch (nose up positive)")
                .value();
        pose.heading_rad = s->radians("heading_deg", 0.0, Range::closed(-360, 360),
                                      "heading, clockwise from north")
                               .value();
        p.motion = pose;
    } else if (r.has("flight_lines")) {
        p.motion = FlightPlan(read_flight_lines(r));
    } else {
        ConfigReader t = r.child("trajectory", "a navigation file");
        const auto path =
            t.path("path", "CSV: time_s, lat_deg, lon_deg, h_m, roll_deg, pitch_deg, heading_deg");
        const std::string interp =
            t.choice("interpolation", "cubic", {"cubic", "linear"}, "position interpolation");
        std::error_code ec;
        if (!std::filesystem::is_regular_file(path, ec))
            t.fail("path", "no such file: " + path.string());
        p.motion = load_trajectory_csv(path, frame, interp == "cubic");
    }
    p.lever_arm_body = r.vec3("lever_arm_body_m", glm::dvec3(0.0), Range::closed(-100, 100),
                              "instrument origin in the body frame");
    p.q_body_from_boresight =
        quat_from_xyz_angles(r.vec3("boresight_deg", glm::dvec3(0.0), Range::closed(-180, 180),
                                    "instrument mounting rotation about body x, y, z"));
    p.mount = read_scan_pattern(r.optional_child("mount", "scanner mount"));
    p.jitter =
        read_pose_noise(r.optional_child("jitter", "platform instability applied to the true pose"),
                        seed, kJitterChannel, "jitter");
    p.navigation = read_navigation(
        r.optional_child("navigation_error", "GNSS/INS errors of the reported pose"), seed);
    return p;
}

PlatformState platform_state(const PlatformConfig& p, double t, uint64_t pulse) {
    PlatformState s;
    Pose pose = std::visit(
        [&](const auto& m) -> Pose {
            using T = std::decay_t<decltype(m)>;
            if constexpr (std::is_same_v<T, StaticPose>) {
                return {m.position_enu,
                        quat_enu_from_body_rph(m.roll_rad, m.pitch_rad, m.heading_rad)};
            } else {
                return m.at(t);
            }
        },
        p.motion);
    if (const auto* plan = std::get_if<FlightPlan>(&p.motion)) s.flight_line = plan->line_at(t);
    glm::dvec3 rph = rph_from_quat_enu_from_body(pose.q_enu_from_body);
    glm::dvec3 pos = pose.position_enu;
    if (p.jitter.active) {
        add_noise(p.jitter, t, rph, pos);
        pose = {pos, quat_enu_from_body_rph(rph.x, rph.y, rph.z)};
    }
    s.enu_from_body = {pose.q_enu_from_body, pose.position_enu};
    s.reported_enu_from_body = s.enu_from_body;
    if (p.navigation.active) {
        const NavigationError& e = p.navigation;
        glm::dvec3 r = rph + e.attitude_bias_rad, q = pos + e.position_bias_m;
        add_noise(e.drift, t, r, q);
        for (int k = 0; k < 3; ++k) {
            r[k] += white_noise(e.attitude_sigma_rad[k], p.seed, pulse, 0x40 + k);
            q[k] += white_noise(e.position_sigma_m[k], p.seed, pulse, 0x48 + k);
        }
        s.reported_enu_from_body = {quat_enu_from_body_rph(r.x, r.y, r.z), q};
    }
    s.mount_angles_rad = mount_angles_rad(p.mount, t);
    const RigidTransform body_from_instr{
        p.q_body_from_boresight * quat_from_xyz_angles(s.mount_angles_rad), p.lever_arm_body};
    s.enu_from_instr = s.enu_from_body * body_from_instr;
    return s;
}

std::vector<std::pair<double, double>> platform_time_spans(const PlatformConfig& p) {
    std::vector<std::pair<double, double>> spans;
    if (const auto* plan = std::get_if<FlightPlan>(&p.motion))
        for (const auto& l : plan->lines()) spans.push_back({l.start_s, l.end_s()});
    if (const auto* traj = std::get_if<SampledTrajectory>(&p.motion))
        spans.push_back({traj->t_begin(), traj->t_end()});
    return spans;
}

}  // namespace photongate::sim
