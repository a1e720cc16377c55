// Exact random variates on the counter-based Rng for the detector models: standard normal,
// Poisson and gamma. Each is exact in distribution (up to double rounding and the 53-bit
// resolution of Rng::uniform), uses only Rng, so a draw is the same on every platform and
// standard library, and costs O(1) draws on average for any mean or shape.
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

#include <cstdint>
#include <span>

#include "sim/core/rng.h"

namespace photongate::detect {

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

}  // namespace photongate::detect
