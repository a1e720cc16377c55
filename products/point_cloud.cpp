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

pcl::PointXYZ shifted(const glm::dvec3& p, const glm::dvec3& o) {
    return pcl::PointXYZ(float(p.x - o.x), float(p.y - o.y), float(p.z - o.z));
}

// PCL works in float: shift to the first point so centimetres survive in UTM coordinates.
pcl::PointCloud<pcl::PointXYZ>::Ptr to_cloud(std::span<const glm::dvec3> points) {
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
    cloud->reserve(points.size());
    for (const auto& p : points) cloud->push_back(shifted(p, points.front()));
    return cloud;
}

// A kd-tree over points (non-empty), queried in their shifted frame. One query at a time.
class ShiftedKdTree {
  public:
    explicit ShiftedKdTree(std::span<const glm::dvec3> points) : origin_(points.front()) {
        tree_.setInputCloud(to_cloud(points));
    }
    uint32_t count_within(const glm::dvec3& q, double radius) {
        return uint32_t(std::max(0, tree_.radiusSearch(shifted(q, origin_), radius, idx_, d2_)));
    }
    // Infinity if the tree holds fewer than k points.
    double kth_nearest_distance(const glm::dvec3& q, int k) {
        if (tree_.nearestKSearch(shifted(q, origin_), k, idx_, d2_) != k)
            return std::numeric_limits<double>::infinity();
        return std::sqrt(double(*std::max_element(d2_.begin(), d2_.end())));
    }

  private:
    glm::dvec3 origin_;
    pcl::KdTreeFLANN<pcl::PointXYZ> tree_;
    pcl::Indices idx_;
    std::vector<float> d2_;
};

}  // namespace

std::vector<uint32_t> count_within(const std::vector<glm::dvec3>& points,
                                   const std::vector<glm::dvec3>& queries, double radius) {
    std::vector<uint32_t> out(queries.size(), 0);
    if (points.empty() || queries.empty()) return out;
    ShiftedKdTree tree(points);
    for (size_t i = 0; i < queries.size(); ++i) out[i] = tree.count_within(queries[i], radius);
    return out;
}

std::vector<double> kth_nearest_distance(const std::vector<glm::dvec3>& points,
                                         const std::vector<glm::dvec3>& queries, int k) {
    std::vector<double> out(queries.size(), std::numeric_limits<double>::infinity());
    if (k < 1) throw Error("internal error: kth_nearest_distance needs k >= 1");
    if (points.size() < size_t(k) || queries.empty()) return out;
    ShiftedKdTree tree(points);
    for (size_t i = 0; i < queries.size(); ++i) out[i] = tree.kth_nearest_distance(queries[i], k);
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
