#include "sim/scene/scene.h"

#include <fmt/format.h>

#include <glm/geometric.hpp>

#include "sim/core/error.h"
#include "sim/core/log.h"
#include "sim/scene/dem_loader.h"
#include "sim/scene/obj_loader.h"

namespace photongate::sim {
namespace {

uint16_t material_ref(ConfigReader& g, const MaterialTable& table, std::optional<std::string> def) {
    std::vector<std::string> names = table.names();
    const std::string name = g.string("material", def, "name of a material in scene.materials");
    const int i = table.find(name);
    if (i < 0) {
        std::string list;
        for (auto& n : names) list += (list.empty() ? "" : ", ") + n;
        const std::string near = nearest_name(name, names);
        g.fail("material", "no such material; scene.materials defines " + list +
                               (near.empty() ? "" : " (did you mean '" + near + "'?)"));
    }
    return uint16_t(i);
}

void require_file(ConfigReader& g, const std::filesystem::path& p, std::string_view key) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(p, ec)) g.fail(key, "no such file: " + p.string());
}

}  // namespace

SceneConfig read_scene_config(ConfigReader r) {
    SceneConfig cfg;
    ConfigReader o = r.child("origin", "geodetic position of the ENU origin (WGS84)");
    cfg.origin.lat_rad =
        o.radians("lat_deg", std::nullopt, Range::closed(-90, 90), "latitude").value();
    cfg.origin.lon_rad =
        o.radians("lon_deg", std::nullopt, Range::closed(-180, 180), "longitude").value();
    cfg.origin.h_m = o.meters("h_m", 0.0, Range::closed(-1e4, 1e5), "ellipsoidal height").value();

    cfg.materials = read_materials(r.child("materials", "named surface materials"));
    cfg.atmosphere = read_atmosphere(r.optional_child(
        "atmosphere", "the clear atmosphere: homogeneous, or a table by height (layers)"));
    cfg.sun =
        read_sun(r.optional_child("sun", "the sun: passive background light (docs/physics.md)"));
    cfg.media = read_media(r, LocalFrame(cfg.origin));

    for (ConfigReader g : r.objects("geometry", 1, "list of scene geometries")) {
        const std::string type =
            g.choice("type", std::nullopt, {"plane", "obj", "dem"}, "geometry type");
        const std::string at = g.path_of("");
        if (type == "plane") {
            PlaneGeometry p;
            p.point_enu = g.vec3("point_enu_m", glm::dvec3(0.0), Range::closed(-5e4, 5e4),
                                 "centre of the square");
            p.normal_enu = g.vec3("normal_enu", glm::dvec3(0, 0, 1), Range::closed(-1e6, 1e6),
                                  "normal (any length)");
            if (glm::length(p.normal_enu) < 1e-12)
                g.fail("normal_enu", "must not be the zero vector");
            p.half_size_m = g.meters("half_size_m", std::nullopt, Range::open_closed(0, 5e4),
                                     "half the side of the square")
                                .value();
            p.material = material_ref(g, cfg.materials, std::nullopt);
            cfg.geometry.push_back(p);
            cfg.geometry_labels.push_back(at + " (plane)");
        } else if (type == "obj") {
            ObjGeometry p;
            p.path = g.path("path", "Wavefront OBJ file (relative to the scene file)");
            require_file(g, p.path, "path");
            p.offset_enu_m = g.vec3("offset_enu_m", glm::dvec3(0.0), Range::closed(-5e4, 5e4),
                                    "added to every vertex");
            p.scale = g.number("scale", 1.0, Range::open_closed(0, 1e6),
                               "vertex coordinates are metres × scale");
            if (g.has("material"))
                p.material = material_ref(g, cfg.materials, std::nullopt);
            else
                g.declare_consumed("material");
            cfg.geometry.push_back(p);
            cfg.geometry_labels.push_back(at + " (obj " + p.path.filename().string() + ")");
        } else {
            DemGeometry p;
            p.path = g.path("path", "DEM raster (GeoTIFF; relative to the scene file)");
            require_file(g, p.path, "path");
            p.material = material_ref(g, cfg.materials, std::nullopt);
            p.height_offset_m = g.meters("height_offset_m", 0.0, Range::closed(-1e3, 1e3),
                                         "added to every elevation (e.g. geoid undulation)")
                                    .value();
            cfg.geometry.push_back(p);
            cfg.geometry_labels.push_back(at + " (dem " + p.path.filename().string() + ")");
        }
    }
    return cfg;
}

TriangleMesh plane_mesh(const PlaneGeometry& p) {
    const glm::dvec3 n = glm::normalize(p.normal_enu);
    const glm::dvec3 ref = std::abs(n.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
    const glm::dvec3 t1 = glm::normalize(glm::cross(ref, n));
    const glm::dvec3 t2 = glm::cross(n, t1);
    const double h = p.half_size_m;
    TriangleMesh m;
    m.name = "plane";
    m.vertices_enu = {p.point_enu - h * t1 - h * t2, p.point_enu + h * t1 - h * t2,
                      p.point_enu + h * t1 + h * t2, p.point_enu - h * t1 + h * t2};
    m.triangles = {{0, 1, 2}, {0, 2, 3}};
    m.material = {p.material, p.material};
    return m;
}

Scene build_scene(const SceneConfig& cfg, const std::optional<EnuRect>& view_region) {
    Scene s{LocalFrame(cfg.origin), cfg.materials, cfg.atmosphere, cfg.sun, cfg.media, {}, 0};
    for (size_t i = 0; i < cfg.geometry.size(); ++i) {
        const std::string& label = cfg.geometry_labels[i];
        TriangleMesh mesh = std::visit(
            [&](const auto& g) -> TriangleMesh {
                using T = std::decay_t<decltype(g)>;
                if constexpr (std::is_same_v<T, PlaneGeometry>) {
                    return plane_mesh(g);
                } else if constexpr (std::is_same_v<T, ObjGeometry>) {
                    auto material_of = [&](const std::string& name) -> uint16_t {
                        const int m = s.materials.find(name);
                        if (m >= 0) return uint16_t(m);
                        if (g.material) return *g.material;
                        throw ConfigError(
                            fmt::format("{}: OBJ material '{}' is not in scene.materials and the "
                                        "geometry has no "
                                        "'material' key to fall back on",
                                        label, name));
                    };
                    return load_obj(g.path, g.offset_enu_m, g.scale, material_of);
                } else {
                    DemLoadOptions opt;
                    opt.path = g.path;
                    opt.material = g.material;
                    opt.height_offset_m = g.height_offset_m;
                    opt.region = view_region;
                    DemLoadStats stats;
                    TriangleMesh m = load_dem(opt, s.frame, &stats);
                    log::info("simulate",
                              "{}: read a {}x{} cell window, {} triangles, {} nodata cells", label,
                              stats.window_cols, stats.window_rows, stats.triangles,
                              stats.nodata_cells);
                    return m;
                }
            },
            cfg.geometry[i]);
        for (const auto& v : mesh.vertices_enu)
            if (std::abs(v.x) > 5e4 || std::abs(v.y) > 5e4 || std::abs(v.z) > 5e4)
                throw InputError(
                    label, fmt::format("vertex ({:.1f}, {:.1f}, {:.1f}) m ENU is more than 50 km "
                                       "from the scene origin; move scene.origin closer",
                                       v.x, v.y, v.z));
        mesh.name = label;
        s.triangle_count += mesh.triangles.size();
        if (!mesh.triangles.empty()) s.meshes.push_back(std::move(mesh));
    }
    s.planar = meshes_are_planar(s.meshes);
    return s;
}

bool meshes_are_planar(const std::vector<TriangleMesh>& meshes, double tolerance_m) {
    // The plane of the first non-degenerate triangle; then every vertex against it.
    glm::dvec3 p0{0.0}, n{0.0};
    for (const TriangleMesh& m : meshes) {
        for (const auto& t : m.triangles) {
            const glm::dvec3 a = m.vertices_enu[t.x];
            const glm::dvec3 c = glm::cross(m.vertices_enu[t.y] - a, m.vertices_enu[t.z] - a);
            const double len = glm::length(c);
            if (len > 0.0) {
                p0 = a, n = c / len;
                break;
            }
        }
        if (n != glm::dvec3(0.0)) break;
    }
    if (n == glm::dvec3(0.0)) return false;
    for (const TriangleMesh& m : meshes)
        for (const glm::dvec3& v : m.vertices_enu)
            if (std::abs(glm::dot(v - p0, n)) > tolerance_m) return false;
    return true;
}

}  // namespace photongate::sim
