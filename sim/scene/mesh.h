// Triangle meshes in the world frame (ENU, double). Every scene geometry type (plane, OBJ, DEM)
// becomes one TriangleMesh; the tracer converts it to float relative to the scene origin.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <string>
#include <vector>

namespace photongate::sim {

// An indexed triangle mesh. Vertices in ENU metres (double); triangles index `vertices_enu`
// counter-clockwise seen from the front (the front side is not used for shading: surfaces are
// two-sided). `material` holds one index into the scene's MaterialTable per triangle.
struct TriangleMesh {
    std::string name;  // for messages: "scene.geometry[2] (dem: hills.tif)"
    std::vector<glm::dvec3> vertices_enu;
    std::vector<glm::u32vec3> triangles;
    std::vector<uint16_t> material;
};

// An axis-aligned rectangle in the ENU horizontal plane, metres.
struct EnuRect {
    double min_e = 0, min_n = 0, max_e = 0, max_n = 0;
    bool contains(double e, double n) const {
        return e >= min_e && e <= max_e && n >= min_n && n <= max_n;
    }
};

}  // namespace photongate::sim
