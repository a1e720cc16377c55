// Where a pixel's sample rays go. A pixel's count is an integral over its solid angle,
//   n_pix = ∫_pix g(ω) dΩ = ∫∫ g(u, v) · (1 + u² + v²)^{-3/2} du dv,
// estimated from n×n jittered stratified samples (u_i, v_j), each weighted by
//   dΩ_ij = cos³θ / (n² · q_u(u_i) · q_v(v_j)),
// q the sampling density on the pixel's [u0, u1] × [v0, v1] (each coordinate drawn on its own
// axis from its stratum of q's quantiles). Uniform: q = 1/Δu · 1/Δv, the classic stratified
// estimate. Beam: per axis, a normal truncated to the pixel, centred on the beam axis as the
// receiver sees it and 1.5× wider than the beam, so the samples follow a beam narrower than the
// pixel while the weights stay bounded (g/q → 0 in the tails, q being the wider law). The beam
// density is tabulated once per run and pixel row (column): its inverse CDF at K + 1 knots,
// linear between them, i.e. q piecewise constant, 1/(K·Δx) on each of the K cells — itself an
// exact density, so the estimate stays unbiased, and no transcendental function is evaluated
// per sample. Both densities are unbiased for any integrand; the beam one makes the direct
// return's estimate nearly exact where the beam dominates the integrand.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "sim/core/sampling.h"  // normal_cdf, normal_cdf_inverse, sample_truncated_normal

namespace photongate::sim {

// The beam density on one focal-plane axis, for each pixel index along it (rows for u,
// columns for v). Default-constructed: uniform.
class AxisDensity {
  public:
    static constexpr uint32_t kCells = 64;
    AxisDensity() = default;
    // Pixel k spans [lo + k·step, lo + (k + 1)·step]; the normal has this centre and sigma.
    AxisDensity(uint32_t pixels, double lo, double step, double centre, double sigma);
    bool uniform() const { return knots_.empty(); }
    // The coordinate at `quantile` ∈ [0, 1) of pixel k's density, and 1/q there.
    void sample(uint32_t k, double quantile, double& coord, double& inv_density) const {
        const double* x = &knots_[size_t(k) * (kCells + 1)];
        const double f = quantile * kCells;
        const uint32_t c = std::min(uint32_t(f), kCells - 1);
        const double dx = x[c + 1] - x[c];
        coord = x[c] + (f - c) * dx;
        inv_density = kCells * dx;
    }

  private:
    std::vector<double> knots_;  // pixels × (kCells + 1)
};

struct PixelSampling {
    uint32_t n = 2;                  // n×n samples per pixel
    bool jitter = true;              // jitter inside each stratum (else stratum midpoints)
    const AxisDensity* u = nullptr;  // null: uniform along rows
    const AxisDensity* v = nullptr;  // null: uniform along columns
};

}  // namespace photongate::sim
