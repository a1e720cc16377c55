// Point-cloud filters backed by PCL (STYLE §1: PCL stays in products/point_cloud* and ground*;
// no PCL type in these headers). Coordinates are in the LAS file's CRS units.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <span>
#include <vector>

namespace photongate::products {

// Density (coincidence) noise filter for Geiger-mode clouds: a point is kept when at least
// `min_neighbors` other points lie within `radius` (PCL RadiusOutlierRemoval over a kd-tree).
// Uniform noise of density λ (points per unit volume) survives with probability
// P(Poisson(λ·4/3·π·r³) ≥ min_neighbors); choose r and the count from the expected noise rate.
std::vector<uint8_t> density_filter_keep(std::span<const glm::dvec3> points, double radius,
                                         int min_neighbors);

// For each query, how many of `points` lie within `radius` of it (inclusive; a query that is one
// of the points counts itself). PCL kd-tree radius search.
std::vector<uint32_t> count_within(const std::vector<glm::dvec3>& points,
                                   const std::vector<glm::dvec3>& queries, double radius);

// For each query, the distance to its k-th nearest point of `points` (k ≥ 1; a coincident point,
// such as the query itself, counts). +inf when `points` has fewer than k.
std::vector<double> kth_nearest_distance(const std::vector<glm::dvec3>& points,
                                         const std::vector<glm::dvec3>& queries, int k);

// Voxel thinning: keeps, in each cube of side `voxel`, the one point nearest the cube's centre
// (PCL UniformSampling), so kept points are original points with all their attributes.
std::vector<uint8_t> voxel_thin_keep(std::span<const glm::dvec3> points, double voxel);

}  // namespace photongate::products
