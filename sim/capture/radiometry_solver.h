// Radiometry solvers: each adds its share of expected counts to one pixel sample's time
// histogram (or, for passive light, to the pixel's background rate). The family is closed
// (std::variant) and dispatched once per sample. Today: the photon-map active solver. Direct
// (next-event) illumination, volume (media), atmospheric (Measures equation) and passive (solar)
// solvers join this variant; capture.cpp needs no change beyond the visit.
#pragma once

#include <variant>
#include <vector>

#include "sim/capture/time_binning.h"
#include "sim/photon/photon_map.h"
#include "sim/scene/scene.h"
#include "sim/sim_config.h"
#include "sim/trace/embree_scene.h"

namespace photongate::sim {

// What every solver knows about one pixel sample.
struct SampleContext {
    const Hit* hit = nullptr;        // first surface along the sample ray (valid)
    glm::dvec3 rx_enu{0.0};          // receiver (entrance pupil) position
    double solid_angle_sr = 0.0;     // of this sample's share of the pixel
    double aperture_m2 = 0.0;        // A_rx
    double optics_transmission = 1.0;
    double pixel_ifov_rad = 0.0;     // √(ifov_x·ifov_y)
    double gate_start_s = 0.0;       // this pulse's gate start after emission
};

// Per-worker scratch, reused sample after sample.
struct GatherScratch {
    std::vector<uint32_t> idx;
    std::vector<double> d2;
};

struct CaptureStats {
    uint64_t samples = 0, sample_hits = 0, photon_contributions = 0;
    double gather_s = 0, binning_s = 0;
    void merge(const CaptureStats& o) {
        samples += o.samples, sample_hits += o.sample_hits, photon_contributions += o.photon_contributions;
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
    PhotonMapSolver(const GatherConfig& cfg, const Scene& scene, const PhotonMap& map)
        : cfg_(cfg), scene_(&scene), map_(&map) {}
    void add_sample(const SampleContext& s, ImpulseHistogram& h, GatherScratch& scratch,
                    CaptureStats& stats) const;

private:
    GatherConfig cfg_;
    const Scene* scene_;
    const PhotonMap* map_;
};

using RadiometrySolver = std::variant<PhotonMapSolver>;

inline void add_sample(const RadiometrySolver& solver, const SampleContext& s, ImpulseHistogram& h,
                       GatherScratch& scratch, CaptureStats& stats) {
    std::visit([&](const auto& x) { x.add_sample(s, h, scratch, stats); }, solver);
}

}  // namespace photongate::sim
