// PCL-backed filters: the density noise filter against the Poisson closed form, and the ground
// classifier on synthetic terrain with buildings (approximate filter vs PCL's exact one).
#include <gtest/gtest.h>

#include <cmath>
#include <glm/common.hpp>
#include <set>
#include <tuple>
#include <vector>

#include "products/ground.h"
#include "products/point_cloud.h"
#include "sim/core/rng.h"
#include "sim/core/units.h"

namespace photongate::products {
namespace {

// P(Poisson(m) >= k)
double poisson_tail(double m, int k) {
    double term = std::exp(-m), below = 0;
    for (int i = 0; i < k; ++i) below += term, term *= m / (i + 1);
    return 1 - below;
}

TEST(DensityFilter, UniformNoiseSurvivesWithThePoissonTailProbability) {
    // Noise of density λ in a 60 m cube (UTM-like offsets to exercise the float shift).
    const double L = 60, lambda = 0.05, r = 1.5;
    const int k = 2;
    Rng rng(9, 0, RngStream::kDetector, 3);
    std::vector<glm::dvec3> pts;
    const size_t n = size_t(lambda * L * L * L);
    for (size_t i = 0; i < n; ++i)
        pts.push_back(
            {500000 + L * rng.uniform(), 4700000 + L * rng.uniform(), 300 + L * rng.uniform()});
    const auto keep = density_filter_keep(pts, r, k);
    // Interior points only (≥ r from every face): their neighbourhood is a full sphere.
    uint64_t interior = 0, kept = 0;
    for (size_t i = 0; i < n; ++i) {
        const glm::dvec3 q = pts[i] - glm::dvec3(500000, 4700000, 300);
        if (q.x < r || q.y < r || q.z < r || q.x > L - r || q.y > L - r || q.z > L - r) continue;
        ++interior, kept += keep[i];
    }
    // The other n − 1 points are uniform: neighbours ~ Binomial(n − 1, V_r/L³) ≈ Poisson(λ V_r).
    const double p = poisson_tail(lambda * 4.0 / 3.0 * kPi * r * r * r, k);
    const double se = std::sqrt(p * (1 - p) / interior);
    EXPECT_NEAR(double(kept) / interior, p, 5 * se) << "interior " << interior;
}

TEST(DensityFilter, KeepsADenseSurface) {
    // 4 points/m² on a plane: σπr² = 28 expected neighbours at r = 1.5 m; P(< 2) ~ 1e-11.
    Rng rng(9, 0, RngStream::kDetector, 4);
    std::vector<glm::dvec3> pts;
    for (int i = 0; i < 40000; ++i) pts.push_back({100 * rng.uniform(), 100 * rng.uniform(), 50.0});
    const auto keep = density_filter_keep(pts, 1.5, 2);
    size_t kept = 0;
    for (auto v : keep) kept += v;
    EXPECT_EQ(kept, pts.size());
}

TEST(VoxelThinning, KeepsOnePointPerOccupiedVoxel) {
    Rng rng(9, 0, RngStream::kDetector, 6);
    std::vector<glm::dvec3> pts;
    for (int i = 0; i < 20000; ++i)
        pts.push_back({20 * rng.uniform(), 20 * rng.uniform(), 3 * rng.uniform()});
    const auto keep = voxel_thin_keep(pts, 1.0);
    // PCL's voxels are floor(x / side) of its float coordinates, which voxel_thin_keep makes
    // relative to the first point.
    const glm::dvec3 o = pts.front();
    auto cell = [](double v) { return int(std::floor(float(v) * 1.0f)); };
    std::set<std::tuple<int, int, int>> occupied, kept_voxels;
    size_t kept = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
        const auto v = std::tuple{cell(pts[i].x - o.x), cell(pts[i].y - o.y), cell(pts[i].z - o.z)};
        occupied.insert(v);
        if (keep[i]) ++kept, kept_voxels.insert(v);
    }
    EXPECT_EQ(kept, occupied.size());     // one per occupied voxel
    EXPECT_EQ(kept_voxels.size(), kept);  // never two in one voxel
}

// Terrain z = 3 sin(x/40) cos(y/50) at 2 points/m², with three 12 m × 12 m buildings 8 m tall
// (roof points replace the terrain there), and some low vegetation.
struct Scene {
    std::vector<glm::dvec3> pts;
    std::vector<uint8_t> truth_ground;
};

Scene synthetic(size_t n, double size) {
    Scene s;
    Rng rng(11, 0, RngStream::kDetector, 5);
    auto terrain = [](double x, double y) { return 3 * std::sin(x / 40) * std::cos(y / 50); };
    const double bx[3] = {30, 80, 140}, by[3] = {40, 120, 70};
    for (size_t i = 0; i < n; ++i) {
        const double x = size * rng.uniform(), y = size * rng.uniform();
        bool roof = false;
        for (int b = 0; b < 3; ++b)
            roof = roof || (std::abs(x - bx[b]) < 6 && std::abs(y - by[b]) < 6);
        const double z = terrain(x, y) + (roof ? 8.0 : 0.0);
        s.pts.push_back({x, y, z});
        s.truth_ground.push_back(!roof);
    }
    return s;
}

TEST(Ground, ApproximateFilterSeparatesTerrainFromRoofs) {
    const Scene s = synthetic(80000, 200.0);
    GroundParams g;
    g.cell_size = 1.0, g.max_window_size = 20.0, g.slope = 0.5, g.initial_distance = 0.3,
    g.max_distance = 3.0;
    const auto ground = classify_ground(s.pts, g);
    uint64_t terrain = 0, terrain_ok = 0, roof = 0, roof_wrong = 0;
    for (size_t i = 0; i < s.pts.size(); ++i) {
        if (s.truth_ground[i])
            ++terrain, terrain_ok += ground[i];
        else
            ++roof, roof_wrong += ground[i];
    }
    // Acceptance criteria for a classifier on clean synthetic data (not a closed form): at least
    // 98 % of the terrain is ground and at most 2 % of the roofs is.
    EXPECT_GT(double(terrain_ok) / terrain, 0.98);
    EXPECT_LT(double(roof_wrong) / roof, 0.02);
}

TEST(Ground, ApproximateFilterAgreesWithTheExactOne) {
    const Scene s = synthetic(6000, 120.0);  // exact PMF is slow: a small tile
    GroundParams g;
    g.cell_size = 2.0, g.max_window_size = 20.0, g.slope = 0.5, g.initial_distance = 0.3,
    g.max_distance = 3.0;
    const auto approx = classify_ground(s.pts, g);
    g.exact = true;
    const auto exact = classify_ground(s.pts, g);
    size_t agree = 0;
    for (size_t i = 0; i < approx.size(); ++i) agree += approx[i] == exact[i];
    EXPECT_GT(double(agree) / approx.size(), 0.95);
}

}  // namespace
}  // namespace photongate::products
