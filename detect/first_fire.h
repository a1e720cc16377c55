// The first fire of an armed Geiger-mode pixel over gate bins whose primary-event rate is
// constant inside each bin (detect/apd_geiger.h): bin k of width Δ holds m_k expected events;
// the fire falls in bin k with P_k = exp(−Σ_{j<k} m_j)(1 − exp(−m_k)) and inside it with
// density ∝ exp(−m_k τ/Δ). Exact moments, used by the error budget (apps/error_budget.h) and the
// first-photon correction (products/first_photon.h). Header-only, so products/ may use it.
#pragma once

#include <algorithm>
#include <cmath>
#include <span>

namespace photongate::detect {

// Mean and variance of τ ∈ [0, Δ] with density ∝ exp(−m τ/Δ), in units of Δ.
inline void in_bin_fire_moments(double m, double& mean, double& var) {
    if (m < 1e-4) {
        mean = 0.5 - m / 12.0;
        var = 1.0 / 12.0;
        return;
    }
    const double em1 = std::expm1(m);
    mean = 1.0 / m - 1.0 / em1;
    var = std::max(0.0, 1.0 / (m * m) - (em1 + 1.0) / (em1 * em1));
}

struct FirstFireMoments {
    double p_fire = 0.0;  // probability of a fire in the bins
    double mean_s = 0.0;  // conditional on a fire, after the start of bin 0
    double var_s2 = 0.0;  // its variance (no jitter)
};

inline FirstFireMoments first_fire_moments(std::span<const double> m, double delta_s) {
    double survive = 1.0, pf = 0, e1 = 0, e2 = 0;
    for (size_t k = 0; k < m.size(); ++k) {
        if (!(m[k] > 0)) continue;
        const double q = survive * -std::expm1(-m[k]);
        double mean, var;
        in_bin_fire_moments(m[k], mean, var);
        const double t = (double(k) + mean) * delta_s;
        pf += q, e1 += q * t, e2 += q * (t * t + var * delta_s * delta_s);
        survive *= std::exp(-m[k]);
    }
    FirstFireMoments r;
    r.p_fire = pf;
    if (pf > 0) r.mean_s = e1 / pf, r.var_s2 = std::max(0.0, e2 / pf - r.mean_s * r.mean_s);
    return r;
}

}  // namespace photongate::detect
