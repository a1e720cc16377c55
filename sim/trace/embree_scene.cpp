#include "sim/trace/embree_scene.h"

#include <embree3/rtcore.h>
#include <fmt/format.h>

#include <algorithm>
#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <limits>
#include <mutex>
#include <string>
#include <vector>

#include "sim/core/check.h"
#include "sim/core/enum_names.h"
#include "sim/core/error.h"

namespace photongate::sim {
namespace {

// RTCError runs from RTC_ERROR_NONE = 0 to RTC_ERROR_CANCELLED = 6 (embree3/rtcore_device.h).
constexpr EnumNames<RTCError, 7> kEmbreeErrorNames{
    {"RTC_ERROR_NONE", "RTC_ERROR_UNKNOWN", "RTC_ERROR_INVALID_ARGUMENT",
     "RTC_ERROR_INVALID_OPERATION", "RTC_ERROR_OUT_OF_MEMORY", "RTC_ERROR_UNSUPPORTED_CPU",
     "RTC_ERROR_CANCELLED"}};
const char* embree_error_name(RTCError e) {
    return kEmbreeErrorNames.name(e, "RTC_ERROR_?");
}

// The device error callback records the first error; callers check it after each build step.
struct ErrorSink {
    std::mutex m;
    std::string first;
};

void on_embree_error(void* user, RTCError code, const char* str) {
    auto* sink = static_cast<ErrorSink*>(user);
    std::lock_guard lock(sink->m);
    if (sink->first.empty())
        sink->first = fmt::format("{}: {}", embree_error_name(code), str ? str : "");
}

// A triangle's plane in double: unit geometric normal n (cross(v1 − v0, v2 − v0) normalised)
// and offset d = n·v0. A hit's double distance along a ray (o, dir) is then (d − n·o) / (n·dir),
// the same plane distance as Möller–Trumbore's in double, for two dot products and a division
// per hit instead of three vertex loads, two cross products and a normalisation. A degenerate
// triangle gets the vertical as its normal and a NaN offset, so its distance is NaN and the
// float one is kept.
struct TrianglePlane {
    glm::dvec3 n{0.0, 0.0, 1.0};
    double d = std::numeric_limits<double>::quiet_NaN();
};

TrianglePlane triangle_plane(const glm::dvec3& v0, const glm::dvec3& v1, const glm::dvec3& v2) {
    const glm::dvec3 c = glm::cross(v1 - v0, v2 - v0);
    const double len = glm::length(c);
    if (!(len > 0.0)) return {};
    const glm::dvec3 n = c / len;
    return {n, glm::dot(n, v0)};
}

}  // namespace

struct EmbreeScene::Impl {
    RTCDevice device = nullptr;
    RTCScene scene = nullptr;
    ErrorSink errors;
    const Scene* source = nullptr;
    std::vector<std::vector<TrianglePlane>> planes;  // [mesh][triangle]

    void check(const char* call) {
        std::lock_guard lock(errors.m);
        if (!errors.first.empty()) throw ExternalError("embree", call, errors.first);
    }
    ~Impl() {
        if (scene) rtcReleaseScene(scene);
        if (device) rtcReleaseDevice(device);
    }
};

EmbreeScene::EmbreeScene(const Scene& scene) : impl_(std::make_unique<Impl>()) {
    impl_->source = &scene;
    impl_->device = rtcNewDevice("verbose=0");
    if (!impl_->device)
        throw ExternalError("embree", "rtcNewDevice",
                            embree_error_name(rtcGetDeviceError(nullptr)));
    rtcSetDeviceErrorFunction(impl_->device, on_embree_error, &impl_->errors);
    impl_->scene = rtcNewScene(impl_->device);
    rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
    rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST);
    impl_->check("rtcNewScene");
    for (size_t m = 0; m < scene.meshes.size(); ++m) {
        const TriangleMesh& mesh = scene.meshes[m];
        RTCGeometry g = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
        auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0,
                                                              RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                              mesh.vertices_enu.size()));
        auto* idx = static_cast<uint32_t*>(
            rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                    3 * sizeof(uint32_t), mesh.triangles.size()));
        impl_->check("rtcSetNewGeometryBuffer");
        // _scene frame: ENU relative to the scene origin, which is the ENU origin itself.
        for (size_t i = 0; i < mesh.vertices_enu.size(); ++i) {
            const glm::dvec3& p = mesh.vertices_enu[i];
            bounds_.lo = bounds_.empty ? p : glm::min(bounds_.lo, p);
            bounds_.hi = bounds_.empty ? p : glm::max(bounds_.hi, p);
            bounds_.empty = false;
            v[3 * i] = float(mesh.vertices_enu[i].x);
            v[3 * i + 1] = float(mesh.vertices_enu[i].y);
            v[3 * i + 2] = float(mesh.vertices_enu[i].z);
        }
        std::vector<TrianglePlane>& planes = impl_->planes.emplace_back(mesh.triangles.size());
        for (size_t i = 0; i < mesh.triangles.size(); ++i) {
            const glm::u32vec3 t = mesh.triangles[i];
            idx[3 * i] = t.x, idx[3 * i + 1] = t.y, idx[3 * i + 2] = t.z;
            planes[i] = triangle_plane(mesh.vertices_enu[t.x], mesh.vertices_enu[t.y],
                                       mesh.vertices_enu[t.z]);
        }
        rtcCommitGeometry(g);
        const unsigned id = rtcAttachGeometry(impl_->scene, g);
        rtcReleaseGeometry(g);
        PG_CHECK_OP(id, ==, unsigned(m));
        impl_->check("rtcCommitGeometry");
        triangles_ += mesh.triangles.size();
    }
    rtcCommitScene(impl_->scene);
    impl_->check("rtcCommitScene");
}

EmbreeScene::~EmbreeScene() = default;

namespace {

RTCIntersectContext intersect_context(bool coherent) {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags =
        coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    return ctx;
}

// Rays that start farther than this from the geometry's bounds are moved, in double, to 1 m
// before the bounds before they are rounded to float. A float origin and direction put a ray
// off its true line by ~6e-8 of the distance it travels in float (0.24 mm at 4 km; 3 cm from a
// 500 km orbit): moved, it travels only across the scene. Nearer rays are traced as given.
constexpr double kFarOriginM = 4000.0;

// For a ray that starts more than kFarOriginM from the box [lo, hi]: the distance along it to
// 1 m before the box; else 0 (also when r misses the box: Embree then reports the miss).
double far_origin_advance(const Ray& r, const glm::dvec3& lo, const glm::dvec3& hi) {
    // Most rays start within 4 km of the bounds (airborne): three comparisons, no division.
    const glm::dvec3& o = r.origin_enu;
    const double ox = std::max({lo.x - o.x, o.x - hi.x, 0.0}),
                 oy = std::max({lo.y - o.y, o.y - hi.y, 0.0}),
                 oz = std::max({lo.z - o.z, o.z - hi.z, 0.0});
    if (ox * ox + oy * oy + oz * oz <= kFarOriginM * kFarOriginM) return 0.0;
    double t_in = 0.0, t_out = std::min(r.tmax_m, 1e30);
    for (int a = 0; a < 3; ++a) {
        const double o = r.origin_enu[a], d = r.dir_enu[a];
        if (d == 0.0) {
            if (o < lo[a] || o > hi[a]) return 0.0;
            continue;
        }
        double t0 = (lo[a] - o) / d, t1 = (hi[a] - o) / d;
        if (t0 > t1) std::swap(t0, t1);
        t_in = std::max(t_in, t0), t_out = std::min(t_out, t1);
    }
    if (!(t_in <= t_out) || t_in <= 1.0) return 0.0;
    return t_in - 1.0;
}

// `advance[k]`: how far lane k's origin was moved along its ray (0 for most rays).
void fill_packet(RTCRayHit16& rh, int valid[16], double advance[16], std::span<const Ray> rays,
                 size_t base, size_t n, const EmbreeScene::Bounds& b) {
    for (size_t k = 0; k < 16; ++k) {
        advance[k] = 0.0;
        if (k < n) {
            const Ray& r = rays[base + k];
            const double a = b.empty ? 0.0 : far_origin_advance(r, b.lo, b.hi);
            advance[k] = a;
            const glm::dvec3 o = a > 0.0 ? r.origin_enu + a * r.dir_enu : r.origin_enu;
            rh.ray.org_x[k] = float(o.x);
            rh.ray.org_y[k] = float(o.y);
            rh.ray.org_z[k] = float(o.z);
            rh.ray.dir_x[k] = float(r.dir_enu.x);
            rh.ray.dir_y[k] = float(r.dir_enu.y);
            rh.ray.dir_z[k] = float(r.dir_enu.z);
            rh.ray.tnear[k] = 0.0f;
            rh.ray.tfar[k] = float(std::min(r.tmax_m, 1e30) - a);
            valid[k] = -1;
        } else {
            rh.ray.org_x[k] = rh.ray.org_y[k] = rh.ray.org_z[k] = 0.0f;
            rh.ray.dir_x[k] = rh.ray.dir_y[k] = 0.0f;
            rh.ray.dir_z[k] = 1.0f;
            rh.ray.tnear[k] = 0.0f;
            rh.ray.tfar[k] = -1.0f;
            valid[k] = 0;
        }
        rh.ray.time[k] = 0.0f;
        rh.ray.mask[k] = 0xFFFFFFFFu;
        rh.ray.id[k] = unsigned(k);
        rh.ray.flags[k] = 0;
        rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.primID[k] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
    }
}

}  // namespace

void EmbreeScene::intersect(std::span<const Ray> rays, std::span<Hit> hits, bool coherent) const {
    PG_CHECK_OP(hits.size(), >=, rays.size());
    RTCIntersectContext ctx = intersect_context(coherent);
    alignas(64) RTCRayHit16 rh;
    alignas(64) int valid[16];
    double advance[16];
    const Scene& scene = *impl_->source;
    for (size_t base = 0; base < rays.size(); base += 16) {
        const size_t n = std::min<size_t>(16, rays.size() - base);
        fill_packet(rh, valid, advance, rays, base, n, bounds());
        rtcIntersect16(valid, impl_->scene, &ctx, &rh);
        for (size_t k = 0; k < n; ++k) {
            Hit& h = hits[base + k];
            const Ray& r = rays[base + k];
            if (rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) {
                h.valid = false;
                continue;
            }
            const unsigned geom = rh.hit.geomID[k], prim = rh.hit.primID[k];
            const TrianglePlane& pl = impl_->planes[geom][prim];
            const double n_dir = glm::dot(pl.n, r.dir_enu);
            double t = n_dir != 0.0 ? (pl.d - glm::dot(pl.n, r.origin_enu)) / n_dir : -1.0;
            // The float test decided the triangle; the double distance refines it unless the two
            // disagree grossly (a degenerate or nearly parallel triangle).
            const double t_float = advance[k] + double(rh.ray.tfar[k]);
            // (The tolerance scales with the part traced in float: a far ray moved to the scene
            // travels only a few km there, whatever its whole length.)
            if (!(t > 0.0) || std::abs(t - t_float) > 1e-3 * std::max(1.0, double(rh.ray.tfar[k])))
                t = t_float;
            const glm::dvec3 n_geo = n_dir > 0.0 ? -pl.n : pl.n;  // against the ray
            h.valid = true;
            h.t_m = t;
            h.p_enu = r.origin_enu + t * r.dir_enu;
            h.n_enu = n_geo;
            h.mesh = geom;
            h.triangle = prim;
            h.material = scene.meshes[geom].material[prim];
        }
    }
}

void EmbreeScene::occluded(std::span<const Ray> rays, std::span<uint8_t> blocked,
                           bool coherent) const {
    PG_CHECK_OP(blocked.size(), >=, rays.size());
    RTCIntersectContext ctx = intersect_context(coherent);
    alignas(64) RTCRayHit16 rh;
    alignas(64) int valid[16];
    double advance[16];
    for (size_t base = 0; base < rays.size(); base += 16) {
        const size_t n = std::min<size_t>(16, rays.size() - base);
        fill_packet(rh, valid, advance, rays, base, n, bounds());
        rtcOccluded16(valid, impl_->scene, &ctx, &rh.ray);
        // Embree sets tfar to −∞ for every occluded ray.
        for (size_t k = 0; k < n; ++k) blocked[base + k] = rh.ray.tfar[k] < 0.0f ? 1 : 0;
    }
}

uint64_t EmbreeScene::intersect_raw_count(std::span<const Ray> rays, bool coherent) const {
    RTCIntersectContext ctx = intersect_context(coherent);
    alignas(64) RTCRayHit16 rh;
    alignas(64) int valid[16];
    double advance[16];
    uint64_t hits = 0;
    for (size_t base = 0; base < rays.size(); base += 16) {
        const size_t n = std::min<size_t>(16, rays.size() - base);
        fill_packet(rh, valid, advance, rays, base, n, bounds());
        rtcIntersect16(valid, impl_->scene, &ctx, &rh);
        for (size_t k = 0; k < n; ++k) hits += rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
    }
    return hits;
}

}  // namespace photongate::sim
