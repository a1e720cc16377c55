// Expected uncorrelated Geiger-mode noise (dark counts and passive background) where the points
// are, from the detector's rates and the pixel-ray geometry of every pulse.
//
// An armed pixel fires on noise at the rate ν = d + η·f·b (dark count rate, PDE × fill factor ×
// the pixel's background photon rate, docs/detector.md), and the point lies on the pixel-centre
// ray at the range of the fire time (georef.h). Whether a pixel is armed is observable: from the
// gate start + arming delay to the gate end, except for the dead time after each of its
// detections. For a counting process N with intensity ν·1{armed(t)}, N(t) − ∫ν·1{armed} dt is a
// martingale, so (optional stopping) Σ over pixel-pulses of ν × the armed time whose ray point
// lies in a region is the expected number of noise points there: first-arrival blocking by the
// signal, crosstalk and dead time are included without a model of the signal. Within a sphere
// B(x, r) this is
//   μ(x, r) = Σ_{pulses p, pixels j} ν_pj · |{t armed : rx_p + R(t)·u_pj ∈ B(x, r)}|,
// the time measure of the armed part of ray (p, j)'s chord. With many interleaved rays it is the
// cone-spread density λ = ν·(2/c)/(IFOV_x·IFOV_y·R²) per pulse times 4/3·π·r³; when r is below
// the pixel spacing of a repeated (static) geometry it is the line density ν·(2/c)·2r per ray.
//
// Positions are ENU metres (the site origin of the file). Read-only after construction, so
// thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include "detect/detect_records.h"
#include "products/georef.h"
#include "sim/sim_records.h"

namespace photongate::products {

// The Geiger detector values the noise depends on (SI).
struct GeigerNoiseParams {
    double dark_count_rate_hz = 0.0;
    double pde = 0.0, fill_factor = 1.0;  // η, f
    double dead_time_s = 0.0, arming_delay_s = 0.0, jitter_s = 0.0;
    double crosstalk_probability = 0.0;  // per fire, per 4-neighbour
    double afterpulse_probability = 0.0, afterpulse_delay_s = 0.0;
};

// From a detections file's resolved detector JSON (@detector_json), read by the detector's own
// reader (read_detector). InputError naming `file` when it is not Geiger mode or a key is bad.
GeigerNoiseParams geiger_noise_params(const std::string& detector_json, const std::string& file);

struct NoiseModelInputs {
    const sim::CubeHeader& header;
    std::span<const sim::PulseRecord> pulses;
    std::span<const glm::dvec3> los_rx;             // rows·cols, receiver frame
    std::span<const detect::Detection> detections;  // every detection of the file
    std::span<const float> background_rate_hz;  // n_pulses·rows·cols photons/s, or empty (none)
    GeigerNoiseParams params;
    PoseSource pose = PoseSource::kReported;  // the poses the points were placed with
    double max_radius_m = 1.0;                // largest sphere radius that will be queried
};

// Where a (real or hypothetical) noise point came from: its pixel-pulse and time after emission.
struct NoiseOrigin {
    uint32_t pulse = 0, row = 0, col = 0;
    double t_s = 0.0;
};

// How many correlated partners (crosstalk descendants, an afterpulse) a noise fire has inside the
// sphere: p[c] = P(C = c) for c < kPartnerBins − 1; the last entry is P(C ≥ kPartnerBins − 1).
inline constexpr int kPartnerBins = 8;
using PartnerDistribution = std::array<double, kPartnerBins>;
// The partners of a noise point, and those of one of its noise neighbours that fall inside its
// sphere (the neighbour's partners sit a pixel spacing d from it: each is inside with the
// overlap fraction of two spheres of radius r at distance d, 1 − 3/4·(d/r) + 1/16·(d/r)³).
struct Partners {
    PartnerDistribution own{1.0};
    PartnerDistribution neighbour{1.0};
};
// One partner with probability q, for the point and each neighbour alike.
Partners single_partner(double q);

class GeigerNoiseModel {
  public:
    explicit GeigerNoiseModel(const NoiseModelInputs& in);

    // μ(x, r): expected uncorrelated noise points within r of p_enu from other fires. The point's
    // own pixel-pulse (`own`, may be null) counts only after it re-arms (t > own.t + dead time).
    double expected_in_sphere(const glm::dvec3& p_enu, double radius_m,
                              const NoiseOrigin* own) const;
    // The partners of a noise fire at `o` (point p_enu) within the radius: crosstalk into each
    // armed 4-neighbour whose ray passes within it (probability p each), their own crosstalk into
    // their 3 further neighbours when two pixel spacings fit in the radius (a branching process:
    // total progeny T(s) = s·G1(T(s)), G1 = (1 − p + p·s)³; C(s) = G0(T(s)), G0 = (1 − p + p·s)^n),
    // times an afterpulse inside the sphere and the gate. Overlaps of cascades are neglected.
    Partners partners(const NoiseOrigin& o, const glm::dvec3& p_enu, double radius_m) const;
    // Σ ν·armed time: the expected number of uncorrelated noise detections in the file.
    double expected_total() const { return total_; }
    // Noise points drawn from the intensity ν·1{armed} (deterministic for a seed).
    struct Sample {
        NoiseOrigin origin;
        glm::dvec3 p_enu{0.0};
    };
    std::vector<Sample> sample(size_t n, uint64_t seed) const;
    double rate_hz(uint32_t pulse, uint32_t pixel) const;
    double max_radius_m() const { return max_radius_m_; }

  private:
    struct Pulse {
        PulseGeometry g;
        glm::dquat q_rx_from_enu{1, 0, 0, 0};
        double t_arm_s = 0.0, t_end_s = 0.0;
        uint64_t det_begin = 0,
                 det_end = 0;      // into det_pixel_/det_time_, sorted by pixel then time
        double noise_total = 0.0;  // Σ_j ν_pj · armed time
    };
    // Calls f(t0, t1) for each armed interval of pixel-pulse (p, j), clipped below at t_from.
    template <class F>
    void for_armed(const Pulse& p, uint32_t pixel, double t_from, F&& f) const;
    double time_at_range(const Pulse& p, const glm::dvec3& u_enu, double range_m) const;
    // Pixels whose rays may pass within radius of x_rx (receiver frame), by tangent-plane bins.
    template <class F>
    void for_candidate_pixels(const glm::dvec3& x_rx, double radius_m, F&& f) const;
    bool armed_at(const Pulse& p, uint32_t pixel, double t_s) const;
    uint64_t cell_key(const glm::dvec3& p_enu) const;

    uint32_t rows_ = 0, cols_ = 0;
    std::vector<glm::dvec3> los_rx_;
    std::vector<float> background_hz_;
    GeigerNoiseParams params_;
    double eta_ = 0.0, max_radius_m_ = 0.0, total_ = 0.0;
    std::vector<Pulse> pulses_;
    std::vector<uint32_t> det_pixel_;
    std::vector<double> det_time_;
    // Tangent-plane bins of the pixel lines of sight (rx frame): CSR over bins.
    double tan_a0_ = 0.0, tan_b0_ = 0.0, tan_bin_ = 1.0;
    int tan_na_ = 1, tan_nb_ = 1;
    std::vector<uint32_t> bin_start_, bin_pixels_;
    // Spatial hash: cell → pulses whose armed rays pass within max_radius of the cell.
    double cell_m_ = 1.0;
    std::unordered_map<uint64_t, std::pair<uint32_t, uint32_t>>
        cells_;  // begin, end in cell_pulses_
    std::vector<uint32_t> cell_pulses_;
};

}  // namespace photongate::products
