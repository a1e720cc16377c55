// The first-photon model (products/first_photon.h) against closed forms and against the Geiger
// detector's own Monte Carlo.
#include "products/first_photon.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "detect/apd_geiger.h"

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

TEST(FirstFireModel, TopHatPulseMatchesTheClosedForm) {
    // First event of a Poisson process of mean μ spread uniformly over L, given one occurs:
    // E[t] = L (1/μ − 1/(e^μ − 1)) from the start, against the centroid L/2; its variance
    // L² (1/μ² − e^μ/(e^μ − 1)²). A rate constant inside bins is exact for a top-hat but for the
    // two edge bins, which hold at most Δ of the pulse: the error is below μΔ·L.
    const double L = 4e-9, bin = 1e-12;
    const FirstFireModel model(detect::EmittedPulse(top_hat(L)), bin, 0.0);
    for (double mu : {0.01, 0.5, 2.0, 10.0, 74.0}) {
        const double em1 = std::expm1(mu);
        const double bias = L * (1 / mu - 1 / em1) - L / 2;
        const double sigma = L * std::sqrt(1 / (mu * mu) - (em1 + 1) / (em1 * em1));
        const double tol = 2 * mu * bin + 1e-4 * L;  // + the μ grid's interpolation (0.025 decades)
        EXPECT_NEAR(model.bias_s(mu), bias, tol + 2e-3 * std::abs(bias)) << mu;
        EXPECT_NEAR(model.sigma_s(mu), sigma, tol + 2e-3 * sigma) << mu;
    }
}

TEST(FirstFireModel, SpreadInvertsToTheSignalStrength) {
    sim::CubeHeader h;
    h.pulse_sigma_s = 0.64e-9;
    const FirstFireModel model(detect::EmittedPulse(h), 0.5e-9, 0.35e-9);
    for (double mu : {3.0, 20.0, 74.0, 500.0}) EXPECT_NEAR(model.mu_from_sigma(model.sigma_s(mu)) / mu, 1.0, 1e-3) << mu;
    EXPECT_LT(model.bias_s(100.0), model.bias_s(10.0));
    EXPECT_NEAR(model.bias_s(1e-4), 0.0, 1e-13);
}

// The model against the detector: fires of GeigerApd on the same binned pulse, at random
// arrival phases, have the model's mean and spread within 4 standard errors.
TEST(FirstFireModel, MatchesTheGeigerDetectorsFires) {
    sim::CubeHeader h;
    h.pulse_sigma_s = 0.64e-9;
    const double bin = 0.5e-9, jitter = 0.35e-9;
    const detect::EmittedPulse pulse(h);
    const FirstFireModel model(pulse, bin, jitter);
    detect::GeigerConfig g;
    g.pde = 1.0;
    g.dark_count_rate_hz = 0.0;
    g.dead_time_s = 1e-3;
    g.jitter_s = jitter;
    g.seed = 4;
    const detect::GeigerApd apd(g, 1, 1);
    const uint32_t n_bins = 64;
    std::vector<float> bins(n_bins);
    for (double mu : {0.5, 5.0, 74.0}) {
        const int n = 20000;
        double s1 = 0, s2 = 0;
        int fires = 0;
        for (int i = 0; i < n; ++i) {
            const double tau = 10e-9 + bin * ((i % 97) + 0.5) / 97;  // phases spread over a bin
            for (uint32_t k = 0; k < n_bins; ++k)
                bins[k] = float(mu * (pulse.cdf(k * bin + bin - tau) - pulse.cdf(k * bin - tau)));
            detect::PixelInput in;
            in.pulse = uint32_t(i), in.bin_s = bin, in.n_bins = n_bins, in.signal_photons = bins;
            std::vector<detect::Detection> out;
            detect::GeigerStats st;
            apd.detect_pulse(std::span<const detect::PixelInput>(&in, 1), out, st);
            if (out.empty()) continue;
            const double e = out.front().time_s - tau;
            s1 += e, s2 += e * e, ++fires;
        }
        const double mean = s1 / fires, sd = std::sqrt(s2 / fires - mean * mean);
        EXPECT_NEAR(mean, model.bias_s(mu), 4 * sd / std::sqrt(fires)) << mu;
        EXPECT_NEAR(sd, model.sigma_s(mu), 4 * sd / std::sqrt(2.0 * fires)) << mu;
    }
}

}  // namespace
}  // namespace photongate::products
