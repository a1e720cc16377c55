// The backward pass: for each pixel, n×n stratified sample rays leave the receiver along the
// pixel's line of sight; every radiometry solver adds its share at each sample's first hit; the
// pixel's arrivals are then integrated over the gate bins. A pass may use several sample sets,
// each with its own density over the pixel (pixel_sampling.h) and its own solvers: the direct
// return follows the beam, the photon-map gather covers the pixel uniformly. Pixels are
// processed in chunks of consecutive pixel indices (row-major), each chunk's rays traced
// together, shadow rays too.
#pragma once

#include <span>
#include <vector>

#include "sim/capture/focal_plane.h"
#include "sim/capture/pixel_sampling.h"
#include "sim/capture/radiometry_solver.h"
#include "sim/core/frames.h"

namespace photongate::sim {

// Sparse per-pixel spans of one pulse (or a chunk of it), pixel-major.
struct SpanBuffer {
    std::vector<uint32_t> row, col, first_bin, length;
    std::vector<float> values;
    double total_counts = 0.0;     // Σ values, in double
    double weighted_time_s = 0.0;  // Σ values · bin-centre time (after the gate start)
    void clear();
    void append(const SpanBuffer& o);
};

// One set of sample rays per pixel and the solvers that use them.
struct SampleSet {
    PixelSampling sampling;
    uint32_t stream = 0;  // jitter stream of this set (0: the photon-map gather's historical one)
    std::vector<RadiometrySolver> solvers;
    // Non-null: the solvers connect to this source, so every hit gets an emission point (a
    // point of the exit aperture, drawn per sample, when it has a radius) and, unless
    // shadow_rays is false (a scene that cannot shadow itself), a shadow ray to it.
    const Emitter* source = nullptr;
    bool shadow_rays = true;
    // This set's samples also estimate the pixel's passive (solar) background rate.
    bool passive = false;
    // This set holds a solver that integrates along the ray (the atmosphere's, the media's):
    // its solvers also see samples whose rays leave the scene (hit null), and every sample
    // carries its first leg (SampleContext).
    bool volume = false;
};

// The sun as seen by the capture (sim/scene/sun.h). A pixel's background rate is
//   b = Σ_samples [f_r(x, ω_sun, ω_rx) · E⊥ · cos θ_i · V(x) · e^{−α R} + L_sun · [ω ∈ disk]] ·
//       A_rx · dΩ_sample · T_opt · W / (h c/λ)    [photons/s],
// E⊥ = E_λ · Δλ · T_sun the irradiance on a plane facing the sun, V the visibility of the sun
// from x (a shadow ray toward it), R the (unfolded) range, W the mirrors' reflectances on the
// sample's path, L_sun = E⊥ / Ω_sun the radiance of the solar disk, seen where a sample ray
// leaves the scene within the disk's angular radius (glint off a mirror; the sun in view).
// The sky's diffuse light is not modelled.
struct PassiveSource {
    glm::dvec3 to_sun_enu{0, 0, 1};
    double irradiance_w_m2 = 0.0;  // E⊥
    double photon_energy_j = 0.0;  // h c / λ
    double cos_disk_radius = 1.0;  // cos of the disk's angular radius
    double disk_solid_angle_sr = 0.0;
};

// The source seen in a mirror (source → mirror → receiver). Its image is a point, which no
// sample ray can find; each pixel adds it when the image of the source in a mirror its samples
// hit lies inside its field of view (one reflection; mirrors are taken as planes through the hit
// triangle):
//   n = N₀ · p_beam(ω_s) · R(θ) · A_rx · T_opt · e^{−α L} / L²,  arriving at L/c,
// L = |s − m| + |m − rx| the unfolded path through the mirror point m, ω_s the direction from
// the source s to m, R the mirror's reflectance at the incidence θ there: the irradiance of the
// source's mirror image at the aperture, all of it in the one pixel that sees m.
struct MirrorImageSource {
    const Emitter* emitter = nullptr;
    double photons_per_pulse = 0.0;  // N₀
};

struct CaptureParams {
    const EmbreeScene* tracer = nullptr;
    const Scene* scene = nullptr;
    // The scene has mirrors: sample rays continue through them (up to kMaxMirrorBounces), each
    // solver then seeing the surface beyond, at the unfolded range, from the receiver's mirror
    // image, weighted by the mirrors' reflectances.
    bool mirrors = false;
    MirrorImageSource mirror_images;  // used with mirrors when emitter is set
    // Non-null when the sun is up: the passive set's samples add each pixel's background rate
    // to background_hz[pixel] (the pulse's rows·cols array; chunks write disjoint pixels).
    const PassiveSource* passive = nullptr;
    float* background_hz = nullptr;
    std::span<const SampleSet> sets;
    const ReceiverConfig* receiver = nullptr;
    const SimulationConfig* simulation = nullptr;
    RigidTransform enu_from_rx;
    double gate_start_s = 0.0;
    double gate_delta_s = 0.0;
    uint64_t seed = 0, pulse = 0;
};

// One sample set's rays of a chunk.
struct SampleSetScratch {
    std::vector<Ray> rays, shadow;
    std::vector<Hit> hits;
    std::vector<double> solid_angle;
    std::vector<glm::dvec3> source_enu;
    std::vector<uint8_t> blocked;         // per sample: 1 when the source is hidden
    std::vector<uint8_t> shadow_blocked;  // per shadow ray
    std::vector<uint32_t> shadow_of;      // sample index of each shadow ray
    // With mirrors: per sample, whether its path went through one, the product of the mirrors'
    // reflectances and the receiver's image as the last surface sees it; the first mirror hit
    // of each such sample (for the source's mirror images).
    std::vector<uint8_t> mirrored;
    std::vector<double> path_weight;
    std::vector<glm::dvec3> rx_image;
    std::vector<std::pair<uint32_t, Hit>> first_mirror;
    std::vector<uint32_t> active;
    // Mirrored samples in a layered atmosphere: the optical depth of the legs from the
    // receiver to the last mirror, and that mirror's point.
    std::vector<double> mirror_tau;
    std::vector<glm::dvec3> last_mirror;
    std::vector<Ray> bounce_rays;
    std::vector<Hit> bounce_hits;
    // Atmosphere set: per sample, the first leg's length to a surface (infinity if none) and,
    // with mirrors, its direction (the rays are then the last legs).
    std::vector<double> free_path;
    std::vector<glm::dvec3> first_dir;
    // Passive set: per sample, 1 when the hit sees the sun.
    std::vector<Ray> sun_rays;
    std::vector<uint32_t> sun_of;
    std::vector<uint8_t> sun_blocked, sun_visible;
};

inline constexpr uint32_t kMaxMirrorBounces = 4;

// Per-worker state, reused chunk after chunk.
struct CaptureWorkspace {
    std::vector<SampleSetScratch> sets;
    ImpulseHistogram histogram;
    GatherScratch scratch;
    std::vector<float> values;
    std::vector<glm::dvec3> images;  // mirror points of the pixel's source images so far
};

// Captures pixels [first, first + count) (row-major index) and appends their spans to `out`.
void capture_pixels(const CaptureParams& p, uint32_t first, uint32_t count, CaptureWorkspace& ws,
                    SpanBuffer& out, CaptureStats& stats);

}  // namespace photongate::sim
