// The density noise filter with its parameters derived from the Geiger noise model
// (noise_model.h) instead of chosen by hand.
//
// A point is kept when at least K_i other points lie within r. For a noise point at x with
// μ = μ(x, r) expected uncorrelated noise neighbours (Poisson) and probability q of a
// correlated partner inside the sphere (its crosstalk or afterpulse), the survival is
//   S(μ, q, K) ≈ (1 − q)·P(Poisson(μ) ≥ K) + q·P(Poisson(μ) ≥ K − 1)
// (exactly: a compound Poisson tail over the distribution of partners, crosstalk cascades and
// the neighbours' own partners included, below), and K_i is the smallest K ≥ 1 with S ≤ the target.
// The radius is the smallest r on a geometric grid whose predicted surface-point keep,
// P(Poisson(σ·π·r² + μ) ≥ K) averaged over a sample of surface-like points (σ = 8/(π·d8²) from the
// distance d8 to the 8th neighbour; a point is surface-like when the model explains at most a
// quarter of those 8), reaches the signal-keep target (else the grid's best). Positions are ENU
// metres. Not thread-safe.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <vector>

#include "products/noise_model.h"

namespace photongate::products {

// P(Poisson(mu) ≥ k); 1 for k ≤ 0. Accurate in the far tail (summed from k upward).
double poisson_tail(double mu, int k);
// S(μ, C, K) = P(N ≥ K) for the neighbour count N = Σ_{i ≤ Poisson(μ)} (1 + C'_i) + C: the
// point's partners C and each noise neighbour's partners inside the sphere C' (noise_model.h;
// compound Poisson by Panjer's recursion). Without partners it is P(Poisson(μ) ≥ K).
double noise_survival(double mu, const Partners& partners, int k);
inline double noise_survival(double mu, double q, int k) {
    return noise_survival(mu, single_partner(q), k);
}
// The smallest K ≥ 1 with noise_survival ≤ target (target in (0, 0.5]).
int min_neighbors_for(double mu, const Partners& partners, double target);
inline int min_neighbors_for(double mu, double q, double target) {
    return min_neighbors_for(mu, single_partner(q), target);
}

struct AutoDenoiseParams {
    double target_survival = 0.01;  // allowed survival of a noise point away from the surface
    double signal_keep = 0.99;      // predicted keep of surface points the radius must reach
    uint64_t seed = 1;              // for the model's noise sample (predicted survival)
};

struct AutoDenoiseResult {
    double radius_m = 0.0;
    std::vector<uint8_t> keep;              // per point
    std::vector<int> min_neighbors;         // K_i
    std::vector<double> expected_noise;     // μ_i at the radius
    std::vector<double> noise_survival;     // S(μ_i, q_i, K_i): P(kept) if it were isolated noise
    double surface_density_per_m2 = 0.0;    // median σ of the surface-like sample
    double predicted_signal_keep = 0.0;     // at the chosen radius
    double predicted_noise_survival = 0.0;  // mean S over noise drawn from the model
    double expected_noise_points = 0.0;     // Σ ν·armed time
    size_t surface_sample = 0, noise_sample = 0;
    std::vector<std::pair<double, double>> radius_scan;  // (r, predicted surface keep)
};

// `origin[i]` is point i's pixel-pulse and time. `in.max_radius_m` is ignored (set here).
AutoDenoiseResult auto_denoise(const std::vector<glm::dvec3>& p_enu,
                               const std::vector<NoiseOrigin>& origin, const NoiseModelInputs& in,
                               const AutoDenoiseParams& params);

}  // namespace photongate::products
