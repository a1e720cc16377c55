// The whole simulate-stage configuration, read from a scene file (DESIGN §4) by one reader per
// concept. read_sim_config() consumes every key or throws ConfigError.
#pragma once

#include <string>
#include <vector>

#include "sim/capture/focal_plane.h"
#include "sim/capture/gate.h"
#include "sim/core/config.h"
#include "sim/platform/platform.h"
#include "sim/scanner/beam.h"
#include "sim/scene/scene.h"

namespace photongate::sim {

// How the photon-map radiance estimate picks its photons. Radius modes are unbiased on flat
// surfaces (the estimate is the irradiance blurred by a disk of radius r); k-nearest adapts to
// the photon density and caps the radius.
struct GatherConfig {
    enum class Mode { kRadiusPixels, kRadius, kNearest } mode = Mode::kRadiusPixels;
    double radius_pixels = 0.5;  // r = radius_pixels · √(ifov_x·ifov_y) · range
    double radius_m = 0.0;
    uint32_t k_nearest = 0;
    double max_radius_m = 0.0;
    double normal_cos_min = 0.5;  // photons whose surface normal differs more are not gathered
};

// How the first-bounce (direct) return is sampled when the estimator is direct + indirect.
struct DirectConfig {
    // n: n×n sample rays (and shadow rays) per pixel; by default 4, 3 or 2 as the beam's 1/e²
    // diameter spans at most 1, at most 2 or more pixels.
    uint32_t samples_per_pixel_side = 4;
    bool beam_importance = true;  // samples follow the beam inside each pixel
};

// When the estimator is direct + indirect: a pilot of the pulse's first photons weighs the
// light that reaches a second surface against the light at the first; where even its upper
// bound is below min_share, the rest of the photons are not shot and the pulse has no
// indirect part (its bound is reported as the error left). min_share 0 never skips.
struct IndirectConfig {
    double min_share = 0.01;
    uint32_t pilot_photons = 1024;
};

// Which light each estimator covers. kPhotonMap: every order of scattering from the photon
// map (classic one-pass density estimation). kDirectIndirect: the first bounce from the beam's
// analytic intensity with a shadow ray per sample (DirectSolver), the photon map only for light
// that has bounced at least once, and no photon shooting at all where nothing can bounce twice
// (max_bounces 1, or a planar scene).
enum class Estimator { kPhotonMap, kDirectIndirect };

struct SimulationConfig {
    Estimator estimator = Estimator::kDirectIndirect;
    DirectConfig direct;
    IndirectConfig indirect;
    uint64_t photons_per_pulse = 200000;
    uint64_t seed = 1;
    uint32_t max_bounces = 4;
    uint32_t samples_per_pixel_side = 2;  // n: n×n stratified rays per pixel
    bool jitter_samples = true;
    GatherConfig gather;
    // The volume gather (media): the sphere's radius and the march step along a sample ray.
    double volume_gather_radius_m = 0.5;
    // DEMs are read only where the beam and field of view can reach terrain between these
    // heights (ENU z), plus a margin for multiple bounces.
    double terrain_min_m = -500.0, terrain_max_m = 500.0, view_margin_m = 50.0;
    // Each end of a pixel's span of bins is trimmed while the trimmed expected counts stay at
    // most this (photons): any detection probability then changes by at most this per end.
    double span_trim_photons = 1e-9;
};

struct TaskConfig {
    double start_s = 0.0;
    uint64_t pulses = 1;
};

struct InstrumentConfig {
    SourceConfig source;
    ReceiverConfig receiver;
    GateConfig gate;
};

// The beam's 1/e² diameter 2θ_d in pixels (√(IFOV_x·IFOV_y)): decides the direct samples'
// default count and the width of their density.
double beam_span_pixels(const InstrumentConfig& instrument);

struct SimConfig;
// A configuration the simulator runs but whose per-pulse figures are poor, in words (empty:
// none). Today one case: the photon map with a gather radius in pixels and a beam narrower than
// the spacing of the pixel samples. Each pulse's total then rests on the few samples whose
// gather disks hold the spot (π·(r·n)² of them on average, r the radius in pixels and n the
// samples per pixel side), so it is quantised by their number: 23 % per pulse at 1 µrad with
// the defaults (r 0.5, n 2; flat-plane example, 24 pulses), unbiased over many pulses. The direct +
// indirect estimator follows the beam instead.
std::string estimator_caveat(const SimConfig& cfg);

struct SimConfig {
    SceneConfig scene;
    InstrumentConfig instrument;
    PlatformConfig platform;
    std::vector<TaskConfig> tasks;
    SimulationConfig simulation;
    uint64_t total_pulses() const;
};

SimConfig read_sim_config(ConfigReader root);

}  // namespace photongate::sim
