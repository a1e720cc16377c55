#include "products/point_cloud.h"

#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "sim/core/error.h"

namespace photongate::products {

namespace {

// PCL works in float: shift to the first point so centimetres survive in UTM coordinates.
pcl::PointCloud<pcl::PointXYZ>::Ptr to_cloud(std::span<const glm::dvec3> points) {
    const glm::dvec3 o = points.front();
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
    cloud->reserve(points.size());
    for (const auto& p : points)
        cloud->push_back(pcl::PointXYZ(float(p.x - o.x), float(p.y - o.y), float(p.z - o.z)));
    return cloud;
}

pcl::PointXYZ shifted(const glm::dvec3& p, const glm::dvec3& o) {
    return pcl::PointXYZ(float(p.x - o.x), float(p.y - o.y), float(p.z - o.z));
}

}  // namespace

std::vector<uint32_t> count_within(const std::vector<glm::dvec3>& points,
                                   const std::vector<glm::dvec3>& queries, double radius) {
    std::vector<uint32_t> out(queries.size(), 0);
    if (points.empty() || queries.empty()) return out;
    const auto cloud = to_cloud(points);
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud(cloud);
    pcl::Indices idx;
    std::vector<float> d2;
    for (size_t i = 0; i < queries.size(); ++i)
        out[i] = uint32_t(
            std::max(0, tree.radiusSearch(shifted(queries[i], points.front()), radius, idx, d2)));
    return out;
}

std::vector<double> kth_nearest_distance(const std::vector<glm::dvec3>& points,
                                         const std::vector<glm::dvec3>& queries, int k) {
    std::vector<double> out(queries.size(), std::numeric_limits<double>::infinity());
    if (k < 1) throw Error("internal error: kth_nearest_distance needs k >= 1");
    if (points.size() < size_t(k) || queries.empty()) return out;
    const auto cloud = to_cloud(points);
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud(cloud);
    pcl::Indices idx;
    std::vector<float> d2;
    for (size_t i = 0; i < queries.size(); ++i)
        if (tree.nearestKSearch(shifted(queries[i], points.front()), k, idx, d2) == k)
            out[i] = std::sqrt(double(*std::max_element(d2.begin(), d2.end())));
    return out;
}

std::vector<uint8_t> voxel_thin_keep(std::span<const glm::dvec3> points, double voxel) {
    if (points.empty()) return {};
    const auto cloud = to_cloud(points);
    pcl::UniformSampling<pcl::PointXYZ> us(/*extract_removed_indices=*/true);
    us.setInputCloud(cloud);
    us.setRadiusSearch(voxel);
    pcl::PointCloud<pcl::PointXYZ> out;
    us.filter(out);
    std::vector<uint8_t> keep(points.size(), 1);
    for (auto i : *us.getRemovedIndices()) keep[size_t(i)] = 0;
    return keep;
}

std::vector<uint8_t> density_filter_keep(std::span<const glm::dvec3> points, double radius,
                                         int min_neighbors) {
    if (points.empty()) return {};
    const auto cloud = to_cloud(points);
    pcl::RadiusOutlierRemoval<pcl::PointXYZ> ror(/*extract_removed_indices=*/true);
    ror.setInputCloud(cloud);
    ror.setRadiusSearch(radius);
    ror.setMinNeighborsInRadius(min_neighbors);
    pcl::Indices kept;
    ror.filter(kept);
    std::vector<uint8_t> keep(points.size(), 0);
    for (auto i : kept) keep[size_t(i)] = 1;
    return keep;
}

}  // namespace photongate::products
