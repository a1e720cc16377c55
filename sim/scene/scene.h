// The scene: geometry (plane, OBJ, DEM) as triangle meshes in ENU, materials, atmosphere and
// the local frame at the scene origin. Read-only after build_scene(), so thread-safe to share.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "sim/core/config.h"
#include "sim/core/geodesy.h"
#include "sim/photon/atmosphere.h"
#include "sim/scene/material.h"
#include "sim/scene/medium.h"
#include "sim/scene/mesh.h"
#include "sim/scene/sun.h"

namespace photongate::sim {

// A square of side 2·half_size centred on point, facing normal (any length).
struct PlaneGeometry {
    glm::dvec3 point_enu{0.0};
    glm::dvec3 normal_enu{0, 0, 1};
    double half_size_m = 0.0;
    uint16_t material = 0;
};

// A Wavefront OBJ file; vertices are ENU metres × scale + offset. `usemtl` names that match a
// scene material use it, others fall back to `material`.
struct ObjGeometry {
    std::filesystem::path path;
    glm::dvec3 offset_enu_m{0.0};
    double scale = 1.0;
    std::optional<uint16_t> material;
};

// A DEM raster (GeoTIFF or any GDAL raster, projected or geographic CRS). Elevations plus
// height_offset_m are taken as WGS84 ellipsoidal heights.
struct DemGeometry {
    std::filesystem::path path;
    uint16_t material = 0;
    double height_offset_m = 0.0;
};

using GeometryConfig = std::variant<PlaneGeometry, ObjGeometry, DemGeometry>;

struct SceneConfig {
    Geodetic origin;
    std::vector<GeometryConfig> geometry;
    std::vector<std::string> geometry_labels;  // "scene.geometry[1] (obj house.obj)"
    MaterialTable materials;
    Atmosphere atmosphere;
    std::optional<Sun> sun;
    Media media;
};

// Reads the "scene" section (DESIGN §4). Files are checked for existence here; their content
// is read by build_scene().
SceneConfig read_scene_config(ConfigReader r);

struct Scene {
    LocalFrame frame;
    MaterialTable materials;
    Atmosphere atmosphere;
    std::optional<Sun> sun;
    Media media;
    std::vector<TriangleMesh> meshes;
    uint64_t triangle_count = 0;
    // Every vertex lies on one plane (within 1 µm): no surface can shadow or illuminate another,
    // so the direct return needs no shadow ray and there is no indirect light.
    bool planar = false;
};

// Whether all vertices of `meshes` lie within `tolerance_m` of one plane.
bool meshes_are_planar(const std::vector<TriangleMesh>& meshes, double tolerance_m = 1e-6);

// Builds the meshes. DEMs are read only over `view_region` (ENU) when it is given.
Scene build_scene(const SceneConfig& cfg, const std::optional<EnuRect>& view_region);

// The two triangles of a plane geometry.
TriangleMesh plane_mesh(const PlaneGeometry& p);

}  // namespace photongate::sim
