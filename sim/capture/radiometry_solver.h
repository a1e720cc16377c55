// Radiometry solvers: each adds its share of expected counts to one pixel sample's time
// histogram. The family is closed (std::variant) and dispatched once per sample. Today: the
// photon-map solver (all light, or only light that has bounced at least once), the direct
// solver (the first bounce, from the beam's analytic intensity and a shadow ray) and the
// atmosphere's single-scattering return (the Measures equation). A volume (media) solver joins
// this variant. The passive (solar) rate is not a time histogram and is summed by the capture
// itself (capture.h, PassiveSource).
#pragma once

#include <variant>
#include <vector>

#include "sim/capture/time_binning.h"
#include "sim/photon/emitter.h"
#include "sim/photon/photon_map.h"
#include "sim/scene/scene.h"
#include "sim/sim_config.h"
#include "sim/trace/embree_scene.h"

namespace photongate::sim {

// What every solver knows about one pixel sample.
struct SampleContext {
    // First surface along the sample ray (valid), after any mirrors; null for a ray that leaves
    // the scene, which only a set with an AtmosphereSolver passes on.
    const Hit* hit = nullptr;
    glm::dvec3 rx_enu{0.0};       // receiver (entrance pupil) position
    double solid_angle_sr = 0.0;  // of this sample's share of the pixel
    double aperture_m2 = 0.0;     // A_rx
    double optics_transmission = 1.0;
    double pixel_ifov_rad = 0.0;  // √(ifov_x·ifov_y)
    double gate_start_s = 0.0;    // this pulse's gate start after emission
    // For solvers that connect to the source: the emission point used for this sample (the
    // source position, or a point of its exit aperture) and whether the hit sees it.
    glm::dvec3 source_enu{0.0};
    bool source_visible = true;
    bool source_sampled = false;   // source_enu holds this sample's emission point
    glm::dvec3 receiver_enu{0.0};  // the receiver itself (rx_enu is its image behind mirrors)
    bool mirrored = false;         // the sample's path went through a mirror
    // A sample through mirrors in a layered atmosphere: the real legs' optical depth up to the
    // last mirror, and its point (receiver_transmission uses them).
    bool layered_mirror_path = false;
    glm::dvec3 last_mirror_enu{0.0};
    double mirror_legs_tau = 0.0;
    // Sets with an AtmosphereSolver: the sample ray's first leg (from the receiver, before any
    // mirror) and its length to the first surface (infinity when it leaves the scene).
    glm::dvec3 ray_dir_enu{0.0, 0.0, 1.0};
    double free_path_m = 0.0;
};

// Transmission from x to the receiver along the sample's real path, d = |x − rx_enu| (the
// unfolded distance): the straight line in a homogeneous atmosphere, the legs through the
// mirrors in a layered one.
// `legs_tau` and `last_mirror`: the layered case's legs (null otherwise).
inline double path_transmission(const Atmosphere& atm, const glm::dvec3& x,
                                const glm::dvec3& rx_seen, double d, const double* legs_tau,
                                const glm::dvec3* last_mirror) {
    if (!atm.attenuates()) return 1.0;
    if (!legs_tau) return atm.transmission(x, rx_seen, d);
    return std::exp(-*legs_tau - atm.optical_depth(x, *last_mirror, glm::length(x - *last_mirror)));
}
inline double receiver_transmission(const Atmosphere& atm, const SampleContext& s,
                                    const glm::dvec3& x, double d) {
    return s.layered_mirror_path
               ? path_transmission(atm, x, s.rx_enu, d, &s.mirror_legs_tau, &s.last_mirror_enu)
               : path_transmission(atm, x, s.rx_enu, d, nullptr, nullptr);
}

// Transmission of the media from x straight to the receiver. A path through mirrors is taken
// as free of media (docs/physics.md, Media: limits).
inline double media_receiver_transmission(const Media& media, const SampleContext& s,
                                          const glm::dvec3& x) {
    if (media.empty() || s.mirrored) return 1.0;
    return media.transmission(x, s.receiver_enu);
}

// Per-worker scratch, reused sample after sample.
struct GatherScratch {
    std::vector<uint32_t> idx;
    std::vector<double> d2;
    // AtmosphereSolver: the pixel's samples summed on its path-length grid, [lo, hi) touched.
    // Zero-paged like the histogram's bins: the grid spans the gate at 1–64 steps a bin.
    ZeroPagedArray atmosphere;
    size_t atmosphere_lo = SIZE_MAX, atmosphere_hi = 0;
    // Media solvers: the sample ray's stretches through the media.
    std::vector<MediumInterval> media;
};

struct CaptureStats {
    uint64_t samples = 0, sample_hits = 0, photon_contributions = 0;
    uint64_t shadow_rays = 0, direct_contributions = 0, gathers = 0, atmosphere_steps = 0;
    uint64_t media_steps = 0, volume_gathers = 0;
    double gather_s = 0, binning_s = 0;
    void merge(const CaptureStats& o) {
        samples += o.samples, sample_hits += o.sample_hits,
            photon_contributions += o.photon_contributions;
        shadow_rays += o.shadow_rays, direct_contributions += o.direct_contributions,
            gathers += o.gathers;
        atmosphere_steps += o.atmosphere_steps;
        media_steps += o.media_steps, volume_gathers += o.volume_gathers;
        gather_s += o.gather_s, binning_s += o.binning_s;
    }
};

// Photon-map radiance estimate toward the receiver (DESIGN §3):
//   L(x → rx) = Σ_p f_r(x_p, ω_p, ω_o) · w_p / (π r²)
//   n_p = L_p · A_rx · Ω_sample · T_opt · T_atm(|x_p − rx|),
// photon p arriving at t_p + |x_p − rx|/c. Only photons whose surface normal is within
// acos(normal_cos_min) of the sample's are gathered (no leaks through thin walls or corners).
class PhotonMapSolver {
  public:
    // min_bounce 1 gathers only photons that have already been scattered once (the indirect
    // part beside a DirectSolver); 0 gathers all.
    PhotonMapSolver(const GatherConfig& cfg, const Scene& scene, const PhotonMap& map,
                    uint8_t min_bounce = 0)
        : cfg_(cfg), scene_(&scene), map_(&map), min_bounce_(min_bounce) {}
    void add_sample(const SampleContext& s, ImpulseHistogram& h, GatherScratch& scratch,
                    CaptureStats& stats) const;

  private:
    GatherConfig cfg_;
    const Scene* scene_;
    const PhotonMap* map_;
    uint8_t min_bounce_ = 0;
};

// The first-bounce (direct) return, exact up to the pixel quadrature: at the sample's hit x,
// seen at range R, with the emission point s at distance d and direction ω = (x − s)/d,
//   E(x) = N₀ · p_beam(ω) · cos θ_i / d² · e^{−α d}     [photons/m²]
//   n    = f_r(x, −ω, ω_rx) · E(x) · A_rx · Ω_sample · T_opt · e^{−α R},
// arriving at (d + R)/c; nothing when the hit does not see s (shadow ray) or faces away.
// p_beam is the beam's angular density (beam_pdf_solid_angle_src), the same law the photon
// shooter samples, so the sum over a pixel's samples is the photon map's bounce-0 estimate
// without its density-estimation noise and blur.
class DirectSolver {
  public:
    DirectSolver(const Scene& scene, const Emitter& emitter, double photons_per_pulse)
        : scene_(&scene),
          emitter_(emitter),
          n0_(photons_per_pulse),
          q_src_from_enu_(glm::conjugate(emitter.q_enu_from_src)) {}
    void add_sample(const SampleContext& s, ImpulseHistogram& h, GatherScratch& scratch,
                    CaptureStats& stats) const;

  private:
    const Scene* scene_;
    Emitter emitter_;
    double n0_;
    glm::dquat q_src_from_enu_;
};

// The atmosphere's single-scattering return along one pixel sample: the Measures equation
// resolved per solid angle. The volume element at range R along the sample ray (direction ω,
// from the receiver rx), x = rx + R·ω, at distance d = |x − s| from the emission point s, sends
//   dn = N₀ · p_beam((x − s)/d) · β_π(x) · e^{−τ(s→x) − τ(x→rx)} / d² · A_rx · T_opt · dΩ · dR
// photons back, arriving at L/c, L = d + R. Summed over a pixel's samples, p_beam · dΩ / d²
// · R² is the overlap form factor ξ_pix(R) of the pixel and the beam, so bi-static blind zones
// and the full-overlap range come out of the geometry. The path length L is stepped on a grid
// aligned with the gate's bins (h = Δ/⌈Δ/σ_pulse⌉: each bin gets the same number of steps, the
// pulse smooths what lies between them), R(L) = (L² − |a|²)/(2(L + a·ω)), a = rx − s, exactly;
// each step's dR is R(L_b) − R(L_a) and its integrand is taken at the step's middle. The ray
// stops at its first surface (the surface's own return is the other solvers'); a ray that
// leaves the scene runs to the end of the gate. It starts at a near range of ten receiver
// aperture diameters: closer, a point receiver's 1/R² overstates what a finite aperture
// focused at infinity collects (and diverges at R → 0). The beam is taken as unobstructed
// between the source and the air the sample sees (exact co-axially). Light scattered more
// than once is not modelled.
// The atmosphere's path-length grid and the pulse integrated over the bins at each step's
// phase in its bin: they depend on the gate's bins and the pulse only, so one per run.
struct AtmosphereGrid {
    AtmosphereGrid(const BinKernel& kernel, double gate_delta_s, const PulseProfile& pulse);
    double step_s = 0.0;  // h
    double tau_lo_s = 0.0,
           tau_hi_s = 0.0;  // arrivals (after the gate start) that can reach the gate
    int64_t k_first = 0;    // steps [k_first, k_first + n_steps)
    size_t n_steps = 0;
    int steps_per_bin = 1, bin_j_lo = 0,
        bin_width = 0;  // steps_per_bin phases × bin_width bins from bin_j_lo
    uint32_t n_bins = 0;
    std::vector<double> bin_weights;
};

class AtmosphereSolver {
  public:
    // near_range_m: where the integration starts (the point-receiver model's limit).
    AtmosphereSolver(const Scene& scene, const Emitter& emitter, double photons_per_pulse,
                     double optics_transmission, double near_range_m, const AtmosphereGrid& grid);
    // Sums the sample on the grid in `scratch`; finish_pixel deposits the pixel's sum (one
    // deposit per step instead of one per sample and step).
    void add_sample(const SampleContext& s, ImpulseHistogram& h, GatherScratch& scratch,
                    CaptureStats& stats) const;
    void finish_pixel(ImpulseHistogram& h, GatherScratch& scratch) const;

  private:
    const Atmosphere* atm_;
    const Media* media_;  // attenuate the air's return behind and inside them
    const AtmosphereGrid* grid_;
    Emitter emitter_;
    double n0_, optics_, near_range_m_;
    glm::dquat q_src_from_enu_;
    double beam_scale_rad_;
};

// The media's single-scattering return along one pixel sample, exact up to the step
// quadrature. The sample ray's stretch through each medium before its first surface is cut into
// steps of at most a quarter of a gate bin and of the pulse's σ in range; a step at range R
// (x = rx + R·ω_ray, at d from the emission point s, ω = (x − s)/d) sends
//   n = N₀ · p_beam(ω) · σ(ω → −ω_ray) · A_rx · Ω_sample · T_opt / d² · ∫_step e^{−τ(s→x) −
//   τ(x→rx)} dR
// photons back, arriving at (d + R)/c; τ holds the atmosphere and every medium on both legs.
// The integral is exact for τ linear along the step (it is, inside one medium, for a co-axial
// source); p_beam, σ and 1/d² are taken at the step's middle. As for the atmosphere, the beam
// is taken as unobstructed between the source and the medium the sample sees (exact
// co-axially), and a sample through a mirror sees no media beyond it.
class MediaSolver {
  public:
    MediaSolver(const Scene& scene, const Emitter& emitter, double photons_per_pulse, double step_m)
        : scene_(&scene),
          emitter_(emitter),
          n0_(photons_per_pulse),
          step_m_(step_m),
          q_src_from_enu_(glm::conjugate(emitter.q_enu_from_src)) {}
    void add_sample(const SampleContext& s, ImpulseHistogram& h, GatherScratch& scratch,
                    CaptureStats& stats) const;

  private:
    const Scene* scene_;
    Emitter emitter_;
    double n0_, step_m_;
    glm::dquat q_src_from_enu_;
};

// The volume photon map's estimate along one pixel sample (DESIGN §3): the sample ray's
// stretch through each medium before its first surface is marched in steps of the gather
// radius r, and at each step point the photons within r add
//   n_p = σ(ω_p → −ω_ray)/σ_t(ω_p) · w_p / ((4/3)π r³) · Δs · A_rx · Ω_sample · T_opt · T(x_p →
//   rx),
// arriving at t_p + |x_p − rx|/c. Photons are stored at every interaction in a medium (before
// its albedo), where their density is σ_t times the fluence: σ/σ_t turns it into the radiance
// scattered toward the receiver. r follows the surface gather's rule at the step's range
// (radius_m; radius_pixels · IFOV · R; max_radius_m for nearest-neighbour gathers).
class VolumePhotonSolver {
  public:
    VolumePhotonSolver(double radius_m, const Scene& scene, const PhotonMap& map,
                       uint8_t min_bounce)
        : radius_m_(radius_m), scene_(&scene), map_(&map), min_bounce_(min_bounce) {}
    void add_sample(const SampleContext& s, ImpulseHistogram& h, GatherScratch& scratch,
                    CaptureStats& stats) const;

  private:
    double radius_m_;
    const Scene* scene_;
    const PhotonMap* map_;
    uint8_t min_bounce_ = 0;
};

using RadiometrySolver =
    std::variant<PhotonMapSolver, DirectSolver, AtmosphereSolver, MediaSolver, VolumePhotonSolver>;

inline void add_sample(const RadiometrySolver& solver, const SampleContext& s, ImpulseHistogram& h,
                       GatherScratch& scratch, CaptureStats& stats) {
    std::visit([&](const auto& x) { x.add_sample(s, h, scratch, stats); }, solver);
}

// After a pixel's samples: solvers that sum over them deposit the sum.
inline void finish_pixel(const RadiometrySolver& solver, ImpulseHistogram& h,
                         GatherScratch& scratch) {
    std::visit(
        [&](const auto& x) {
            if constexpr (requires { x.finish_pixel(h, scratch); }) x.finish_pixel(h, scratch);
        },
        solver);
}

}  // namespace photongate::sim
