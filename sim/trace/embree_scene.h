// The ray-tracing boundary: the only place that sees Embree. Geometry is handed to Embree in
// float relative to the scene origin (_scene frame); rays come in and hits go out in ENU double.
// Each hit distance is refined in double against the hit triangle's plane, computed once in
// double from its vertices (32 bytes a triangle), so timing keeps sub-millimetre precision far
// from the origin. Thread-safe for concurrent intersect().
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <glm/vec3.hpp>
#include <memory>
#include <span>

#include "sim/scene/scene.h"

namespace photongate::sim {

// A ray in ENU: origin, unit direction, and the largest distance of interest.
struct Ray {
    glm::dvec3 origin_enu;
    glm::dvec3 dir_enu;
    double tmax_m = 1e30;
};

// A hit: `valid` false when the ray escapes. The normal is the unit geometric normal, oriented
// against the ray (toward the side the ray came from).
struct Hit {
    glm::dvec3 p_enu{0.0};
    glm::dvec3 n_enu{0.0};
    double t_m = 0.0;
    uint32_t mesh = 0, triangle = 0;
    uint16_t material = 0;
    bool valid = false;
};

// Offset along the normal that clears float self-intersection at a hit this far from the origin
// (geometry is float in Embree): where a new ray leaves a surface (photon bounce, shadow ray).
inline double surface_offset_m(const glm::dvec3& p) {
    const double m = std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)});
    return 1e-4 + 4e-7 * m;
}

class EmbreeScene {
  public:
    // Builds the BVH over all meshes of `scene` (which must outlive this object).
    explicit EmbreeScene(const Scene& scene);
    ~EmbreeScene();
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;

    // Intersects rays[i] → hits[i], in packets of 16. `coherent` tells Embree the rays are
    // scan-ordered (pixel samples) rather than scattered photons.
    void intersect(std::span<const Ray> rays, std::span<Hit> hits, bool coherent) const;
    // Shadow rays: blocked[i] = 1 when anything lies on rays[i] within (0, tmax_m), else 0. In
    // packets of 16 (rtcOccluded16), no hit refinement.
    void occluded(std::span<const Ray> rays, std::span<uint8_t> blocked, bool coherent) const;
    // Raw Embree throughput reference for benchmarks: same packets, no refinement, no output.
    uint64_t intersect_raw_count(std::span<const Ray> rays, bool coherent) const;

    uint64_t triangle_count() const { return triangles_; }
    // The geometry's bounds in ENU double. Rays that start more than 4 km outside them are
    // moved along themselves, in double, to 1 m before them before Embree sees them in float
    // (a spaceborne platform's rays), so a hit keeps the precision of an airborne one.
    struct Bounds {
        glm::dvec3 lo{0.0}, hi{0.0};
        bool empty = true;
    };
    const Bounds& bounds() const { return bounds_; }

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    uint64_t triangles_ = 0;
    Bounds bounds_;
};

}  // namespace photongate::sim
