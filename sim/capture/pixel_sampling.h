// Where a pixel's sample rays go. A pixel's count is an integral over its solid angle,
//   n_pix = ∫_pix g(ω) dΩ = ∫∫ g(u, v) · (1 + u² + v²)^{-3/2} du dv,
// estimated from n×n samples (u_i, v_j) on a product grid with one stratum per row and column
// of the grid (each coordinate stratified and jittered on its own axis), each sample weighted by
//   dΩ_ij = cos³θ / (n² · q_u(u_i) · q_v(v_j)),
// q the sampling density on the pixel's [u0, u1] × [v0, v1]. Uniform: q = 1/Δu · 1/Δv, the
// classic stratified estimate. Beam: q per axis is a normal truncated to the pixel, centred on
// the beam axis as the receiver sees it and 1.5× wider than the beam, so the samples follow a
// beam narrower than the pixel (a 0.3 mrad beam in a 0.6 mrad pixel puts most samples where the
// light is) while the weights stay bounded (g/q → 0 in the tails because q is the wider one).
// Both are unbiased for any integrand; the beam density makes the direct return's estimate
// nearly exact when the beam dominates the integrand.
#pragma once

#include <cstdint>

namespace photongate::sim {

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

// The sampling density on one focal-plane axis.
struct AxisDensity {
    bool beam = false;       // false: uniform
    double centre = 0.0;     // tangent coordinate of the beam axis
    double sigma = 1.0;      // tangent-coordinate spread of the density
};

struct PixelSampling {
    uint32_t n = 2;          // n×n samples per pixel
    bool jitter = true;      // jitter inside each stratum (else stratum midpoints)
    AxisDensity u, v;

    // Sample k ∈ [0, n) along an axis spanning [lo, hi], with xi ∈ [0, 1) the jitter in its
    // stratum: the coordinate and 1/q (the per-axis weight, before the 1/n).
    static void axis_sample(const AxisDensity& d, double lo, double hi, uint32_t k, uint32_t n, double xi,
                            double& coord, double& inv_density);
};

}  // namespace photongate::sim
