// The first-photon bias b(μ) (products/first_photon.h) against closed forms.
#include "products/first_photon.h"

#include <gtest/gtest.h>

#include <cmath>

namespace photongate::products {
namespace {

// A top-hat pulse of length L as the cube tabulates it: F(t) = t/L on [−L/2, L/2].
sim::CubeHeader top_hat(double length_s) {
    sim::CubeHeader h;
    for (int i = 0; i <= 100; ++i) {
        h.pulse_cdf_t_s.push_back(length_s * (i / 100.0 - 0.5));
        h.pulse_cdf.push_back(i / 100.0);
    }
    return h;
}

TEST(FirstPhotonBias, TopHatPulseMatchesTheClosedForm) {
    // First event of a Poisson process of mean μ spread uniformly over L, given one occurs:
    // E[t] = L (1/μ − 1/(e^μ − 1)) from the start, against the centroid L/2. The integral is
    // taken over 1024 segments at their centres: its error is below (L/1024)² μ/12 relative.
    const double L = 4e-9;
    const detect::EmittedPulse pulse(top_hat(L));
    for (double mu : {0.01, 0.5, 2.0, 10.0, 74.0}) {
        const double expected = L * (1 / mu - 1 / std::expm1(mu)) - L / 2;
        EXPECT_NEAR(first_photon_bias_s(pulse, mu), expected, L * (1.0 / 1024) * (1.0 / 1024) * mu + 1e-6 * L) << mu;
    }
}

TEST(FirstPhotonBias, GaussianPulseBiasGrowsWithTheSignalAndVanishesAtLowFlux) {
    sim::CubeHeader h;
    h.pulse_sigma_s = 1e-9;
    const detect::EmittedPulse pulse(h);  // no table: the header's Gaussian
    EXPECT_NEAR(first_photon_bias_s(pulse, 1e-4), 0.0, 1e-13);
    // Against the defining integral ∫ t μ φ(t) e^{−μΦ(t)} dt / (1 − e^{−μ}) by the trapezoid rule
    // on 200 000 steps over ±8σ (an independent evaluation; its own error is ~1e-9 σ).
    auto reference = [](double mu) {
        const int n = 200000;
        const double a = -8e-9, h = 16e-9 / n;
        double num = 0, den = 0;
        for (int i = 0; i <= n; ++i) {
            const double t = a + i * h, x = t / 1e-9;
            const double f = mu * std::exp(-0.5 * x * x) / (std::sqrt(2 * M_PI) * 1e-9) *
                             std::exp(-mu * 0.5 * std::erfc(-x / std::sqrt(2.0)));
            const double w = (i == 0 || i == n) ? 0.5 : 1.0;
            num += w * f * t * h, den += w * f * h;
        }
        return num / den;
    };
    for (double mu : {0.3, 3.0, 30.0, 100.0}) {
        // 1024 segments over the fallback's ±7.5σ: midpoint error ≤ (15σ/1024)² |b''| ~ 2e-4 σ.
        EXPECT_NEAR(first_photon_bias_s(pulse, mu), reference(mu), 2e-4 * 1e-9) << mu;
    }
    EXPECT_LT(first_photon_bias_s(pulse, 10.0), first_photon_bias_s(pulse, 1.0));
}

}  // namespace
}  // namespace photongate::products
