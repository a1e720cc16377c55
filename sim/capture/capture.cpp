#include "sim/capture/capture.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <glm/geometric.hpp>
#include <limits>

#include "sim/core/rng.h"

namespace photongate::sim {

void SpanBuffer::clear() {
    row.clear(), col.clear(), first_bin.clear(), length.clear(), values.clear();
    total_counts = 0.0, weighted_time_s = 0.0;
}

void SpanBuffer::append(const SpanBuffer& o) {
    auto cat = [](auto& a, const auto& b) { a.insert(a.end(), b.begin(), b.end()); };
    cat(row, o.row), cat(col, o.col), cat(first_bin, o.first_bin), cat(length, o.length);
    cat(values, o.values);
    total_counts += o.total_counts;
    weighted_time_s += o.weighted_time_s;
}

namespace {

// Continues the sample rays whose first surface is a mirror, up to kMaxMirrorBounces
// reflections, all such rays of the chunk traced together at each bounce. Afterwards each such
// sample's hit is the first non-mirror surface with t_m the unfolded path length (or invalid:
// escaped, or still on a mirror), and rx_image the receiver's image as that surface sees it:
// the point at that distance back along the last ray, so (rx_image − x)/t_m is the direction
// the light leaves x toward the receiver, and t_m/c its travel time.
void follow_mirrors(const CaptureParams& p, SampleSetScratch& ws) {
    const MaterialTable& materials = p.scene->materials;
    const size_t n = ws.hits.size();
    ws.mirrored.assign(n, 0);
    ws.path_weight.assign(n, 1.0);
    ws.rx_image.resize(n);
    ws.first_mirror.clear();
    ws.active.clear();
    for (uint32_t s = 0; s < n; ++s) {
        const Hit& h = ws.hits[s];
        if (h.valid && is_delta(materials[h.material])) {
            ws.mirrored[s] = 1;
            ws.first_mirror.emplace_back(s, h);
            ws.active.push_back(s);
        }
    }
    // A layered atmosphere: the optical depth of the real legs up to the last mirror (the
    // unfolded line through the receiver's image runs at mirrored heights).
    const Atmosphere& atm = p.scene->atmosphere;
    const bool layered = atm.layered() && atm.attenuates();
    if (layered) {
        ws.mirror_tau.assign(n, 0.0);
        ws.last_mirror.resize(n);
    } else {
        ws.mirror_tau.clear();
    }
    for (uint32_t bounce = 0; bounce < kMaxMirrorBounces && !ws.active.empty(); ++bounce) {
        ws.bounce_rays.clear();
        for (uint32_t s : ws.active) {
            const Hit& h = ws.hits[s];
            if (layered) {
                const glm::dvec3 from = ws.rays[s].origin_enu;
                ws.mirror_tau[s] += atm.optical_depth(from, h.p_enu, glm::length(h.p_enu - from));
                ws.last_mirror[s] = h.p_enu;
            }
            const glm::dvec3 wi = -ws.rays[s].dir_enu;
            const BrdfSample r = sample_brdf(materials[h.material], wi, h.n_enu, 0.5, 0.5);
            ws.path_weight[s] *= r.weight;
            ws.bounce_rays.push_back({h.p_enu + surface_offset_m(h.p_enu) * h.n_enu, r.wo, 1e30});
        }
        ws.bounce_hits.resize(ws.bounce_rays.size());
        p.tracer->intersect(ws.bounce_rays, ws.bounce_hits, /*coherent=*/false);
        size_t still = 0;
        for (size_t k = 0; k < ws.active.size(); ++k) {
            const uint32_t s = ws.active[k];
            const double travelled = ws.hits[s].t_m;
            ws.rays[s] = ws.bounce_rays[k];
            Hit& h = ws.hits[s];
            h = ws.bounce_hits[k];
            if (!h.valid) continue;
            h.t_m += travelled;
            if (is_delta(materials[h.material])) ws.active[still++] = s;
        }
        ws.active.resize(still);
    }
    for (uint32_t s : ws.active) {  // still on a mirror: nothing more to see, not even the sky
        ws.hits[s].valid = false;
        ws.path_weight[s] = 0.0;
    }
    for (uint32_t s = 0; s < n; ++s)
        if (ws.mirrored[s] && ws.hits[s].valid)
            ws.rx_image[s] = ws.hits[s].p_enu - ws.hits[s].t_m * ws.rays[s].dir_enu;
}

// Adds the source's images in the mirrors that pixel `pix`'s samples found first (all sets),
// each once (MirrorImageSource).
void add_mirror_images(const CaptureParams& p, uint32_t pix, uint32_t k,
                       std::span<const SampleSet> sets, CaptureWorkspace& ws, CaptureStats& stats) {
    const Emitter& e = *p.mirror_images.emitter;
    const FocalPlane& fp = p.receiver->focal_plane;
    const uint32_t row = pix / fp.cols, col = pix % fp.cols;
    const glm::dvec3 rx = p.enu_from_rx.translation, src = e.origin_enu;
    const glm::dquat rx_from_enu = glm::conjugate(p.enu_from_rx.rotation);
    const glm::dquat src_from_enu = glm::conjugate(e.q_enu_from_src);
    ws.images.clear();
    for (size_t set_index = 0; set_index < sets.size(); ++set_index) {
        const uint32_t per_pixel = sets[set_index].sampling.n * sets[set_index].sampling.n;
        for (const auto& [s, h] : ws.sets[set_index].first_mirror) {
            if (s / per_pixel != k) continue;
            // The source's side of the mirror plane, and the receiver's (the sample came from it).
            const double ds = glm::dot(src - h.p_enu, h.n_enu),
                         dr = glm::dot(rx - h.p_enu, h.n_enu);
            if (!(ds > 0.0) || !(dr > 0.0)) continue;
            // The path s → m → rx is the straight line from s to the receiver's image.
            const glm::dvec3 rx_img = rx - 2.0 * dr * h.n_enu;
            const glm::dvec3 m = src + (rx_img - src) * (ds / (ds + dr));
            const glm::dvec3 d_rx = rx_from_enu * (m - rx);
            if (!(d_rx.z > 0.0)) continue;
            const double u = d_rx.x / d_rx.z, v = d_rx.y / d_rx.z;
            if (u < fp.u_of(row) || u >= fp.u_of(row + 1.0) || v < fp.v_of(col) ||
                v >= fp.v_of(col + 1.0))
                continue;
            bool seen = false;
            for (const glm::dvec3& q : ws.images)
                seen = seen || glm::length(q - m) < 1e-6 * (1.0 + glm::length(m - rx));
            if (seen) continue;
            ws.images.push_back(m);
            // The receiver must see m on a mirror of this plane, and m must see the source.
            const double to_m = glm::length(m - rx);
            Ray look{rx, (m - rx) / to_m, 1e30};
            Hit got;
            p.tracer->intersect(std::span<const Ray>(&look, 1), std::span<Hit>(&got, 1), false);
            const double tol = 1e-6 * to_m + 4.0 * surface_offset_m(m);
            if (!got.valid || std::abs(got.t_m - to_m) > tol ||
                glm::dot(got.n_enu, h.n_enu) < 1.0 - 1e-9)
                continue;
            const Material& mat = p.scene->materials[got.material];
            if (!is_delta(mat)) continue;
            const double to_s = glm::length(src - m);
            const glm::dvec3 ws_dir = (src - m) / to_s;
            const double eps = surface_offset_m(m);
            Ray shadow{m + eps * h.n_enu, ws_dir, to_s * (1.0 - 1e-9) - eps};
            uint8_t blocked = 0;
            p.tracer->occluded(std::span<const Ray>(&shadow, 1), std::span<uint8_t>(&blocked, 1),
                               false);
            ++stats.shadow_rays;
            if (blocked) continue;
            const double reflect = albedo(mat, ws_dir, h.n_enu);
            const double pb =
                beam_pdf_solid_angle_src(e.beam, e.divergence_rad, src_from_enu * -ws_dir);
            const double len = to_s + to_m;
            double count = p.mirror_images.photons_per_pulse * pb * reflect *
                           p.receiver->aperture_area_m2() * p.receiver->optics_transmission /
                           (len * len);
            const Atmosphere& atm = p.scene->atmosphere;
            if (atm.attenuates())
                count *= atm.transmission(src, m, to_s) * atm.transmission(m, rx, to_m);
            if (!p.scene->media.empty())
                count *= p.scene->media.transmission(src, m) * p.scene->media.transmission(m, rx);
            if (!(count > 0.0)) continue;
            ws.histogram.deposit(len / kSpeedOfLight_mps - p.gate_start_s, count);
            ++stats.direct_contributions;
        }
    }
}

// Whether each sample's hit sees the sun (rays toward it, all parallel).
void trace_sun_rays(const CaptureParams& p, SampleSetScratch& ws, CaptureStats& stats) {
    const glm::dvec3 to_sun = p.passive->to_sun_enu;
    ws.sun_visible.assign(ws.hits.size(), 0);
    ws.sun_rays.clear();
    ws.sun_of.clear();
    for (uint32_t s = 0; s < ws.hits.size(); ++s) {
        const Hit& h = ws.hits[s];
        if (!h.valid || glm::dot(h.n_enu, to_sun) <= 0.0) continue;
        if (p.scene->planar) {  // nothing can stand between a plane and the sun
            ws.sun_visible[s] = 1;
            continue;
        }
        ws.sun_rays.push_back({h.p_enu + surface_offset_m(h.p_enu) * h.n_enu, to_sun, 1e30});
        ws.sun_of.push_back(s);
    }
    ws.sun_blocked.resize(ws.sun_rays.size());
    p.tracer->occluded(ws.sun_rays, ws.sun_blocked, /*coherent=*/true);
    for (size_t k = 0; k < ws.sun_rays.size(); ++k)
        ws.sun_visible[ws.sun_of[k]] = ws.sun_blocked[k] ? 0 : 1;
    stats.shadow_rays += ws.sun_rays.size();
}

// Sunlight scattered once by the media toward the receiver along one sample ray, up to t_end:
// Σ over steps of ρσ(−ω_sun → −ω_ray)·T_atm(x → rx)·∫_step e^{−τ(rx→x) − τ_sun(x)} dR (1/sr:
// times E⊥ and dΩ it is the surface term's f·cos θ_i), τ_sun the media's depth from x toward the
// sun; a surface between a step's middle and the sun (non-planar scenes: one shadow ray a step,
// batched per pixel) leaves the step dark.
struct SunlitStep {
    double value = 0.0;
    glm::dvec3 x{0.0};
};

void sunlit_media_steps(const CaptureParams& p, const Ray& ray, double t_end,
                        std::vector<MediumInterval>& pieces, std::vector<SunlitStep>& steps) {
    constexpr double kStep_m = 1.0;
    const Media& media = p.scene->media;
    const Atmosphere& atm = p.scene->atmosphere;
    const glm::dvec3 to_sun = p.passive->to_sun_enu, o = ray.origin_enu, w = ray.dir_enu;
    constexpr double kInf = std::numeric_limits<double>::infinity();
    media.intervals(o, w, t_end, pieces);
    double tau_before = 0.0;
    for (const MediumInterval& iv : pieces) {
        const Medium& m = media[iv.medium];
        const double sigma = m.extinction(w) * iv.density;
        const double scatter = m.scattering(-to_sun, -w) * iv.density;
        const double len = iv.t1 - iv.t0;
        // Steps of at most 1 m and of a tenth of a free path; the total depth (receiver leg plus
        // sun leg) is taken linear across a step, its integral exact for that.
        const int n = std::max(
            1, int(std::ceil(len / std::min(kStep_m, sigma > 0.0 ? 0.1 / sigma : kStep_m))));
        const double dR = len / n;
        double tau_a = tau_before + media.optical_depth_ray(o + iv.t0 * w, to_sun, kInf);
        for (int j = 0; j < n; ++j) {
            const double Rb = iv.t0 + (j + 1) * dR, Rm = Rb - 0.5 * dR;
            const glm::dvec3 x = o + Rm * w;
            const double tau_b = tau_before + sigma * (Rb - iv.t0) +
                                 media.optical_depth_ray(o + Rb * w, to_sun, kInf);
            const double dt = tau_b - tau_a;
            const double path = std::abs(dt) > 1e-9
                                    ? dR * (std::exp(-tau_a) - std::exp(-tau_b)) / dt
                                    : dR * std::exp(-0.5 * (tau_a + tau_b));
            double v = scatter * path;
            if (atm.attenuates()) v *= atm.transmission(x, o, Rm);
            if (v > 0.0) steps.push_back({v, x});
            tau_a = tau_b;
        }
        tau_before += sigma * len;
    }
}

// The passive background rate of pixel k from its samples in the passive set (PassiveSource).
double passive_rate(const CaptureParams& p, const SampleSetScratch& ss, uint32_t k,
                    uint32_t per_pixel, CaptureStats& stats) {
    const PassiveSource& sun = *p.passive;
    double sum = 0.0;  // Σ (f·cos θ_i·e^{−αR}·E⊥ or L_sun)·dΩ·W, W/m² per (A_rx·T_opt)
    for (uint32_t s = 0; s < per_pixel; ++s) {
        const uint32_t i = k * per_pixel + s;
        const Hit& h = ss.hits[i];
        const double w = p.mirrors ? ss.path_weight[i] : 1.0;
        if (!(w > 0.0)) continue;
        if (!h.valid) {
            if (glm::dot(ss.rays[i].dir_enu, sun.to_sun_enu) >= sun.cos_disk_radius)
                sum += sun.irradiance_w_m2 / sun.disk_solid_angle_sr * ss.solid_angle[i] * w;
            continue;
        }
        if (!ss.sun_visible[i]) continue;
        const bool mirrored = p.mirrors && ss.mirrored[i];
        const glm::dvec3 rx = mirrored ? ss.rx_image[i] : p.enu_from_rx.translation;
        const glm::dvec3 to_rx = (rx - h.p_enu) / h.t_m;
        const bool legs = mirrored && !ss.mirror_tau.empty();
        const double t_atm = path_transmission(p.scene->atmosphere, h.p_enu, rx, h.t_m,
                                               legs ? &ss.mirror_tau[i] : nullptr,
                                               legs ? &ss.last_mirror[i] : nullptr);
        // The media on the sun's leg and (a path without mirrors) on the receiver's.
        const Media& media = p.scene->media;
        const double t_media =
            media.empty() ? 1.0
                          : std::exp(-media.optical_depth_ray(
                                h.p_enu, sun.to_sun_enu, std::numeric_limits<double>::infinity())) *
                                (mirrored ? 1.0 : media.transmission(h.p_enu, rx));
        sum += brdf(p.scene->materials[h.material], sun.to_sun_enu, to_rx, h.n_enu) *
               glm::dot(h.n_enu, sun.to_sun_enu) * t_atm * t_media * sun.irradiance_w_m2 *
               ss.solid_angle[i] * w;
    }
    // The media's own sunlit radiance (not beyond a mirror: a mirrored sample's media are those
    // before its first mirror, which are left out with the rest of the media past mirrors).
    if (!p.scene->media.empty()) {
        thread_local std::vector<MediumInterval> pieces;
        thread_local std::vector<SunlitStep> steps;
        thread_local std::vector<Ray> shadow;
        thread_local std::vector<uint8_t> blocked;
        double volume = 0.0;
        for (uint32_t s = 0; s < per_pixel; ++s) {
            const uint32_t i = k * per_pixel + s;
            if (p.mirrors && ss.mirrored[i]) continue;
            const Hit& h = ss.hits[i];
            steps.clear();
            sunlit_media_steps(p, ss.rays[i],
                               h.valid ? h.t_m : std::numeric_limits<double>::infinity(), pieces,
                               steps);
            if (steps.empty()) continue;
            if (!p.scene->planar) {
                shadow.clear();
                for (const SunlitStep& st : steps) shadow.push_back({st.x, sun.to_sun_enu, 1e30});
                blocked.resize(shadow.size());
                p.tracer->occluded(shadow, blocked, /*coherent=*/false);
                stats.shadow_rays += shadow.size();
            }
            double sample = 0.0;
            for (size_t j = 0; j < steps.size(); ++j)
                if (p.scene->planar || !blocked[j]) sample += steps[j].value;
            volume += sample * ss.solid_angle[i] * (p.mirrors ? ss.path_weight[i] : 1.0);
        }
        sum += volume * sun.irradiance_w_m2;
    }
    return sum * p.receiver->aperture_area_m2() * p.receiver->optics_transmission /
           sun.photon_energy_j;
}

// Sample rays of pixels [first, first + count) for one set; their hits, and for a set that
// connects to the source, the emission points and shadow-ray verdicts.
void trace_set(const CaptureParams& p, const SampleSet& set, uint32_t first, uint32_t count,
               SampleSetScratch& ws, CaptureStats& stats) {
    const FocalPlane& fp = p.receiver->focal_plane;
    const PixelSampling& ps = set.sampling;
    const uint32_t n = ps.n;
    const double du = fp.ifov_x_rad / n, dv = fp.ifov_y_rad / n;
    const glm::dvec3 rx_enu = p.enu_from_rx.translation;
    // Stream 0 is the historical jitter stream (pixel index alone), so photon-map cubes do not
    // change when other sets join.
    const uint64_t stream_item_base = uint64_t(set.stream) << 32;
    ws.rays.clear();
    ws.solid_angle.clear();
    for (uint32_t pix = first; pix < first + count; ++pix) {
        const uint32_t row = pix / fp.cols, col = pix % fp.cols;
        Rng rng(p.seed, p.pulse, RngStream::kPixelJitter, stream_item_base | pix);
        for (uint32_t i = 0; i < n; ++i)
            for (uint32_t j = 0; j < n; ++j) {
                const double ju = ps.jitter ? rng.uniform() : 0.5;
                const double jv = ps.jitter ? rng.uniform() : 0.5;
                double u, v, wu, wv;
                if (ps.u) {
                    ps.u->sample(row, (i + ju) / n, u, wu);
                    wu /= n;
                } else {
                    u = fp.u_of(row + (i + ju) / n), wu = du;
                }
                if (ps.v) {
                    ps.v->sample(col, (j + jv) / n, v, wv);
                    wv /= n;
                } else {
                    v = fp.v_of(col + (j + jv) / n), wv = dv;
                }
                const double q = 1.0 + u * u + v * v;
                // dΩ = du·dv·cos³θ on a flat focal plane, divided by the sampling density.
                ws.solid_angle.push_back(wu * wv / (q * std::sqrt(q)));
                const glm::dvec3 dir_rx = glm::dvec3(u, v, 1.0) / std::sqrt(q);
                ws.rays.push_back({rx_enu, p.enu_from_rx.apply_dir(dir_rx), 1e30});
            }
    }
    ws.hits.resize(ws.rays.size());
    p.tracer->intersect(ws.rays, ws.hits, /*coherent=*/true);
    stats.samples += ws.rays.size();
    const bool mirrors = p.mirrors;
    if (set.volume) {
        ws.free_path.resize(ws.hits.size());
        for (size_t s = 0; s < ws.hits.size(); ++s)
            ws.free_path[s] =
                ws.hits[s].valid ? ws.hits[s].t_m : std::numeric_limits<double>::infinity();
        if (mirrors) {
            ws.first_dir.resize(ws.rays.size());
            for (size_t s = 0; s < ws.rays.size(); ++s) ws.first_dir[s] = ws.rays[s].dir_enu;
        }
    }
    if (mirrors) follow_mirrors(p, ws);
    if (set.passive && p.passive) trace_sun_rays(p, ws, stats);
    if (!set.source) return;

    const Emitter& e = *set.source;
    ws.source_enu.assign(ws.rays.size(), e.origin_enu);
    if (e.aperture_radius_m > 0.0) {
        const uint32_t per_pixel = n * n;
        for (uint32_t k = 0; k < count; ++k) {
            Rng rng(p.seed, p.pulse, RngStream::kDirectSource, stream_item_base | (first + k));
            for (uint32_t s = 0; s < per_pixel; ++s) {
                const double r = e.aperture_radius_m * std::sqrt(rng.uniform()),
                             phi = 2.0 * kPi * rng.uniform();
                ws.source_enu[k * per_pixel + s] +=
                    e.q_enu_from_src * glm::dvec3(r * std::cos(phi), r * std::sin(phi), 0.0);
            }
        }
    }
    ws.blocked.assign(ws.rays.size(), 0);
    // A path through a mirror needs its shadow ray even where a direct one could not be blocked.
    if (!set.shadow_rays && (!mirrors || ws.first_mirror.empty())) return;
    ws.shadow.clear();
    ws.shadow_of.clear();
    for (uint32_t s = 0; s < ws.hits.size(); ++s) {
        const Hit& h = ws.hits[s];
        if (!h.valid || (!set.shadow_rays && !ws.mirrored[s])) continue;
        const glm::dvec3 to_src = ws.source_enu[s] - h.p_enu;
        const double d = glm::length(to_src);
        if (!(d > 0.0) || glm::dot(to_src, h.n_enu) <= 0.0) continue;  // the solver ignores these
        const double eps = surface_offset_m(h.p_enu);
        ws.shadow.push_back({h.p_enu + eps * h.n_enu, to_src / d, d * (1.0 - 1e-9) - eps});
        ws.shadow_of.push_back(s);
    }
    ws.shadow_blocked.resize(ws.shadow.size());
    p.tracer->occluded(ws.shadow, ws.shadow_blocked, /*coherent=*/true);
    for (size_t k = 0; k < ws.shadow.size(); ++k)
        ws.blocked[ws.shadow_of[k]] = ws.shadow_blocked[k];
    stats.shadow_rays += ws.shadow.size();
}

}  // namespace

void capture_pixels(const CaptureParams& p, uint32_t first, uint32_t count, CaptureWorkspace& ws,
                    SpanBuffer& out, CaptureStats& stats) {
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    const FocalPlane& fp = p.receiver->focal_plane;
    const std::span<const SampleSet> sets = p.sets;
    ws.sets.resize(sets.size());
    for (uint32_t k = 0; k < sets.size(); ++k)
        trace_set(p, sets[k], first, count, ws.sets[k], stats);

    SampleContext sc;
    sc.rx_enu = p.enu_from_rx.translation;
    sc.receiver_enu = p.enu_from_rx.translation;
    sc.aperture_m2 = p.receiver->aperture_area_m2();
    sc.optics_transmission = p.receiver->optics_transmission;
    sc.pixel_ifov_rad = std::sqrt(fp.ifov_x_rad * fp.ifov_y_rad);
    sc.gate_start_s = p.gate_start_s;
    double binning_s = 0.0;
    for (uint32_t k = 0; k < count; ++k) {
        const uint32_t pix = first + k;
        for (size_t set_index = 0; set_index < sets.size(); ++set_index) {
            const SampleSet& set = sets[set_index];
            const SampleSetScratch& ss = ws.sets[set_index];
            const uint32_t per_pixel = set.sampling.n * set.sampling.n;
            sc.source_sampled = set.source != nullptr;
            for (uint32_t s = 0; s < per_pixel; ++s) {
                const uint32_t i = k * per_pixel + s;
                const Hit& h = ss.hits[i];
                if (!h.valid && !set.volume) continue;
                stats.sample_hits += h.valid;
                sc.hit = h.valid ? &h : nullptr;
                sc.solid_angle_sr = ss.solid_angle[i];
                if (p.mirrors) {
                    const bool m = ss.mirrored[i] != 0;
                    sc.rx_enu = m ? ss.rx_image[i] : p.enu_from_rx.translation;
                    sc.mirrored = m;
                    sc.optics_transmission =
                        p.receiver->optics_transmission * (m ? ss.path_weight[i] : 1.0);
                    sc.layered_mirror_path = m && !ss.mirror_tau.empty();
                    if (sc.layered_mirror_path)
                        sc.last_mirror_enu = ss.last_mirror[i],
                        sc.mirror_legs_tau = ss.mirror_tau[i];
                }
                if (set.source) {
                    sc.source_enu = ss.source_enu[i];
                    sc.source_visible = ss.blocked[i] == 0;
                }
                if (set.volume) {
                    sc.ray_dir_enu = p.mirrors ? ss.first_dir[i] : ss.rays[i].dir_enu;
                    sc.free_path_m = ss.free_path[i];
                }
                for (const RadiometrySolver& solver : set.solvers)
                    add_sample(solver, sc, ws.histogram, ws.scratch, stats);
            }
            if (set.volume)
                for (const RadiometrySolver& solver : set.solvers)
                    finish_pixel(solver, ws.histogram, ws.scratch);
        }
        if (p.mirrors && p.mirror_images.emitter) add_mirror_images(p, pix, k, sets, ws, stats);
        if (p.passive)
            for (size_t set_index = 0; set_index < sets.size(); ++set_index)
                if (sets[set_index].passive)
                    p.background_hz[pix] = float(passive_rate(
                        p, ws.sets[set_index], k,
                        sets[set_index].sampling.n * sets[set_index].sampling.n, stats));
        if (ws.histogram.empty()) continue;
        const auto b0 = clock::now();
        uint32_t first_bin = 0;
        if (ws.histogram.bin_and_clear(first_bin, ws.values, p.simulation->span_trim_photons)) {
            out.row.push_back(pix / fp.cols);
            out.col.push_back(pix % fp.cols);
            out.first_bin.push_back(first_bin);
            out.length.push_back(uint32_t(ws.values.size()));
            out.values.insert(out.values.end(), ws.values.begin(), ws.values.end());
            // Sums in locals: accumulating into `out` through the push_back loop kept them in
            // memory (the vector could alias them), a store-load chain per bin.
            double total = 0.0, weighted = 0.0;
            for (size_t b = 0; b < ws.values.size(); ++b) {
                total += ws.values[b];
                weighted += ws.values[b] * ((double(first_bin + b) + 0.5) * p.gate_delta_s);
            }
            out.total_counts += total;
            out.weighted_time_s += weighted;
        }
        binning_s += std::chrono::duration<double>(clock::now() - b0).count();
    }
    stats.binning_s += binning_s;
    stats.gather_s += std::chrono::duration<double>(clock::now() - t0).count() - binning_s;
}

}  // namespace photongate::sim
