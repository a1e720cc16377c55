// The forward pass (photon shooting): photons leave the emitter, are traced through the scene
// and stored at every surface interaction; they continue by importance-sampling the BRDF
// (weight ×= f·cos/pdf / P_survive) with Russian roulette on the albedo, up to max_bounces.
// Atmospheric extinction multiplies the weight by exp(−α·d) on every segment. In media the free
// path is sampled (σ_t along the segment, before its surface): an interaction there is stored
// in the volume store (its weight before the albedo), survives roulette on the medium's
// albedo and leaves in a direction drawn from the medium's phase function (leaves: a leaf
// normal, then reflection or transmission). Interactions in media count as bounces. A photon is
// dropped as soon as even its direct return to the receiver would arrive after the gate closes.
#pragma once

#include <cstdint>

#include "sim/photon/emitter.h"
#include "sim/photon/photon_map.h"
#include "sim/scene/scene.h"
#include "sim/trace/embree_scene.h"

namespace photongate::sim {

struct ForwardPassParams {
    const EmbreeScene* tracer = nullptr;
    const Scene* scene = nullptr;
    Emitter emitter;
    glm::dvec3 receiver_enu{0.0};
    double weight_per_photon = 0.0;  // N₀ / N_model
    double drop_after_s = 1e30;      // arrival time after which nothing reaches the gate
    uint32_t max_bounces = 4;
    // Interactions before this one are traced but not stored (1 beside a direct solver, which
    // covers the first bounce itself).
    uint32_t min_stored_bounce = 0;
    uint64_t seed = 0, pulse = 0;
};

// Counters; merged across batches by summation.
struct ForwardStats {
    uint64_t launched = 0, rays = 0, stored = 0, escaped = 0, absorbed = 0, dropped_late = 0;
    uint64_t volume_stored = 0;  // interactions stored in the volume store
    // Energy (real photons) arriving at first and at later surface interactions that can still
    // reach the gate, and the number of later interactions: what the indirect pilot weighs.
    double first_hit_weight = 0, later_hit_weight = 0;
    uint64_t later_hits = 0;
    void merge(const ForwardStats& o);
};

// Traces photons [first, first + count) of the pulse; appends the stored photons to `out` (and
// interactions in media to `volume_out`, which must be given when the scene has media; their
// `material` is the medium's index) in a deterministic order (by bounce, then photon index).
void trace_photon_batch(const ForwardPassParams& p, uint64_t first, uint32_t count,
                        PhotonStore& out, ForwardStats& stats, PhotonStore* volume_out = nullptr);

}  // namespace photongate::sim
