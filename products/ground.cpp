#include "products/ground.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/approximate_progressive_morphological_filter.h>
#include <pcl/segmentation/progressive_morphological_filter.h>

namespace photongate::products {

std::vector<uint8_t> classify_ground(const std::vector<glm::dvec3>& points, const GroundParams& g) {
    if (points.empty()) return {};
    const glm::dvec3 o = points.front();  // PCL is float: work relative to the first point
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
    cloud->reserve(points.size());
    for (const auto& p : points)
        cloud->push_back(pcl::PointXYZ(float(p.x - o.x), float(p.y - o.y), float(p.z - o.z)));
    pcl::Indices ground;
    auto run = [&](auto& f) {
        f.setInputCloud(cloud);
        f.setCellSize(float(g.cell_size));
        f.setMaxWindowSize(int(std::lround(g.max_window_size / g.cell_size)));
        f.setSlope(float(g.slope));
        f.setInitialDistance(float(g.initial_distance));
        f.setMaxDistance(float(g.max_distance));
        f.extract(ground);
    };
    if (g.exact) {
        pcl::ProgressiveMorphologicalFilter<pcl::PointXYZ> f;
        run(f);
    } else {
        pcl::ApproximateProgressiveMorphologicalFilter<pcl::PointXYZ> f;
        run(f);
    }
    std::vector<uint8_t> flag(points.size(), 0);
    for (auto i : ground) flag[size_t(i)] = 1;
    return flag;
}

}  // namespace photongate::products
