#include "sim/platform/trajectory.h"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <glm/geometric.hpp>
#include <random>
#include <string>
#include <vector>

#include "sim/core/error.h"
#include "sim/core/frames.h"
#include "sim/core/geodesy.h"
#include "sim/core/units.h"
#include "sim/platform/attitude.h"
#include "tests/support/frame_support.h"
#include "tests/support/test_support.h"

namespace photongate::sim {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// Positions of a few km are exact to ~1e-12 m in double; 1e-9 m leaves room for the geodesy.
constexpr double kPosTol = 1e-9;
// Unit quaternions from a few products and a slerp: a few ulps.
constexpr double kQuatTol = 1e-12;

constexpr double kOriginLatDeg = 43.0, kOriginLonDeg = -77.6, kOriginHeightM = 150.0;

LocalFrame test_frame() {
    return test::frame_at_deg(kOriginLatDeg, kOriginLonDeg, kOriginHeightM);
}

double deg(double d) {
    return d * kDegToRad;
}

using test::expect_vec_near;

// q and −q are the same rotation: distance to the nearer of the two.
double quat_distance(const glm::dquat& a, const glm::dquat& b) {
    auto norm = [](const glm::dquat& q) {
        return std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    };
    return std::min(norm(a - b), norm(a + b));
}

// Difference of two angles in (−π, π].
double angle_diff(double a, double b) {
    return std::remainder(a - b, 2.0 * kPi);
}

std::string input_error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const InputError& e) {
        return e.what();
    } catch (const std::exception& e) {
        return std::string("wrong exception type: ") + e.what();
    }
    return "no exception";
}

using photongate::test::TempDir;

// ---- CSV loading ----

struct NavRow {
    double t, lat, lon, h, roll, pitch, heading;
};

const std::vector<NavRow> kRows = {
    {100.0, 43.0010, -77.6020, 650.0, 1.0, -2.0, 45.0},
    {100.5, 43.0012, -77.6015, 651.5, 1.5, -1.5, 46.0},
    {101.0, 43.0014, -77.6010, 653.0, 2.0, -1.0, 47.5},
    {101.5, 43.0016, -77.6005, 654.0, 2.5, -0.5, 49.0},
};

void expect_rows_loaded(const SampledTrajectory& traj, const LocalFrame& frame) {
    ASSERT_EQ(traj.samples().size(), kRows.size());
    for (size_t i = 0; i < kRows.size(); ++i) {
        const NavRow& r = kRows[i];
        const PoseSample& s = traj.samples()[i];
        EXPECT_EQ(s.t_s, r.t);
        expect_vec_near(s.pose.position_enu, frame.enu_from_geodetic({deg(r.lat), deg(r.lon), r.h}),
                        kPosTol);
        EXPECT_LT(quat_distance(s.pose.q_enu_from_body,
                                quat_enu_from_body_rph(deg(r.roll), deg(r.pitch), deg(r.heading))),
                  kQuatTol);
    }
}

TEST(TrajectoryCsv, ReadsColumnsInAnyOrderWithCommentsBlankLinesAndExtraColumns) {
    TempDir dir;
    std::string text =
        "# exported navigation\n\n heading_deg , time_s,h_m,quality, "
        "lon_deg,pitch_deg,lat_deg,roll_deg\n";
    for (const NavRow& r : kRows)
        text += fmt::format("{}, {},{},4,{},{},{} ,{}  # fix ok\n", r.heading, r.t, r.h, r.lon,
                            r.pitch, r.lat, r.roll) +
                "   \t\n# between samples\n";
    const LocalFrame frame = test_frame();
    const SampledTrajectory traj = load_trajectory_csv(dir.write("nav.csv", text), frame, true);
    expect_rows_loaded(traj, frame);
    EXPECT_EQ(traj.t_begin(), 100.0);
    EXPECT_EQ(traj.t_end(), 101.5);
    EXPECT_THAT(traj.source(), HasSubstr("nav.csv"));
}

TEST(TrajectoryCsv, ReadsCrlfLineEndings) {
    TempDir dir;
    std::string text =
        "# windows export\r\ntime_s,lat_deg,lon_deg,h_m,roll_deg,pitch_deg,heading_deg\r\n\r\n";
    for (const NavRow& r : kRows)
        text += fmt::format("{},{},{},{},{},{},{}\r\n", r.t, r.lat, r.lon, r.h, r.roll, r.pitch,
                            r.heading);
    const LocalFrame frame = test_frame();
    expect_rows_loaded(load_trajectory_csv(dir.write("nav.csv", text), frame, false), frame);
}

constexpr const char* kHeader = "time_s,lat_deg,lon_deg,h_m,roll_deg,pitch_deg,heading_deg\n";

TEST(TrajectoryCsv, MissingColumnNamesFileLineAndColumn) {
    TempDir dir;
    const fs::path p =
        dir.write("nav.csv",
                  "# no height\ntime_s,lat_deg,lon_deg,roll_deg,pitch_deg,heading_deg\n"
                  "0,43,-77.6,0,0,0\n1,43,-77.6,0,0,0\n");
    const std::string msg = input_error_of([&] { load_trajectory_csv(p, test_frame(), true); });
    EXPECT_THAT(msg, HasSubstr("input error: "));
    EXPECT_THAT(msg, HasSubstr("nav.csv:2"));
    EXPECT_THAT(msg, HasSubstr("'h_m'"));
}

TEST(TrajectoryCsv, NonNumberNamesFileLineColumnAndValue) {
    TempDir dir;
    const fs::path p =
        dir.write("nav.csv",
                  std::string(kHeader) + "0,43,-77.6,150,0,0,0\n# comment\n1,43,-77.6,abc,0,0,0\n");
    const std::string msg = input_error_of([&] { load_trajectory_csv(p, test_frame(), true); });
    EXPECT_THAT(msg, HasSubstr("nav.csv:4"));
    EXPECT_THAT(msg, HasSubstr("h_m"));
    EXPECT_THAT(msg, HasSubstr("'abc'"));
    // A number followed by junk and an empty cell are not numbers either.
    const fs::path q = dir.write(
        "junk.csv", std::string(kHeader) + "0,43,-77.6,150,0,0,0\n1,43,-77.6,150,0,0,3x\n");
    EXPECT_THAT(input_error_of([&] { load_trajectory_csv(q, test_frame(), true); }),
                HasSubstr("junk.csv:3"));
    const fs::path e = dir.write("empty_cell.csv",
                                 std::string(kHeader) + "0,43,-77.6,150,0,0,0\n1,43,,150,0,0,0\n");
    EXPECT_THAT(input_error_of([&] { load_trajectory_csv(e, test_frame(), true); }),
                HasSubstr("empty_cell.csv:3"));
}

TEST(TrajectoryCsv, TimeGoingBackwardsOrRepeatingNamesFileAndLine) {
    TempDir dir;
    const fs::path p = dir.write("nav.csv", std::string(kHeader) +
                                                "0,43,-77.6,150,0,0,0\n1,43,-77.6,150,0,0,0\n\n"
                                                "0.5,43,-77.6,150,0,0,0\n");
    const std::string msg = input_error_of([&] { load_trajectory_csv(p, test_frame(), true); });
    EXPECT_THAT(msg, HasSubstr("nav.csv:5"));
    EXPECT_THAT(msg, HasSubstr("backwards"));
    const fs::path q = dir.write(
        "repeat.csv", std::string(kHeader) + "0,43,-77.6,150,0,0,0\n0,43,-77.6,150,0,0,0\n");
    EXPECT_THAT(input_error_of([&] { load_trajectory_csv(q, test_frame(), true); }),
                HasSubstr("repeat.csv:3"));
}

TEST(TrajectoryCsv, WrongFieldCountNamesFileAndLine) {
    TempDir dir;
    const fs::path p =
        dir.write("nav.csv", std::string(kHeader) + "0,43,-77.6,150,0,0,0\n1,43,-77.6,150,0,0\n");
    const std::string msg = input_error_of([&] { load_trajectory_csv(p, test_frame(), true); });
    EXPECT_THAT(msg, HasSubstr("nav.csv:3"));
    EXPECT_THAT(msg, HasSubstr("6 fields, the header has 7"));
}

TEST(TrajectoryCsv, LatitudeOutOfRangeNamesFileAndLine) {
    TempDir dir;
    const fs::path p =
        dir.write("nav.csv", std::string(kHeader) + "0,43,-77.6,150,0,0,0\n1,91,-77.6,150,0,0,0\n");
    EXPECT_THAT(input_error_of([&] { load_trajectory_csv(p, test_frame(), true); }),
                HasSubstr("nav.csv:3"));
}

TEST(TrajectoryCsv, FewerThanTwoSamplesNamesFile) {
    TempDir dir;
    const fs::path one =
        dir.write("one.csv", std::string(kHeader) + "0,43,-77.6,150,0,0,0\n# only one\n");
    const std::string msg = input_error_of([&] { load_trajectory_csv(one, test_frame(), true); });
    EXPECT_THAT(msg, HasSubstr("one.csv"));
    EXPECT_THAT(msg, HasSubstr("at least 2 samples"));
    const fs::path header_only = dir.write("header_only.csv", kHeader);
    EXPECT_THAT(input_error_of([&] { load_trajectory_csv(header_only, test_frame(), true); }),
                HasSubstr("header_only.csv"));
    const fs::path empty = dir.write("empty.csv", "# nothing\n\n");
    EXPECT_THAT(input_error_of([&] { load_trajectory_csv(empty, test_frame(), true); }),
                HasSubstr("empty.csv"));
}

TEST(TrajectoryCsv, MissingFileNamesFile) {
    TempDir dir;
    const std::string msg =
        input_error_of([&] { load_trajectory_csv(dir.path() / "absent.csv", test_frame(), true); });
    EXPECT_THAT(msg, HasSubstr("input error: "));
    EXPECT_THAT(msg, HasSubstr("absent.csv"));
}

// ---- Interpolation ----

// Irregular times, curved positions and varied attitudes.
std::vector<PoseSample> irregular_samples() {
    const double t[] = {10.0, 10.7, 11.5, 12.1, 13.0, 13.2};
    std::vector<PoseSample> s;
    for (size_t i = 0; i < std::size(t); ++i) {
        const double x = t[i] - 10.0;
        PoseSample p;
        p.t_s = t[i];
        p.pose.position_enu = {-300.0 + 55.0 * x + 3.0 * x * x, 120.0 - 8.0 * x * x * x,
                               800.0 + 2.0 * std::sin(x)};
        p.pose.q_enu_from_body =
            quat_enu_from_body_rph(deg(3.0 * std::sin(2 * x)), deg(-2.0 + x), deg(170.0 + 4.0 * x));
        s.push_back(p);
    }
    return s;
}

TEST(SampledTrajectory, IsExactAtEverySampleCubicAndLinear) {
    const std::vector<PoseSample> samples = irregular_samples();
    for (bool cubic : {true, false}) {
        const SampledTrajectory traj(samples, cubic, "nav.csv");
        for (const PoseSample& s : samples) {
            const Pose p = traj.at(s.t_s);
            expect_vec_near(p.position_enu, s.pose.position_enu, kPosTol);
            EXPECT_LT(quat_distance(p.q_enu_from_body, s.pose.q_enu_from_body), kQuatTol)
                << "t = " << s.t_s;
        }
    }
}

TEST(SampledTrajectory, LinearMidpointIsAverageOfNeighbours) {
    const std::vector<PoseSample> samples = irregular_samples();
    const SampledTrajectory traj(samples, false, "nav.csv");
    for (size_t i = 1; i < samples.size(); ++i) {
        const PoseSample &a = samples[i - 1], &b = samples[i];
        const Pose p = traj.at(0.5 * (a.t_s + b.t_s));
        expect_vec_near(p.position_enu, 0.5 * (a.pose.position_enu + b.pose.position_enu), kPosTol);
        // Slerp midpoint: the normalised sum of the two (same-hemisphere) quaternions.
        const glm::dquat qb = glm::dot(a.pose.q_enu_from_body, b.pose.q_enu_from_body) < 0
                                  ? -b.pose.q_enu_from_body
                                  : b.pose.q_enu_from_body;
        EXPECT_LT(quat_distance(p.q_enu_from_body, glm::normalize(a.pose.q_enu_from_body + qb)),
                  kQuatTol);
    }
}

TEST(SampledTrajectory, CubicReproducesConstantSpeedLineBetweenIrregularSamples) {
    // Catmull–Rom tangents (central and one-sided differences) are exactly the velocity for
    // linear motion, and the Hermite cubic with exact end slopes reproduces a line exactly.
    const glm::dvec3 p0(-1200.0, 450.0, 900.0), v(48.0, -13.5, 0.75);
    const double t[] = {0.0, 0.4, 1.3, 1.5, 2.9, 3.0, 4.6};
    std::vector<PoseSample> samples;
    for (double ti : t) samples.push_back({ti, {p0 + ti * v, glm::dquat(1, 0, 0, 0)}});
    const SampledTrajectory traj(samples, true, "line");
    for (double ti = 0.0; ti <= 4.6; ti += 0.0371)
        expect_vec_near(traj.at(ti).position_enu, p0 + ti * v, kPosTol);
}

// p(t) = a + b·t + c·t² sampled every h. Interior tangents (central differences) are exact for
// a quadratic, so interior segments are exact. The ends use one-sided tangents, off by c·h in
// velocity: the Hermite error is c·h²·u(1−u)² on the first segment and c·h²·u²(1−u) on the
// last (u in [0, 1] within the segment), at most 4/27·|c|·h².
TEST(SampledTrajectory, CubicOnQuadraticPathIsExactInsideAndMatchesEndErrorClosedForm) {
    const glm::dvec3 a(100.0, -50.0, 700.0), b(40.0, 12.0, -1.0), c(1.5, -0.8, 0.3);
    const double h = 0.5;
    const int n = 9;
    auto path = [&](double t) { return a + b * t + c * (t * t); };
    std::vector<PoseSample> samples;
    for (int i = 0; i < n; ++i) samples.push_back({i * h, {path(i * h), glm::dquat(1, 0, 0, 0)}});
    const SampledTrajectory traj(samples, true, "quadratic");
    const double t_end = (n - 1) * h;
    double worst_end = 0.0;
    for (int j = 0; j <= 400; ++j) {
        const double t = t_end * j / 400.0;
        const glm::dvec3 err = traj.at(t).position_enu - path(t);
        if (t >= h && t <= t_end - h) {
            expect_vec_near(err, glm::dvec3(0.0), kPosTol);
        } else if (t < h) {
            const double u = t / h;
            expect_vec_near(err, c * (h * h * u * (1 - u) * (1 - u)), kPosTol);
        } else {
            const double u = (t - (t_end - h)) / h;
            expect_vec_near(err, c * (h * h * u * u * (1 - u)), kPosTol);
        }
        worst_end = std::max(worst_end, glm::length(err));
    }
    EXPECT_LE(worst_end, 4.0 / 27.0 * glm::length(c) * h * h + kPosTol);
}

// General smooth path, interior segments: the central-difference tangent is off by at most
// M3·h²/6 (M3 = max|p'''|); the Hermite cubic with exact tangents is off by at most M4·h⁴/384;
// the tangent basis functions satisfy |h10| + |h11| = u(1−u) ≤ 1/4. Hence
// |error| ≤ M3·h³/24 + √2·M4·h⁴/384 = O(h³) (√2: the Hermite remainder bound is per axis, two
// curved axes). For a circle of radius R at rate ω: M3 = Rω³, M4 = Rω⁴.
TEST(SampledTrajectory, CubicOnCircularTurnIsWithinThirdOrderBound) {
    const double radius = 1000.0, omega = 0.05;  // a 50 m/s aircraft in a rate-0.05 rad/s turn
    auto path = [&](double t) {
        return glm::dvec3(radius * std::cos(omega * t), radius * std::sin(omega * t), 600.0);
    };
    for (double h : {1.0, 0.5, 0.25}) {
        const int n = int(std::lround(20.0 / h)) + 1;
        std::vector<PoseSample> samples;
        for (int i = 0; i < n; ++i)
            samples.push_back({i * h, {path(i * h), glm::dquat(1, 0, 0, 0)}});
        const SampledTrajectory traj(samples, true, "turn");
        double worst = 0.0;
        for (double t = h; t <= (n - 2) * h; t += h / 16.0)
            worst = std::max(worst, glm::length(traj.at(t).position_enu - path(t)));
        const double bound = radius * std::pow(omega, 3) * std::pow(h, 3) / 24.0 +
                             std::sqrt(2.0) * radius * std::pow(omega, 4) * std::pow(h, 4) / 384.0;
        EXPECT_LE(worst, bound) << "h = " << h;
    }
}

TEST(SampledTrajectory, SlerpMidpointOfTwoHeadingsIsMidHeading) {
    const std::vector<PoseSample> samples = {
        {0.0, {glm::dvec3(0.0), quat_enu_from_body_rph(0, 0, deg(10))}},
        {2.0, {glm::dvec3(0.0), quat_enu_from_body_rph(0, 0, deg(50))}}};
    for (bool cubic : {true, false}) {
        const SampledTrajectory traj(samples, cubic, "nav.csv");
        const glm::dvec3 mid = rph_from_quat_enu_from_body(traj.at(1.0).q_enu_from_body);
        EXPECT_NEAR(mid.x, 0.0, kQuatTol);
        EXPECT_NEAR(mid.y, 0.0, kQuatTol);
        EXPECT_NEAR(mid.z, deg(30), kQuatTol);
        // Constant rate about the vertical: a quarter of the way is a quarter of the turn.
        EXPECT_NEAR(rph_from_quat_enu_from_body(traj.at(0.5).q_enu_from_body).z, deg(20), kQuatTol);
    }
}

TEST(SampledTrajectory, HeadingWrapInterpolatesThroughNorth) {
    // 359° and 1° are 2° apart; their quaternions are in opposite hemispheres.
    TempDir dir;
    std::string text = kHeader;
    text += "0,43.001,-77.6,650,0,0,359\n1,43.001,-77.6,650,0,0,1\n2,43.001,-77.6,650,0,0,3\n";
    const SampledTrajectory traj =
        load_trajectory_csv(dir.write("wrap.csv", text), test_frame(), true);
    const struct {
        double t, heading_deg;
    } cases[] = {{0.25, -0.5}, {0.5, 0.0}, {0.75, 0.5}, {1.5, 2.0}};
    for (const auto& c : cases)
        EXPECT_NEAR(angle_diff(rph_from_quat_enu_from_body(traj.at(c.t).q_enu_from_body).z,
                               deg(c.heading_deg)),
                    0.0, kQuatTol)
            << "t = " << c.t;
    // Through north: between 359° and 1° the nose stays within a degree of north, never swings
    // south.
    for (double t = 0.0; t <= 1.0; t += 1.0 / 64) {
        const glm::dquat q = traj.at(t).q_enu_from_body;
        EXPECT_LE(std::abs(rph_from_quat_enu_from_body(q).z), deg(1.0) + kQuatTol) << "t = " << t;
        EXPECT_GE((q * glm::dvec3(1, 0, 0)).y, std::cos(deg(1.0)) - 1e-12) << "t = " << t;
    }
}

TEST(SampledTrajectory, TimeOutsideSpanNamesTimeAndSpan) {
    const std::vector<PoseSample> samples = {{10.0, {glm::dvec3(0.0), glm::dquat(1, 0, 0, 0)}},
                                             {11.0, {glm::dvec3(1.0), glm::dquat(1, 0, 0, 0)}},
                                             {12.0, {glm::dvec3(2.0), glm::dquat(1, 0, 0, 0)}}};
    for (bool cubic : {true, false}) {
        const SampledTrajectory traj(samples, cubic, "nav.csv");
        const std::string before = input_error_of([&] { traj.at(9.5); });
        EXPECT_THAT(before, HasSubstr("nav.csv"));
        EXPECT_THAT(before, HasSubstr("9.500000 s"));
        EXPECT_THAT(before, HasSubstr("[10.000000, 12.000000] s"));
        EXPECT_THAT(input_error_of([&] { traj.at(12.25); }), HasSubstr("12.250000 s"));
        EXPECT_THAT(input_error_of([&] { traj.at(std::nan("")); }),
                    HasSubstr("outside the trajectory"));
        EXPECT_NO_THROW(traj.at(10.0));
        EXPECT_NO_THROW(traj.at(12.0));
    }
}

// BUG: the constructor accepts one sample and at(t_begin) then reads samples_[-1] (trajectory.cpp,
// at()).
TEST(SampledTrajectory, FewerThanTwoSamplesIsRejectedAtConstruction) {
    const std::vector<PoseSample> one = {{5.0, {glm::dvec3(1.0), glm::dquat(1, 0, 0, 0)}}};
    EXPECT_THROW(SampledTrajectory(one, true, "one"), InputError);
}

// ---- FlightPlan ----

TEST(FlightPlan, PositionIsStartPlusDistanceAlongHeading) {
    FlightLine east;
    east.start_enu = {10.0, 20.0, 500.0};
    east.heading_rad = deg(90);
    east.speed_mps = 50.0;
    east.length_m = 1000.0;
    east.start_s = 100.0;
    FlightLine north = east;
    north.heading_rad = 0.0;
    north.start_s = 200.0;
    north.id = 1;
    const FlightPlan plan({east, north});
    for (double s : {0.0, 1.0, 300.0, 1000.0}) {
        expect_vec_near(plan.at(100.0 + s / 50.0).position_enu, glm::dvec3(10.0 + s, 20.0, 500.0),
                        kPosTol);
        expect_vec_near(plan.at(200.0 + s / 50.0).position_enu, glm::dvec3(10.0, 20.0 + s, 500.0),
                        kPosTol);
    }
    // Level flight, nose along the track.
    const glm::dquat qe = plan.at(110.0).q_enu_from_body, qn = plan.at(210.0).q_enu_from_body;
    expect_vec_near(qe * glm::dvec3(1, 0, 0), glm::dvec3(1, 0, 0), 1e-14);
    expect_vec_near(qn * glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0), 1e-14);
    expect_vec_near(qe * glm::dvec3(0, 0, 1), glm::dvec3(0, 0, -1), 1e-14);
    EXPECT_EQ(east.end_s(), 120.0);
    expect_vec_near(east.direction_enu(), glm::dvec3(1, 0, 0), 1e-15);
}

TEST(FlightPlan, LineAtFindsTheLineFlownOrMinusOne) {
    FlightLine a;
    a.start_s = 0.0, a.length_m = 1000.0, a.speed_mps = 50.0;  // 0 .. 20 s
    FlightLine b = a;
    b.start_s = 30.0, b.id = 1;  // 30 .. 50 s
    const FlightPlan plan({a, b});
    EXPECT_EQ(plan.line_at(-0.001), -1);
    EXPECT_EQ(plan.line_at(0.0), 0);
    EXPECT_EQ(plan.line_at(20.0), 0);
    EXPECT_EQ(plan.line_at(25.0), -1);
    EXPECT_EQ(plan.line_at(30.0), 1);
    EXPECT_EQ(plan.line_at(50.0), 1);
    EXPECT_EQ(plan.line_at(50.001), -1);
    const std::string msg = input_error_of([&] { plan.at(25.0); });
    EXPECT_THAT(msg, HasSubstr("platform.flight_lines"));
    EXPECT_THAT(msg, HasSubstr("25.000000 s"));
}

}  // namespace
}  // namespace photongate::sim
