#include "sim/scene/medium.h"

#include <fmt/format.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <glm/geometric.hpp>
#include <limits>

#include "sim/core/error.h"
#include "sim/core/units.h"
#include "sim/scene/brdf.h"
#include "sim/scene/obj_loader.h"

namespace photongate::sim {

// ---- phase functions ----

double PhaseFunction::eval(double c) const {
    switch (kind) {
        case PhaseKind::kIsotropic:
            return 1.0 / (4.0 * kPi);
        case PhaseKind::kHenyeyGreenstein: {
            const double q = 1.0 + g * g - 2.0 * g * c;
            return (1.0 - g * g) / (4.0 * kPi * q * std::sqrt(q));
        }
        case PhaseKind::kRayleigh:
            return 3.0 / (16.0 * kPi) * (1.0 + c * c);
    }
    return 0.0;
}

double PhaseFunction::mean_cosine() const {
    return kind == PhaseKind::kHenyeyGreenstein ? g : 0.0;
}

glm::dvec3 PhaseFunction::sample(const glm::dvec3& dir, double u1, double u2) const {
    double c = 0.0;
    switch (kind) {
        case PhaseKind::kIsotropic:
            c = 1.0 - 2.0 * u1;
            break;
        case PhaseKind::kHenyeyGreenstein:
            if (std::abs(g) < 1e-4) {
                c = 1.0 - 2.0 * u1;
            } else {  // inverse of the CDF in cos θ
                const double s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u1);
                c = (1.0 + g * g - s * s) / (2.0 * g);
            }
            break;
        case PhaseKind::kRayleigh: {
            // CDF (μ³ + 3μ + 4)/8 = u: Cardano's root μ = a − 1/a, a³ = q + √(q² + 1), q = 4u − 2.
            const double q = 4.0 * u1 - 2.0;
            const double a = std::cbrt(q + std::sqrt(q * q + 1.0));
            c = a - 1.0 / a;
            break;
        }
    }
    c = std::clamp(c, -1.0, 1.0);
    const double s = std::sqrt(std::max(0.0, 1.0 - c * c)), phi = 2.0 * kPi * u2;
    const ShadingFrame f(dir);
    return glm::normalize(f.to_world({s * std::cos(phi), s * std::sin(phi), c}));
}

// ---- leaves ----

namespace {

constexpr int kProjectionNodes = 257;
// Γ/π grid of the non-spherical laws: the zenith angles θ' and θ over [0, π] (not their cosines:
// Γ varies as sin θ near the poles) and Δφ over [0, π].
constexpr int kMuNodes = 49, kPhiNodes = 25;
constexpr int kTableTheta = 32, kTablePhi = 64;  // quadrature per grid node

// ψ(μ, θ_L) = (1/2π) ∫ |n·ω| dφ_L: the projection of leaves of one inclination.
double psi(double mu, double theta_l) {
    const double a = std::abs(mu) * std::cos(theta_l);
    const double b = std::sqrt(std::max(0.0, 1.0 - mu * mu)) * std::sin(theta_l);
    if (a >= b) return a;
    const double phi0 = std::acos(-a / b);
    return (a * (2.0 * phi0 - kPi) + 2.0 * b * std::sin(phi0)) / kPi;
}

glm::dvec3 direction_of(double mu, double phi) {
    const double s = std::sqrt(std::max(0.0, 1.0 - mu * mu));
    return {s * std::cos(phi), s * std::sin(phi), mu};
}

}  // namespace

LeafOptics::LeafOptics(LeafAngleDistribution law, double reflectance, double transmittance)
    : law_(law), rho_(reflectance), tau_(transmittance) {
    projection_.resize(kProjectionNodes);
    constexpr int kTheta = 4096;
    for (int i = 0; i < kProjectionNodes; ++i) {
        const double mu = double(i) / (kProjectionNodes - 1);
        if (law_ == LeafAngleDistribution::kSpherical) {
            projection_[i] = 0.5;
            continue;
        }
        double g = 0.0, wsum = 0.0;
        for (int k = 0; k < kTheta; ++k) {
            const double th = (k + 0.5) * (0.5 * kPi / kTheta), w = inclination_density(th);
            g += w * psi(mu, th), wsum += w;
        }
        projection_[i] = g / wsum;
    }
    if (law_ == LeafAngleDistribution::kSpherical) return;
    // The leaf normals of the quadrature and their weights, once; the grid's nodes in parallel.
    std::vector<glm::dvec3> normals;
    std::vector<double> weights;
    double wsum = 0.0;
    for (int k = 0; k < kTableTheta; ++k) {
        const double th = (k + 0.5) * (0.5 * kPi / kTableTheta), w = inclination_density(th);
        wsum += w * kTablePhi;
        for (int l = 0; l < kTablePhi; ++l) {
            normals.push_back(direction_of(std::cos(th), (l + 0.5) * (2.0 * kPi / kTablePhi)));
            weights.push_back(w);
        }
    }
    gamma_.resize(size_t(kMuNodes) * kMuNodes * kPhiNodes);
    tbb::parallel_for(0, kMuNodes, [&](int i) {
        const glm::dvec3 wi = direction_of(std::cos(kPi * i / (kMuNodes - 1)), 0.0);
        for (int j = 0; j < kMuNodes; ++j)
            for (int k = 0; k < kPhiNodes; ++k) {
                const glm::dvec3 wo =
                    direction_of(std::cos(kPi * j / (kMuNodes - 1)), kPi * k / (kPhiNodes - 1));
                double sum = 0.0;
                for (size_t q = 0; q < normals.size(); ++q) {
                    const double a = glm::dot(normals[q], wi), b = glm::dot(normals[q], wo);
                    sum += weights[q] * std::abs(a * b) * (a * b < 0.0 ? rho_ : tau_);
                }
                gamma_[(size_t(i) * kMuNodes + j) * kPhiNodes + k] = float(sum / wsum / kPi);
            }
    });
}

double LeafOptics::inclination_density(double th) const {
    switch (law_) {
        case LeafAngleDistribution::kSpherical:
            return std::sin(th);
        case LeafAngleDistribution::kUniform:
            return 2.0 / kPi;
        case LeafAngleDistribution::kPlanophile:
            return 2.0 / kPi * (1.0 + std::cos(2.0 * th));
        case LeafAngleDistribution::kErectophile:
            return 2.0 / kPi * (1.0 - std::cos(2.0 * th));
    }
    return 0.0;
}

double LeafOptics::projection(double mu) const {
    const double x = std::min(1.0, std::abs(mu)) * (kProjectionNodes - 1);
    const int i = std::min(int(x), kProjectionNodes - 2);
    const double f = x - i;
    return projection_[i] + f * (projection_[i + 1] - projection_[i]);
}

double LeafOptics::scattering_quadrature(const glm::dvec3& wi, const glm::dvec3& wo, int n_theta,
                                         int n_phi) const {
    double sum = 0.0, wsum = 0.0;
    for (int k = 0; k < n_theta; ++k) {
        const double th = (k + 0.5) * (0.5 * kPi / n_theta), w = inclination_density(th);
        wsum += w;
        double ring = 0.0;
        for (int l = 0; l < n_phi; ++l) {
            const glm::dvec3 n = direction_of(std::cos(th), (l + 0.5) * (2.0 * kPi / n_phi));
            const double a = glm::dot(n, wi), b = glm::dot(n, wo);
            ring += std::abs(a * b) * (a * b < 0.0 ? rho_ : tau_);
        }
        sum += w * ring / n_phi;
    }
    return sum / wsum / kPi;
}

double LeafOptics::scattering(const glm::dvec3& wi, const glm::dvec3& wo) const {
    if (law_ == LeafAngleDistribution::kSpherical) {
        const double c = std::clamp(glm::dot(wi, wo), -1.0, 1.0), beta = std::acos(c),
                     s = std::sqrt(1.0 - c * c);
        return (rho_ * (s - beta * c) + tau_ * (s + (kPi - beta) * c)) / (3.0 * kPi * kPi);
    }
    // Trilinear on (θ', θ, |Δφ|).
    const double th_i = std::acos(std::clamp(wi.z, -1.0, 1.0)),
                 th_o = std::acos(std::clamp(wo.z, -1.0, 1.0));
    const double hi = std::hypot(wi.x, wi.y), ho = std::hypot(wo.x, wo.y);
    double cphi = hi > 1e-12 && ho > 1e-12 ? (wi.x * wo.x + wi.y * wo.y) / (hi * ho) : 1.0;
    const double dphi = std::acos(std::clamp(cphi, -1.0, 1.0));
    auto split = [](double x, int n, int& i, double& f) {
        i = std::min(int(x), n - 2);
        f = x - i;
    };
    int a, b, c;
    double fa, fb, fc;
    split(th_i / kPi * (kMuNodes - 1), kMuNodes, a, fa);
    split(th_o / kPi * (kMuNodes - 1), kMuNodes, b, fb);
    split(dphi / kPi * (kPhiNodes - 1), kPhiNodes, c, fc);
    auto at = [&](int i, int j, int k) {
        return double(gamma_[(size_t(i) * kMuNodes + j) * kPhiNodes + k]);
    };
    double v = 0.0;
    for (int di = 0; di < 2; ++di)
        for (int dj = 0; dj < 2; ++dj)
            for (int dk = 0; dk < 2; ++dk)
                v += (di ? fa : 1.0 - fa) * (dj ? fb : 1.0 - fb) * (dk ? fc : 1.0 - fc) *
                     at(a + di, b + dj, c + dk);
    return v;
}

double LeafOptics::sample_inclination(Rng& rng) const {
    switch (law_) {
        case LeafAngleDistribution::kSpherical:
            return std::acos(rng.uniform_open0());
        case LeafAngleDistribution::kUniform:
            return 0.5 * kPi * rng.uniform();
        default:
            for (;;) {  // rejection under the envelope 4/π
                const double th = 0.5 * kPi * rng.uniform();
                if (rng.uniform() * (4.0 / kPi) < inclination_density(th)) return th;
            }
    }
}

glm::dvec3 LeafOptics::sample(const glm::dvec3& wi, Rng& rng) const {
    glm::dvec3 n;
    double c = 0.0;
    for (;;) {  // a leaf met by the light: density ∝ f · |n·ω'|
        const double th = sample_inclination(rng), phi = 2.0 * kPi * rng.uniform();
        n = direction_of(std::cos(th), phi);
        c = glm::dot(n, wi);
        if (rng.uniform() < std::abs(c)) break;
    }
    const glm::dvec3 lit = c < 0.0 ? n : -n;  // the side the light comes from
    const bool reflect = rng.uniform() * (rho_ + tau_) < rho_;
    const double u1 = rng.uniform(), u2 = rng.uniform();
    return ShadingFrame(reflect ? lit : -lit).to_world(sample_cosine_local(u1, u2));
}

// ---- boxes and media ----

bool MediumBox::clip(const glm::dvec3& o, const glm::dvec3& d, double t0, double t1, double& t_in,
                     double& t_out) const {
    for (int a = 0; a < 3; ++a) {
        if (std::abs(d[a]) < 1e-300) {
            if (o[a] < lo[a] || o[a] > hi[a]) return false;
            continue;
        }
        const double inv = 1.0 / d[a];
        double ta = (lo[a] - o[a]) * inv, tb = (hi[a] - o[a]) * inv;
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta), t1 = std::min(t1, tb);
        if (!(t0 < t1)) return false;
    }
    t_in = t0, t_out = t1;
    return true;
}

bool MediumBox::contains(const glm::dvec3& p) const {
    return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z;
}

double Medium::extinction(const glm::dvec3& dir) const {
    return canopy() ? leaf_area_density * leaves->projection(dir.z)
                    : scattering_per_m + absorption_per_m;
}

double Medium::albedo() const {
    if (canopy()) return leaves->albedo();
    const double t = scattering_per_m + absorption_per_m;
    return t > 0.0 ? scattering_per_m / t : 0.0;
}

double Medium::scattering(const glm::dvec3& wi, const glm::dvec3& wo) const {
    return canopy() ? leaf_area_density * leaves->scattering(wi, wo)
                    : scattering_per_m * phase.eval(glm::dot(wi, wo));
}

glm::dvec3 Medium::sample_direction(const glm::dvec3& wi, Rng& rng) const {
    if (canopy()) return leaves->sample(wi, rng);
    const double u1 = rng.uniform(), u2 = rng.uniform();
    return phase.sample(wi, u1, u2);
}

Media::Media(std::vector<Medium> media) : media_(std::move(media)) {}

void Media::intervals(const glm::dvec3& o, const glm::dvec3& d, double t_max,
                      std::vector<MediumInterval>& out) const {
    out.clear();
    bool sorted = true;
    for (uint32_t i = 0; i < media_.size(); ++i) {
        double a, b;
        if (!media_[i].box.clip(o, d, 0.0, t_max, a, b)) continue;
        sorted = sorted && (out.empty() || out.back().t1 <= a);
        if (!media_[i].grid)
            out.push_back({a, b, i, 1.0});
        else
            media_[i].grid->traverse(o, d, a, b, [&](double ta, double tb, double v) {
                out.push_back({ta, tb, i, v});
            });
    }
    if (!sorted)
        std::sort(out.begin(), out.end(), [](const auto& x, const auto& y) { return x.t0 < y.t0; });
}

double Media::optical_depth_ray(const glm::dvec3& o, const glm::dvec3& d, double t_max) const {
    double tau = 0.0;
    for (const Medium& m : media_) {
        double a, b;
        if (!m.box.clip(o, d, 0.0, t_max, a, b)) continue;
        if (!m.grid) {
            tau += (b - a) * m.extinction(d);
        } else {
            double column = 0.0;  // ∫ density dt
            m.grid->traverse(o, d, a, b,
                             [&](double ta, double tb, double v) { column += (tb - ta) * v; });
            tau += column * m.extinction(d);
        }
    }
    return tau;
}

double Media::optical_depth(const glm::dvec3& a, const glm::dvec3& b) const {
    if (media_.empty()) return 0.0;
    const glm::dvec3 v = b - a;
    const double len = glm::length(v);
    if (!(len > 0.0)) return 0.0;
    return optical_depth_ray(a, v / len, len);
}

double Media::transmission(const glm::dvec3& a, const glm::dvec3& b) const {
    return media_.empty() ? 1.0 : std::exp(-optical_depth(a, b));
}

std::optional<Media::Interaction> Media::sample_interaction(const glm::dvec3& o,
                                                            const glm::dvec3& d, double t_max,
                                                            double u) const {
    double budget = -std::log(u);
    thread_local std::vector<MediumInterval> pieces;
    intervals(o, d, t_max, pieces);
    for (const MediumInterval& p : pieces) {
        const double sigma = media_[p.medium].extinction(d) * p.density;
        const double tau = sigma * (p.t1 - p.t0);
        if (budget < tau) return Interaction{p.t0 + budget / sigma, p.medium};
        budget -= tau;
    }
    return std::nullopt;
}

namespace {

bool is_text(ConfigReader& m, std::string_view key) {
    const std::string v = m.value_text(key);
    return !v.empty() && v.front() == '"';
}

// A `voxels` medium's grid: `key` names the file of values.
void read_voxel_grid(ConfigReader& m, std::string_view key, std::string what, double max_value,
                     const LocalFrame& frame, Medium& md) {
    if (!is_text(m, key))
        m.fail(key,
               "a voxels medium takes a file here: a GeoTIFF (one band per layer) or an HDF5 file "
               "(a 3D dataset)");
    VoxelSource src;
    src.path = m.path(key,
                      "file of the values: GeoTIFF (one band per layer, bottom up) or HDF5 (.h5: a "
                      "3D dataset [layer][north][east])");
    {
        std::error_code ec;
        if (!std::filesystem::is_regular_file(src.path, ec))
            m.fail(key, "no such file: " + src.path.string());
    }
    src.what = std::move(what);
    src.max_value = max_value;
    src.voxel_m =
        m.meters("voxel_m", std::nullopt, Range::open_closed(0, 1e3), "layer thickness").value();
    const std::string ext = src.path.extension().string();
    if (ext == ".h5" || ext == ".hdf5") {
        src.cell_m = m.meters("cell_m", src.voxel_m, Range::open_closed(0, 1e4),
                              "horizontal cell size (default voxel_m)")
                         .value();
        src.min_enu = m.vec3("min_enu_m", std::nullopt, Range::closed(-5e4, 5e4),
                             "the grid's lowest (west, south, bottom) corner (ENU)");
        src.dataset =
            m.string("dataset", std::string(key == "density" ? "density" : "leaf_area_density"),
                     "the HDF5 dataset of values, [layer][north][east] (bottom layer first, "
                     "southmost row first)");
    } else {
        src.bottom_m = m.meters("bottom_m", std::nullopt, Range::closed(-1e4, 1e5),
                                "height of the bottom of band 1 (the DEMs' height convention)")
                           .value();
    }
    try {
        md.grid = std::make_shared<const VoxelGrid>(load_voxel_grid(src, frame));
    } catch (const InputError& e) {
        m.fail(key, e.what());
    }
    md.box.lo = md.grid->lo_enu(), md.box.hi = md.grid->hi_enu();
    md.label = m.path_of("") + " (voxels " + src.path.filename().string() + ")";
}

}  // namespace

namespace {

// A medium's region as a parallelepiped o + A·u, u in [0, 1]³ (a box: A diagonal; a grid: its
// cells' steps times its dimensions).
struct Region {
    glm::dvec3 o{0.0};
    glm::dmat3 a{1.0};
    double slack_m = 0.0;  // how far it may reach into a neighbour: a georeferenced grid's fit
};

Region region_of(const Medium& m) {
    if (!m.grid)
        return {m.box.lo, glm::dmat3(m.box.hi.x - m.box.lo.x, 0, 0, 0, m.box.hi.y - m.box.lo.y, 0,
                                     0, 0, m.box.hi.z - m.box.lo.z)};
    const VoxelGrid& g = *m.grid;
    const glm::dmat3& m_cell = g.enu_from_grid();
    glm::dmat3 a = m_cell;
    a[0] *= double(g.nx()), a[1] *= double(g.ny()), a[2] *= double(g.nz());
    // Each tile of a raster is its own affine fit, within a tenth of a voxel (the loader's check):
    // neighbours may meet that far off.
    const double cell =
        std::min({glm::length(m_cell[0]), glm::length(m_cell[1]), glm::length(m_cell[2])});
    return {g.origin_enu(), a, 0.1 * cell};
}

// Whether two parallelepipeds share interior deeper than their slack (separating-axis test over
// their face normals and the cross products of their edges; touching faces do not overlap).
// Adjacent tiles of one georeferenced raster are rotated against ENU, so their bounding boxes
// overlap while they do not.
bool regions_overlap(const Region& p, const Region& q) {
    std::vector<glm::dvec3> axes;
    for (const Region* r : {&p, &q})
        for (int i = 0; i < 3; ++i) axes.push_back(glm::cross(r->a[i], r->a[(i + 1) % 3]));
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) axes.push_back(glm::cross(p.a[i], q.a[j]));
    const glm::dvec3 d = (q.o + q.a * glm::dvec3(0.5)) - (p.o + p.a * glm::dvec3(0.5));
    for (glm::dvec3 l : axes) {
        const double len = glm::length(l);
        if (!(len > 1e-12 * (glm::length(p.a[0]) + glm::length(q.a[0])) *
                        (glm::length(p.a[1]) + glm::length(q.a[1]))))
            continue;
        l /= len;
        double rp = 0.0, rq = 0.0;
        for (int i = 0; i < 3; ++i)
            rp += 0.5 * std::abs(glm::dot(p.a[i], l)), rq += 0.5 * std::abs(glm::dot(q.a[i], l));
        if (std::abs(glm::dot(d, l)) >= (rp + rq) * (1.0 - 1e-12) - std::max(p.slack_m, q.slack_m))
            return false;
    }
    return true;
}

}  // namespace

Media read_media(ConfigReader& scene, const LocalFrame& frame) {
    std::vector<Medium> media;
    for (ConfigReader m :
         scene.objects("media", 0, "participating media and vegetation (docs/physics.md, Media)")) {
        const std::string type =
            m.choice("type", std::nullopt, {"box", "obj", "voxels"}, "shape of the medium");
        const bool voxels = type == "voxels";
        Medium md;
        const bool leaves = m.has("leaf_area_density_m2_m3");
        const bool matter = m.has("scattering_per_m") || m.has("absorption_per_m") ||
                            m.has("phase") || m.has("density");
        if (leaves && matter)
            m.fail("leaf_area_density_m2_m3",
                   "a medium is either leaves (leaf_* keys) or matter (scattering_per_m, "
                   "absorption_per_m, phase), not both");
        if (voxels) {
            if (leaves)
                read_voxel_grid(m, "leaf_area_density_m2_m3", "leaf area density (m²/m³)", 100.0,
                                frame, md);
            else
                read_voxel_grid(m, "density",
                                "density (times scattering_per_m and absorption_per_m)", 1e3, frame,
                                md);
        } else if (type == "obj") {
            const std::filesystem::path path =
                m.path("path",
                       "closed OBJ mesh whose inside is the medium (ENU metres, as geometry OBJs)");
            {
                std::error_code ec;
                if (!std::filesystem::is_regular_file(path, ec))
                    m.fail("path", "no such file: " + path.string());
            }
            const glm::dvec3 offset =
                m.vec3("offset_enu_m", glm::dvec3(0.0), Range::closed(-5e4, 5e4),
                       "added to every vertex (ENU)");
            const double scale = m.number("scale", 1.0, Range::open_closed(0, 1e6),
                                          "multiplies every vertex before the offset");
            const double voxel =
                m.meters(
                     "voxel_m", std::nullopt, Range::open_closed(0, 1e3),
                     "voxel size at which the mesh's inside is taken (docs/scene.md, OBJ media)")
                    .value();
            md.label = m.path_of("") + " (obj " + path.filename().string() + ")";
            try {
                const TriangleMesh mesh =
                    load_obj(path, offset, scale, [](const std::string&) { return uint16_t(0); });
                md.grid = std::make_shared<const VoxelGrid>(
                    voxelize_closed_mesh(mesh, voxel, path.string()));
            } catch (const InputError& e) {
                m.fail("path", e.what());
            }
            md.box.lo = md.grid->lo_enu(), md.box.hi = md.grid->hi_enu();
        } else {
            md.label = m.path_of("") + " (box)";
            md.box.lo = m.vec3("min_enu_m", std::nullopt, Range::closed(-5e4, 5e4),
                               "lowest corner of the box (ENU)");
            md.box.hi = m.vec3("max_enu_m", std::nullopt, Range::closed(-5e4, 5e4),
                               "highest corner of the box (ENU)");
            for (int a = 0; a < 3; ++a)
                if (!(md.box.hi[a] > md.box.lo[a]))
                    m.fail("max_enu_m",
                           fmt::format("must exceed min_enu_m on every axis (axis {}: {} <= {})",
                                       "ENU"[a], md.box.hi[a], md.box.lo[a]));
        }
        if (leaves) {
            md.leaf_area_density = voxels ? 1.0
                                          : m.number("leaf_area_density_m2_m3", std::nullopt,
                                                     Range::open_closed(0, 100),
                                                     "one-sided leaf area per volume (m²/m³)");
            const std::string law = m.choice("leaf_angle_distribution", std::string("spherical"),
                                             {"spherical", "uniform", "planophile", "erectophile"},
                                             "leaf inclination law (de Wit 1965)");
            const double rho = m.number("leaf_reflectance", std::nullopt, Range::closed(0, 1),
                                        "bi-Lambertian leaf reflectance");
            const double tau = m.number("leaf_transmittance", std::nullopt, Range::closed(0, 1),
                                        "bi-Lambertian leaf transmittance");
            if (rho + tau > 1.0)
                m.fail(
                    "leaf_transmittance",
                    fmt::format("leaf_reflectance + leaf_transmittance = {} exceeds 1", rho + tau));
            const LeafAngleDistribution d = law == "spherical" ? LeafAngleDistribution::kSpherical
                                            : law == "uniform" ? LeafAngleDistribution::kUniform
                                            : law == "planophile"
                                                ? LeafAngleDistribution::kPlanophile
                                                : LeafAngleDistribution::kErectophile;
            md.leaves = std::make_shared<LeafOptics>(d, rho, tau);
        } else {
            md.scattering_per_m = m.number("scattering_per_m", 0.0, Range::closed(0, 1e3),
                                           "scattering coefficient σ_s (1/m)");
            md.absorption_per_m = m.number("absorption_per_m", 0.0, Range::closed(0, 1e3),
                                           "absorption coefficient σ_a (1/m)");
            if (!(md.scattering_per_m + md.absorption_per_m > 0.0))
                m.fail("scattering_per_m",
                       "a medium needs scattering_per_m or absorption_per_m above 0 (or "
                       "leaf_area_density_m2_m3)");
            if (auto p = m.optional_child("phase", "phase function (default isotropic)")) {
                const std::string k =
                    p->choice("type", std::nullopt, {"isotropic", "henyey_greenstein", "rayleigh"},
                              "phase function");
                if (k == "henyey_greenstein") {
                    md.phase.kind = PhaseKind::kHenyeyGreenstein;
                    md.phase.g = p->number("g", std::nullopt, Range::open(-1, 1),
                                           "asymmetry parameter (mean cosine)");
                } else {
                    md.phase.kind = k == "rayleigh" ? PhaseKind::kRayleigh : PhaseKind::kIsotropic;
                }
            }
        }
        for (const Medium& other : media) {
            if (regions_overlap(region_of(other), region_of(md)))
                m.fail(voxels          ? (leaves ? "leaf_area_density_m2_m3" : "density")
                       : type == "obj" ? "path"
                                       : "min_enu_m",
                       "overlaps " + other.label + "; media may touch but not overlap");
        }
        media.push_back(std::move(md));
    }
    return Media(std::move(media));
}

}  // namespace photongate::sim
