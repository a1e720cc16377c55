// The sampling routines every stage uses (one copy each): random variates on the counter-based
// Rng (standard normal, Poisson, gamma), the Box–Muller transform for stages that draw a normal
// from two given uniforms, and the standard normal CDF, its inverse and a truncated-normal
// sampler by inversion (the pixel sampling's beam density). Each variate is exact in distribution
// (up to double rounding and the 53-bit resolution of Rng::uniform), uses only Rng, so a draw is
// the same on every platform and standard library, and costs O(1) draws on average for any mean
// or shape.
//
//  - std_normal: ziggurat, 128 layers (Marsaglia & Tsang, J. Stat. Softw. 5(8), 2000) with
//    Doornik's independent layer and value bits (2005): one 32-bit draw for 98.8% of the samples,
//    an exact rejection test or Marsaglia's tail algorithm (Ann. Math. Stat. 35, 1964) otherwise.
//  - poisson: mean < 10 by inversion (sequential search from 0, one uniform); mean ≥ 10 by
//    Hörmann's transformed rejection with squeeze, PTRS (Insurance: Mathematics and Economics 12,
//    1993; the variant NumPy uses), two uniforms for ~90% of the draws. Its acceptance test uses
//    log k! from a table below 16 and Stirling's series above (error < 1/(1680 k⁷) < 3e-12), and
//    the pmf in the cancellation-free form k − λ − k·log1p((k − λ)/λ) − ½log(2πk) − c(k), so
//    means of 1e12 and beyond keep full precision.
//  - gamma (unit scale): shape ≥ 1 by Marsaglia & Tsang's squeeze method (ACM TOMS 26(3), 2000),
//    one normal and one uniform for ~98% of the draws at shape 1 and more above; shape < 1 as
//    Gamma(shape + 1)·U^(1/shape) (ibid., §6).
//
// Stateless functions; thread-safe (the ziggurat's table is immutable after static
// initialisation); each thread passes its own Rng.
#pragma once

#include <cmath>
#include <cstdint>
#include <span>

#include "sim/core/rng.h"
#include "sim/core/units.h"

namespace photongate {

// N(0, 1).
double std_normal(Rng& rng);
// x[j] += sigma · N(0, 1) for every j, in order (the same draws as std_normal one by one).
void add_normal_noise(Rng& rng, double sigma, std::span<double> x);
// Poisson(mean), mean ≥ 0 (0 gives 0). Means beyond 2^62 are not supported (PG_DCHECK).
int64_t poisson(Rng& rng, double mean);
// Poisson(mean) conditioned on ≥ 1, by inversion, for small means (mean > 0; the expected
// number of terms is about 1 + mean/2).
int64_t zero_truncated_poisson(Rng& rng, double mean);
// Gamma(shape, scale 1), shape > 0.
double gamma(Rng& rng, double shape);

// Poisson mean at and above which poisson() uses PTRS rather than inversion.
inline constexpr double kPoissonRejectionMinMean = 10.0;

// Box–Muller in polar form: from u1 ∈ (0, 1] and u2 ∈ [0, 1), radius √(−2 ln u1) and angle
// 2π·u2; radius·cos(angle) and radius·sin(angle) are independent N(0, 1). For draws whose
// uniforms come from a fixed place in a stream (platform noise, Geiger jitter, beam angles):
// the arithmetic is fixed, so the value is the same on every compiler.
struct NormalPolar {
    double radius, angle;
};
inline NormalPolar box_muller(double u1, double u2) {
    return {std::sqrt(-2.0 * std::log(u1)), 2.0 * kPi * u2};
}

// Standard normal CDF Φ and its inverse (rational approximation refined by one Halley step:
// |Φ(Φ⁻¹(p)) − p| ≤ 1e-14·p for p in [1e-300, 1 − 1e-16]).
double normal_cdf(double x);
double normal_cdf_inverse(double p);

// Draws x from the standard normal truncated to [a, b] at quantile xi ∈ [0, 1) of that
// truncated law, and returns its density there. Far-tail intervals are reflected so the CDF
// differences keep full relative precision; an interval whose mass underflows (beyond ~37σ) is
// sampled uniformly.
struct TruncatedSample {
    double x = 0.0, pdf = 0.0;
};
TruncatedSample sample_truncated_normal(double a, double b, double xi);

}  // namespace photongate
