// Frames and vectors for the geometry tests: a local ENU frame at an origin given in degrees,
// and a component-wise comparison of 3-vectors.
#pragma once

#include <gtest/gtest.h>

#include <glm/vec3.hpp>

#include "sim/core/frames.h"
#include "sim/core/geodesy.h"
#include "sim/core/units.h"

namespace photongate::test {

inline LocalFrame frame_at_deg(double lat_deg, double lon_deg, double h_m) {
    return LocalFrame(Geodetic{lat_deg * kDegToRad, lon_deg * kDegToRad, h_m});
}

inline void expect_vec_near(const glm::dvec3& a, const glm::dvec3& b, double tol) {
    EXPECT_NEAR(a.x, b.x, tol);
    EXPECT_NEAR(a.y, b.y, tol);
    EXPECT_NEAR(a.z, b.z, tol);
}

}  // namespace photongate::test
