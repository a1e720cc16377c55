// What the direct estimator's shortcuts rely on: a planar scene is recognised as one (no shadow
// rays, no photon pass), anything else is not, and shadow rays report what blocks them.
#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include "sim/scene/scene.h"
#include "sim/trace/embree_scene.h"

namespace photongate::sim {
namespace {

TriangleMesh square(glm::dvec3 centre, glm::dvec3 normal, double half) {
    PlaneGeometry p;
    p.point_enu = centre, p.normal_enu = normal, p.half_size_m = half;
    return plane_mesh(p);
}

TEST(PlanarScene, OnePlaneOrCoplanarPiecesArePlanarAnythingElseIsNot) {
    EXPECT_TRUE(meshes_are_planar({square({0, 0, 0}, {0, 0.34, 0.94}, 100)}));
    // Two pieces of one tilted plane, far apart.
    const glm::dvec3 n = glm::normalize(glm::dvec3(0.2, -0.3, 1.0));
    const glm::dvec3 off = glm::normalize(glm::cross(n, glm::dvec3(1, 0, 0))) * 5000.0;
    EXPECT_TRUE(meshes_are_planar({square({0, 0, 0}, n, 50), square(off, n, 50)}));
    // A wall on a floor; a floor with a 2 µm step; no triangles at all.
    EXPECT_FALSE(
        meshes_are_planar({square({0, 0, 0}, {0, 0, 1}, 50), square({1, 0, 50}, {-1, 0, 0}, 50)}));
    EXPECT_FALSE(meshes_are_planar(
        {square({0, 0, 0}, {0, 0, 1}, 50), square({200, 0, 2e-6}, {0, 0, 1}, 50)}));
    EXPECT_FALSE(meshes_are_planar({}));
}

TEST(ShadowRays, ReportBlockersWithinTheirLengthOnly) {
    Scene scene{LocalFrame(Geodetic{0.7, 0.2, 0.0}), {}, {}, std::nullopt, {}, {}, 0, false};
    scene.meshes = {square({0, 0, 0}, {0, 0, 1}, 50), square({0, 0, 10}, {0, 0, 1}, 5)};
    scene.triangle_count = 4;
    const EmbreeScene tracer(scene);
    const glm::dvec3 up(0, 0, 1);
    std::vector<Ray> rays = {
        {{0, 0, 0.01}, up, 100.0},   // through the roof: blocked
        {{0, 0, 0.01}, up, 9.0},     // stops short of it: free
        {{20, 0, 0.01}, up, 100.0},  // beside the roof: free
        {{20, 0, 0.01}, glm::normalize(glm::dvec3(-1, 0, 0.5)), 100.0},  // slants under it: blocked
    };
    // Enough rays for a full and a partial packet of 16.
    for (int k = 0; k < 20; ++k) rays.push_back(rays[size_t(k % 4)]);
    std::vector<uint8_t> blocked(rays.size(), 7);
    tracer.occluded(rays, blocked, true);
    for (size_t i = 0; i < rays.size(); ++i)
        EXPECT_EQ(int(blocked[i]), (i % 4 == 0 || i % 4 == 3) ? 1 : 0) << i;
}

}  // namespace
}  // namespace photongate::sim
