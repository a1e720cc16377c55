// The first-photon model (products/first_photon.h) against closed forms and against the Geiger
// detector's own Monte Carlo.
#include "products/first_photon.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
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
    h.pulse_shape = "gaussian", h.pulse_sigma_s = 0.64e-9;
    const FirstFireModel model(detect::EmittedPulse(h), 0.5e-9, 0.35e-9);
    for (double mu : {3.0, 20.0, 74.0, 500.0})
        EXPECT_NEAR(model.mu_from_sigma(model.sigma_s(mu)) / mu, 1.0, 1e-3) << mu;
    EXPECT_LT(model.bias_s(100.0), model.bias_s(10.0));
}

// The model against the detector: fires of GeigerApd on the same binned pulse, at random
// arrival phases, have the model's mean and spread within 4 standard errors.
TEST(FirstFireModel, MatchesTheGeigerDetectorsFires) {
    sim::CubeHeader h;
    h.pulse_shape = "gaussian", h.pulse_sigma_s = 0.64e-9;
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
        double s1 = 0, s2 = 0, s3 = 0, s4 = 0;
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
            s1 += e, s2 += e * e, s3 += e * e * e, s4 += e * e * e * e, ++fires;
        }
        const double mean = s1 / fires, var = s2 / fires - mean * mean, sd = std::sqrt(var);
        // se of the sample σ for a skewed distribution: √((m4 − σ⁴)/(4σ²n)), m4 the 4th central
        // moment.
        const double m4 = s4 / fires - 4 * mean * s3 / fires + 6 * mean * mean * s2 / fires -
                          3 * std::pow(mean, 4);
        EXPECT_NEAR(mean, model.bias_s(mu), 4 * sd / std::sqrt(fires)) << mu;
        EXPECT_NEAR(sd, model.sigma_s(mu),
                    4 * std::sqrt(std::max(0.0, m4 - var * var) / (4 * var * fires)))
            << mu;
    }
}

// first_photon_correction on a detections file made by the Geiger detector itself: a 5 × 5
// array over a flat target at a fixed range, μ from 0.3 (counting: no pulse-window saturates)
// to 150 (every pulse fires: the spread estimate), 2048 pulses. Each pixel's corrected fires
// must be unbiased within 4 standard errors of their mean plus the bias change over μ's own
// ±2σ uncertainty (the binomial error of n/N, or the spread's σ/√(2n)).
TEST(FirstPhotonCorrection, RemovesTheBiasOfCountedAndOfSaturatedPixels) {
    const uint32_t rows = 5, cols = 5, n_pulses = 2048, n_bins = 200;
    const double bin = 0.5e-9, jitter = 0.35e-9, gate_start = 3.3e-6,
                 tau = 3.34e-6;  // τ after emission
    sim::CubeHeader h;
    h.rows = rows, h.cols = cols, h.n_bins = n_bins, h.gate_start_s = gate_start,
    h.gate_delta_s = bin;
    h.gate_stop_s = gate_start + n_bins * bin;
    h.pulse_shape = "gaussian", h.pulse_sigma_s = 0.64e-9,
    h.pulse_fwhm_s = 0.64e-9 * 2.3548200450309493;
    h.origin_lat_deg = 43, h.origin_lon_deg = -81;
    const detect::EmittedPulse pulse(h);
    detect::GeigerConfig g;
    g.pde = 1.0, g.dark_count_rate_hz = 0, g.dead_time_s = 1e-3, g.jitter_s = jitter, g.seed = 11;
    const detect::GeigerApd apd(g, rows, cols);
    std::vector<double> mu_true(rows * cols);
    for (uint32_t i = 0; i < rows * cols; ++i)
        mu_true[i] = 0.3 * std::pow(500.0, i / double(rows * cols - 1));
    std::vector<std::vector<float>> signal(rows * cols, std::vector<float>(n_bins));
    const auto path = std::filesystem::temp_directory_path() /
                      ("photongate_fp_" + std::to_string(::getpid()) + ".h5");
    std::vector<detect::Detection> fires;
    {
        detect::DetectionsWriter w(
            path, h, std::vector<glm::dvec3>(rows * cols, glm::dvec3(0, 0, 1)), "geiger", "{}", 11);
        std::vector<detect::PixelInput> px(rows * cols);
        std::vector<float> background(rows * cols, 0.0f);
        for (uint32_t p = 0; p < n_pulses; ++p) {
            for (uint32_t i = 0; i < rows * cols; ++i) {
                for (uint32_t k = 0; k < n_bins; ++k) {
                    const double a = gate_start + k * bin - tau;
                    signal[i][k] = float(mu_true[i] * (pulse.cdf(a + bin) - pulse.cdf(a)));
                }
                px[i] = {};
                px[i].pulse = p, px[i].row = i / cols, px[i].col = i % cols,
                px[i].gate_start_s = gate_start;
                px[i].bin_s = bin, px[i].n_bins = n_bins, px[i].signal_photons = signal[i];
            }
            fires.clear();
            detect::GeigerStats st;
            apd.detect_pulse(px, fires, st);
            sim::PulseRecord r;
            r.index = p, r.gate_start_s = gate_start;
            w.write_pulse(r, fires, background);
        }
        w.finish();
    }
    const detect::DetectionsReader det(path);
    GeigerNoiseParams rates;
    rates.pde = 1.0, rates.jitter_s = jitter;
    const FirstPhotonResult res = first_photon_correction(det, rates, {}, 64);
    std::filesystem::remove(path);
    const FirstFireModel model(pulse, bin, jitter);
    EXPECT_GT(res.saturated_windows, 0u);
    EXPECT_GT(res.saturated_from_spread, 0u);
    std::vector<double> s1(rows * cols, 0), s2(rows * cols, 0), n(rows * cols, 0);
    for (size_t j = 0; j < det.detections().size(); ++j) {
        const auto& d = det.detections()[j];
        const uint32_t i = d.row * cols + d.col;
        const double e = d.time_s - tau - res.correction_s[j];
        s1[i] += e, s2[i] += e * e, n[i] += 1;
    }
    for (uint32_t i = 0; i < rows * cols; ++i) {
        const double mean = s1[i] / n[i], sd = std::sqrt(s2[i] / n[i] - mean * mean);
        const double mu = mu_true[i], P = -std::expm1(-mu);
        double lo, hi;
        if (P < 1 - 1.0 / 64) {  // counted: binomial error of the fire fraction over the file
            const double sigma_mu = std::sqrt(P / (n_pulses * (1 - P)));
            lo = std::max(1e-6, mu - 2 * sigma_mu), hi = mu + 2 * sigma_mu;
        } else {  // saturated windows: the spread's σ from about n pulses, σ/√(2n)
            const double rel = 2 / std::sqrt(2.0 * n[i]);
            lo = model.mu_from_sigma(model.sigma_s(mu) * (1 + rel)),
            hi = model.mu_from_sigma(model.sigma_s(mu) * (1 - rel));
        }
        const double tol = 4 * sd / std::sqrt(n[i]) + std::abs(model.bias_s(lo) - model.bias_s(hi));
        EXPECT_NEAR(mean, 0.0, tol) << "pixel " << i << ", mu " << mu << ", bias removed "
                                    << model.bias_s(mu) * 1e9 << " ns";
    }
}

}  // namespace
}  // namespace photongate::products
