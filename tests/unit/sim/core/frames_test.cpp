#include "sim/core/frames.h"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>

#include "sim/core/geodesy.h"
#include "sim/core/rng.h"
#include "sim/core/units.h"
#include "tests/support/frame_support.h"

namespace photongate {
namespace {

// Rotations of unit vectors by unit quaternions: a few ulps of 1.
constexpr double kRotTol = 1e-14;

using test::expect_vec_near;

const glm::dvec3 kForward(1, 0, 0), kRight(0, 1, 0), kDown(0, 0, 1);  // body axes
const glm::dvec3 kEast(1, 0, 0), kNorth(0, 1, 0), kUp(0, 0, 1);       // ENU axes

TEST(Frames, EnuFromNedSwapsHorizontalAxesAndFlipsVertical) {
    const glm::dquat q = enu_from_ned();
    expect_vec_near(q * glm::dvec3(1, 0, 0), kNorth, kRotTol);
    expect_vec_near(q * glm::dvec3(0, 1, 0), kEast, kRotTol);
    expect_vec_near(q * glm::dvec3(0, 0, 1), -kUp, kRotTol);
}

TEST(Frames, LevelNorthFacingBodyMapsForwardNorthRightEastDownDown) {
    const glm::dquat q = quat_enu_from_body_rph(0, 0, 0);
    expect_vec_near(q * kForward, kNorth, kRotTol);
    expect_vec_near(q * kRight, kEast, kRotTol);
    expect_vec_near(q * kDown, glm::dvec3(0, 0, -1), kRotTol);
}

TEST(Frames, HeadingIsClockwiseFromNorth) {
    const glm::dquat east = quat_enu_from_body_rph(0, 0, kPi / 2);
    expect_vec_near(east * kForward, kEast, kRotTol);
    expect_vec_near(east * kRight, -kNorth, kRotTol);  // facing east, the right wing points south
    expect_vec_near(east * kDown, -kUp, kRotTol);
    const glm::dquat h30 = quat_enu_from_body_rph(0, 0, radians_from_deg(30).value());
    expect_vec_near(h30 * kForward, glm::dvec3(std::sin(kPi / 6), std::cos(kPi / 6), 0), kRotTol);
}

TEST(Frames, PositivePitchTiltsForwardUpward) {
    const double theta = radians_from_deg(10).value();
    const glm::dquat q = quat_enu_from_body_rph(0, theta, 0);
    expect_vec_near(q * kForward, glm::dvec3(0, std::cos(theta), std::sin(theta)), kRotTol);
    expect_vec_near(q * kRight, kEast, kRotTol);  // pitch turns about the right wing
}

TEST(Frames, PositiveRollPutsRightWingDown) {
    const double phi = radians_from_deg(10).value();
    const glm::dquat q = quat_enu_from_body_rph(phi, 0, 0);
    expect_vec_near(q * kRight, glm::dvec3(std::cos(phi), 0, -std::sin(phi)), kRotTol);
    expect_vec_near(q * kForward, kNorth, kRotTol);  // roll turns about the nose
}

TEST(Frames, AttitudeAppliesRollThenPitchThenHeading) {
    // Heading 90°, pitch 30°: the nose points east and 30° up, whatever the roll.
    const double pitch = kPi / 6;
    for (double roll : {0.0, 0.3, -1.0}) {
        const glm::dquat q = quat_enu_from_body_rph(roll, pitch, kPi / 2);
        expect_vec_near(q * kForward, glm::dvec3(std::cos(pitch), 0, std::sin(pitch)), kRotTol);
    }
}

TEST(Frames, XyzAnglesApplyXFirst) {
    // Rz(90°)·Rx(90°): x stays x under Rx, then turns to y; y turns to z under Rx, stays z.
    const glm::dquat q = quat_from_xyz_angles({kPi / 2, 0, kPi / 2});
    expect_vec_near(q * glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0), kRotTol);
    expect_vec_near(q * glm::dvec3(0, 1, 0), glm::dvec3(0, 0, 1), kRotTol);
}

RigidTransform random_transform(Rng& r, double scale_m) {
    const glm::dvec3 axis =
        glm::normalize(glm::dvec3(r.uniform() - 0.5, r.uniform() - 0.5, r.uniform() - 0.5));
    return {glm::angleAxis(2 * kPi * r.uniform(), axis),
            glm::dvec3(r.uniform() - 0.5, r.uniform() - 0.5, r.uniform() - 0.5) * 2.0 * scale_m};
}

glm::dvec3 random_point(Rng& r, double scale_m) {
    return glm::dvec3(r.uniform() - 0.5, r.uniform() - 0.5, r.uniform() - 0.5) * 2.0 * scale_m;
}

// Rounding bound for a rotate-translate round trip: glm's q·v = v + 2w(u×v) + 2u×(u×v) adds at
// most ~16 roundings of |v| per rotation, two rotations plus two translations: 64·ε·(|p| + |t|).
double round_trip_tol(const glm::dvec3& p, const RigidTransform& t) {
    return 64.0 * 0x1.0p-53 * (glm::length(p) + glm::length(t.translation));
}

TEST(RigidTransform, InverseUndoesTheTransformToOnePicometre) {
    // Lever arms and mount offsets: metres. At that scale the bound above is far below 1e-12 m.
    Rng r(7, 0, RngStream::kPlatform, 0);
    for (int i = 0; i < 1000; ++i) {
        const RigidTransform t = random_transform(r, 10.0);
        const glm::dvec3 p = random_point(r, 10.0);
        expect_vec_near(t.inverse().apply_point(t.apply_point(p)), p, 1e-12);
        expect_vec_near(t.apply_point(t.inverse().apply_point(p)), p, 1e-12);
        const RigidTransform id = t.inverse() * t;
        expect_vec_near(id.translation, glm::dvec3(0.0), 1e-12);
        expect_vec_near(id.apply_dir(glm::dvec3(0.6, 0, 0.8)), glm::dvec3(0.6, 0, 0.8), 1e-12);
    }
}

TEST(RigidTransform, InverseRoundTripAtKilometreScaleIsWithinRounding) {
    Rng r(9, 0, RngStream::kPlatform, 0);
    for (int i = 0; i < 1000; ++i) {
        const RigidTransform t = random_transform(r, 1000.0);
        const glm::dvec3 p = random_point(r, 1000.0);
        const double tol = round_trip_tol(p, t);
        expect_vec_near(t.inverse().apply_point(t.apply_point(p)), p, tol);
        expect_vec_near(t.apply_point(t.inverse().apply_point(p)), p, tol);
    }
}

TEST(RigidTransform, CompositionAppliesRightOperandFirst) {
    Rng r(8, 0, RngStream::kPlatform, 0);
    for (int i = 0; i < 1000; ++i) {
        const RigidTransform a = random_transform(r, 10.0), b = random_transform(r, 10.0);
        const glm::dvec3 p = random_point(r, 10.0);
        expect_vec_near((a * b).apply_point(p), a.apply_point(b.apply_point(p)), 1e-12);
        // Directions ignore the translation.
        expect_vec_near(a.apply_dir(glm::dvec3(1, 0, 0)), a.rotation * glm::dvec3(1, 0, 0), 0.0);
    }
}

// ---- geodesy ----

const Geodetic kOrigin{radians_from_deg(43.0).value(), radians_from_deg(-77.6).value(), 150.0};

TEST(LocalFrame, OriginMapsToZero) {
    const LocalFrame f(kOrigin);
    expect_vec_near(f.enu_from_geodetic(kOrigin), glm::dvec3(0.0), 1e-9);
    const Geodetic g = f.geodetic_from_enu(glm::dvec3(0.0));
    EXPECT_NEAR(g.lat_rad, kOrigin.lat_rad, 1e-15);
    EXPECT_NEAR(g.lon_rad, kOrigin.lon_rad, 1e-15);
    EXPECT_NEAR(g.h_m, kOrigin.h_m, 1e-9);
}

// ECEF coordinates near the surface lie in [2^22, 2^23) m, where a double's ulp is 2^-30 m
// (9.3e-10 m). A round trip passes through ECEF twice (LocalCartesian forward and reverse), and
// latitude/longitude in radians themselves carry ulps of 0.7e-9 to 1.0e-9 m at 43° N, so the
// bound is 8 ulps of ECEF: 7.5e-9 m (STYLE §12's 1e-9 m is below what double ECEF can hold;
// the measured worst case is about 5e-9 m).
constexpr double kEcefUlp_m = 0x1.0p-30;
constexpr double kRoundTripTol_m = 8 * kEcefUlp_m;

void enu_round_trips(double tol_m) {
    const LocalFrame f(kOrigin);
    for (double x : {-10000.0, 0.0, 3000.0, 10000.0})
        for (double y : {-10000.0, 0.0, 10000.0})
            for (double z : {-100.0, 0.0, 1000.0, 10000.0}) {
                const glm::dvec3 p(x, y, z);
                const glm::dvec3 back = f.enu_from_geodetic(f.geodetic_from_enu(p));
                EXPECT_LT(glm::length(back - p), tol_m) << x << " " << y << " " << z;
            }
}

void geodetic_round_trips(double tol_m) {
    const LocalFrame f(kOrigin);
    // About 10 km north/east: 0.09° of latitude, 0.12° of longitude at 43° N.
    for (double dlat : {-0.09, 0.0, 0.09})
        for (double dlon : {-0.12, 0.0, 0.12})
            for (double h : {0.0, 1000.0, 10000.0}) {
                const Geodetic g{kOrigin.lat_rad + radians_from_deg(dlat).value(),
                                 kOrigin.lon_rad + radians_from_deg(dlon).value(), h};
                const Geodetic back = f.geodetic_from_enu(f.enu_from_geodetic(g));
                // In metres: an angle error times the Earth radius (6.4e6 m).
                const double err =
                    std::hypot(std::abs(back.lat_rad - g.lat_rad) * 6.4e6,
                               std::abs(back.lon_rad - g.lon_rad) * 6.4e6 * std::cos(g.lat_rad),
                               back.h_m - g.h_m);
                EXPECT_LT(err, tol_m) << dlat << " " << dlon << " " << h;
            }
}

TEST(LocalFrame, EnuGeodeticRoundTripIsWithinDoubleRounding) {
    enu_round_trips(kRoundTripTol_m);
}

TEST(LocalFrame, GeodeticEnuRoundTripIsWithinDoubleRounding) {
    geodetic_round_trips(kRoundTripTol_m);
}

TEST(LocalFrame, EnuAxesPointEastNorthUp) {
    const LocalFrame f(kOrigin);
    // 1 km north raises the latitude, 1 km east the longitude, 1 km up the height.
    EXPECT_GT(f.geodetic_from_enu({0, 1000, 0}).lat_rad, kOrigin.lat_rad);
    EXPECT_GT(f.geodetic_from_enu({1000, 0, 0}).lon_rad, kOrigin.lon_rad);
    EXPECT_NEAR(f.geodetic_from_enu({0, 0, 1000}).h_m, kOrigin.h_m + 1000.0, 1e-6);
    // The tangent plane rises above the ellipsoid by d²/(2(M + h)) at d = 10 km due north, M the
    // meridian radius of curvature; the next term is (d/M)² smaller (1e-5 m), tolerance 1 cm.
    const double a = 6378137.0, fl = 1 / 298.257223563, e2 = fl * (2 - fl);
    const double s2 = std::sin(kOrigin.lat_rad) * std::sin(kOrigin.lat_rad);
    const double m = a * (1 - e2) / std::pow(1 - e2 * s2, 1.5);
    const double rise = f.geodetic_from_enu({0, 10000, 0}).h_m - kOrigin.h_m;
    EXPECT_NEAR(rise, 1e8 / (2 * (m + kOrigin.h_m)), 0.01);
}

TEST(LocalFrame, CopyGivesTheSameConversions) {
    const LocalFrame f(kOrigin);
    LocalFrame g(Geodetic{0, 0, 0});
    g = f;
    const LocalFrame h(f);
    const glm::dvec3 p(1234.5, -678.9, 42.0);
    expect_vec_near(g.enu_from_geodetic(f.geodetic_from_enu(p)), p, 1e-9);
    expect_vec_near(h.enu_from_geodetic(f.geodetic_from_enu(p)), p, 1e-9);
}

TEST(LocalFrame, EcefOfOriginIsOnTheEllipsoidNormal) {
    const LocalFrame f(kOrigin);
    const glm::dvec3 e = f.ecef_from_enu(glm::dvec3(0.0));
    // WGS84: N = a/√(1 − e² sin²φ); x = (N + h) cos φ cos λ, z = (N(1 − e²) + h) sin φ.
    const double a = 6378137.0, f_ = 1 / 298.257223563, e2 = f_ * (2 - f_);
    const double phi = kOrigin.lat_rad, lam = kOrigin.lon_rad, h = kOrigin.h_m;
    const double n = a / std::sqrt(1 - e2 * std::sin(phi) * std::sin(phi));
    expect_vec_near(
        e,
        glm::dvec3((n + h) * std::cos(phi) * std::cos(lam), (n + h) * std::cos(phi) * std::sin(lam),
                   (n * (1 - e2) + h) * std::sin(phi)),
        1e-6);
}

}  // namespace
}  // namespace photongate
