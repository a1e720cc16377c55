#include "sim/photon/scatter.h"

#include <algorithm>
#include <glm/geometric.hpp>
#include <vector>

#include "sim/core/check.h"

namespace photongate::sim {

void ForwardStats::merge(const ForwardStats& o) {
    launched += o.launched, rays += o.rays, stored += o.stored, escaped += o.escaped;
    absorbed += o.absorbed, dropped_late += o.dropped_late, volume_stored += o.volume_stored;
    first_hit_weight += o.first_hit_weight, later_hit_weight += o.later_hit_weight,
        later_hits += o.later_hits;
}

namespace {

// State of the photons still alive in a batch.
struct PathBatch {
    std::vector<Ray> rays;
    std::vector<Hit> hits;
    std::vector<double> weight, time_s;
    std::vector<Rng> rng;
    void clear() { rays.clear(), weight.clear(), time_s.clear(), rng.clear(); }
};

// The media branch of trace_photon_batch for photon k of `cur`: samples its free path up to its
// surface hit; on an interaction stores the volume photon, plays the albedo's roulette and puts
// the scattered photon in `next`, and returns true (the surface is not reached). Out of line on
// purpose: inlined into the loop it made GCC stop inlining Rng::uniform there, and a scene
// without media paid 3.6 % more instructions (callgrind, examples/house).
[[gnu::noinline]] bool interacts_in_media(const ForwardPassParams& p, PathBatch& cur, size_t k,
                                          uint32_t bounce, PathBatch& next, PhotonStore& volume_out,
                                          ForwardStats& stats) {
    const Media& media = p.scene->media;
    const Atmosphere& atm = p.scene->atmosphere;
    const Ray& r = cur.rays[k];
    const Hit& h = cur.hits[k];
    Rng& rng = cur.rng[k];
    const auto event = media.sample_interaction(r.origin_enu, r.dir_enu, h.valid ? h.t_m : 1e30,
                                                rng.uniform_open0());
    if (!event) return false;
    const glm::dvec3 x = r.origin_enu + event->t * r.dir_enu;
    const double t = cur.time_s[k] + event->t / kSpeedOfLight_mps;
    const double w = atm.attenuates() ? cur.weight[k] * atm.transmission(r.origin_enu, x, event->t)
                                      : cur.weight[k];
    if (t + glm::length(p.receiver_enu - x) / kSpeedOfLight_mps > p.drop_after_s) {
        ++stats.dropped_late;
        return true;
    }
    if (bounce == 0) {
        stats.first_hit_weight += w;
    } else {
        stats.later_hit_weight += w;
        ++stats.later_hits;
    }
    if (bounce >= p.min_stored_bounce) {
        volume_out.push(x, r.dir_enu, glm::dvec3(0.0), w, t, uint16_t(event->medium),
                        uint8_t(bounce));
        ++stats.volume_stored;
    }
    if (bounce + 1 >= p.max_bounces) return true;
    const Medium& m = media[event->medium];
    if (!(rng.uniform() < m.albedo())) {
        ++stats.absorbed;
        return true;
    }
    next.rays.push_back({x, m.sample_direction(r.dir_enu, rng), 1e30});
    next.weight.push_back(w);
    next.time_s.push_back(t);
    next.rng.push_back(rng);
    return true;
}

}  // namespace

void trace_photon_batch(const ForwardPassParams& p, uint64_t first, uint32_t count,
                        PhotonStore& out, ForwardStats& stats, PhotonStore* volume_out) {
    thread_local PathBatch cur, next;
    cur.clear();
    for (uint32_t i = 0; i < count; ++i) {
        Rng launch(p.seed, p.pulse, RngStream::kEmitter, first + i);
        glm::dvec3 o, d;
        p.emitter.launch(launch, o, d);
        cur.rays.push_back({o, d, 1e30});
        cur.weight.push_back(p.weight_per_photon);
        cur.time_s.push_back(0.0);
        cur.rng.emplace_back(p.seed, p.pulse, RngStream::kScatter, first + i);
    }
    stats.launched += count;
    const Atmosphere& atm = p.scene->atmosphere;
    const Media& media = p.scene->media;
    PG_CHECK(media.empty() || volume_out != nullptr);
    for (uint32_t bounce = 0; bounce < p.max_bounces && !cur.rays.empty(); ++bounce) {
        cur.hits.resize(cur.rays.size());
        p.tracer->intersect(cur.rays, cur.hits, /*coherent=*/bounce == 0);
        stats.rays += cur.rays.size();
        next.clear();
        for (size_t k = 0; k < cur.rays.size(); ++k) {
            const Hit& h = cur.hits[k];
            if (!media.empty() && interacts_in_media(p, cur, k, bounce, next, *volume_out, stats))
                continue;
            if (!h.valid) {
                ++stats.escaped;
                continue;
            }
            const Ray& r = cur.rays[k];
            const double t = cur.time_s[k] + h.t_m / kSpeedOfLight_mps;
            const double w = atm.attenuates()
                                 ? cur.weight[k] * atm.transmission(r.origin_enu, h.p_enu, h.t_m)
                                 : cur.weight[k];
            // Earliest possible arrival: straight back to the receiver from here.
            if (t + glm::length(p.receiver_enu - h.p_enu) / kSpeedOfLight_mps > p.drop_after_s) {
                ++stats.dropped_late;
                continue;
            }
            if (bounce == 0) {
                stats.first_hit_weight += w;
            } else {
                stats.later_hit_weight += w;
                ++stats.later_hits;
            }
            const Material& m = p.scene->materials[h.material];
            // A mirror reflects nothing toward any particular direction (f = 0): no gather can
            // use a photon stored there.
            if (bounce >= p.min_stored_bounce && !is_delta(m)) {
                out.push(h.p_enu, r.dir_enu, h.n_enu, w, t, h.material, uint8_t(bounce));
                ++stats.stored;
            }
            if (bounce + 1 >= p.max_bounces) continue;
            Rng& rng = cur.rng[k];
            // Russian roulette on the directional albedo a, then the BRDF's own sample: the
            // survivor's weight is multiplied by (f·cos/pdf)/a, which is 1 for the Lambertian
            // (its own path below: the same draws, without the general sample's bookkeeping).
            if (const auto* lambertian = std::get_if<LambertianMaterial>(&m)) {
                if (!(rng.uniform() < lambertian->reflectance)) {
                    ++stats.absorbed;
                    continue;
                }
                const double u1 = rng.uniform(), u2 = rng.uniform();
                next.rays.push_back({h.p_enu + surface_offset_m(h.p_enu) * h.n_enu,
                                     lambertian->sample_direction(h.n_enu, u1, u2), 1e30});
                next.weight.push_back(w);
                next.time_s.push_back(t);
                next.rng.push_back(rng);
                continue;
            }
            const double a = albedo(m, -r.dir_enu, h.n_enu);
            if (!(rng.uniform() < a)) {
                ++stats.absorbed;
                continue;
            }
            const double u1 = rng.uniform(), u2 = rng.uniform();
            const BrdfSample s = sample_brdf(m, -r.dir_enu, h.n_enu, u1, u2);
            if (!(s.weight > 0.0)) {
                ++stats.absorbed;
                continue;
            }
            next.rays.push_back({h.p_enu + surface_offset_m(h.p_enu) * h.n_enu, s.wo, 1e30});
            next.weight.push_back(s.weight == a ? w : w * (s.weight / a));
            next.time_s.push_back(t);
            next.rng.push_back(rng);
        }
        std::swap(cur, next);
    }
}

}  // namespace photongate::sim
