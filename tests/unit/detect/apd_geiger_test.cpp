// Geiger-mode APD model against its closed forms (DESIGN §8 item 7). Each test draws many
// independent pulses (the pulse index keys the detector's RNG) and compares counts with
// k = 5 standard errors (binomial or Poisson) or a chi-square at p = 1e-4.
#include "detect/apd_geiger.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <vector>

namespace photongate::detect {
namespace {

constexpr double kSigmas = 5.0;

struct OnePixel {
    std::vector<float> signal;  // span starting at first_bin
    uint32_t first_bin = 0;
    double background_hz = 0.0;
    uint32_t n_bins = 200;
    double bin_s = 1e-9;
    double gate_start_s = 5e-6;

    PixelInput input(uint32_t pulse) const {
        PixelInput in;
        in.pulse = pulse;
        in.gate_start_s = gate_start_s;
        in.bin_s = bin_s;
        in.n_bins = n_bins;
        in.first_bin = first_bin;
        in.signal_photons = signal;
        in.background_hz = background_hz;
        return in;
    }
    // Pulse `pulse` of this pixel through `apd`: `out` holds its detections.
    void detect(const GeigerApd& apd, uint32_t pulse, std::vector<Detection>& out,
                GeigerStats& st) const {
        out.clear();
        const PixelInput in = input(pulse);
        apd.detect_pulse(std::span<const PixelInput>(&in, 1), out, st);
    }
};

GeigerConfig quiet_config() {
    GeigerConfig c;
    c.pde = 0.4;
    c.dark_count_rate_hz = 0.0;
    c.dead_time_s = 1.0;  // longer than the gate: one fire per pulse
    c.jitter_s = 0.0;
    return c;
}

// Chi-square critical value at p = 1e-4 (Wilson–Hilferty).
double chi2_critical(int dof) {
    const double z = 3.719;  // one-sided normal quantile for 1e-4
    const double a = 2.0 / (9.0 * dof);
    return dof * std::pow(1 - a + z * std::sqrt(a), 3);
}

TEST(GeigerApd, FirstFireHistogramMatchesPoissonFirstArrival) {
    OnePixel px;
    px.first_bin = 60;
    for (int k = 0; k < 40; ++k)
        px.signal.push_back(float(0.08 * std::exp(-0.5 * std::pow((k - 20) / 5.0, 2))));
    px.background_hz = 2e6;  // 0.002 photons per 1 ns bin
    GeigerConfig c = quiet_config();
    c.dark_count_rate_hz = 5e5;
    const GeigerApd apd(c, 1, 1);
    // Closed form: m_k = η·(s_k + bΔ) + dΔ, P(first fire in k) = exp(−Σ_{j<k} m_j)(1 − exp(−m_k)).
    std::vector<double> m(px.n_bins), p(px.n_bins + 1);
    for (uint32_t k = 0; k < px.n_bins; ++k) {
        const double s = (k >= px.first_bin && k < px.first_bin + px.signal.size())
                             ? px.signal[k - px.first_bin]
                             : 0.0;
        m[k] = c.pde * (s + px.background_hz * px.bin_s) + c.dark_count_rate_hz * px.bin_s;
    }
    double cum = 0;
    for (uint32_t k = 0; k < px.n_bins; ++k)
        p[k] = std::exp(-cum) * (1 - std::exp(-m[k])), cum += m[k];
    p[px.n_bins] = std::exp(-cum);  // no fire
    const int trials = 40000;
    std::vector<double> counts(px.n_bins + 1, 0.0);
    std::vector<Detection> out;
    GeigerStats st;
    for (int t = 0; t < trials; ++t) {
        px.detect(apd, uint32_t(t), out, st);
        ASSERT_LE(out.size(), 1u);
        if (out.empty())
            ++counts[px.n_bins];
        else
            ++counts[size_t((out[0].time_s - px.gate_start_s) / px.bin_s)];
    }
    // Pool bins with fewer than 10 expected counts.
    double chi2 = 0, e_acc = 0, o_acc = 0;
    int dof = -1;
    for (size_t k = 0; k < counts.size(); ++k) {
        e_acc += p[k] * trials, o_acc += counts[k];
        if (e_acc >= 10)
            chi2 += (o_acc - e_acc) * (o_acc - e_acc) / e_acc, e_acc = o_acc = 0, ++dof;
    }
    EXPECT_GT(dof, 40);
    EXPECT_LT(chi2, chi2_critical(dof)) << "dof " << dof;
}

TEST(GeigerApd, SignalDetectionProbabilityMatchesFouche) {
    // Fouche (2003): P_d = exp(−K_n)·(1 − exp(−K_s)) for noise K_n ahead of a signal of K_s
    // primary events; with noise in the signal bin too, the signal-labelled share is m_s/m_k.
    for (double ks : {0.2, 1.0, 3.0}) {
        OnePixel px;
        px.first_bin = 150;
        px.signal = {float(ks / 0.4)};
        px.background_hz = 5e6;
        const GeigerConfig c = quiet_config();
        const GeigerApd apd(c, 1, 1);
        const double noise_bin = c.pde * px.background_hz * px.bin_s;
        const double kn = noise_bin * px.first_bin;
        const double m = ks + noise_bin;
        const double expect = std::exp(-kn) * (1 - std::exp(-m)) * ks / m;
        const int trials = 20000;
        int hits = 0;
        std::vector<Detection> out;
        GeigerStats st;
        for (int t = 0; t < trials; ++t) {
            px.detect(apd, uint32_t(t), out, st);
            hits += !out.empty() && out[0].label == Label::kSignal;
        }
        const double se = std::sqrt(expect * (1 - expect) / trials);
        EXPECT_NEAR(double(hits) / trials, expect, kSigmas * se) << "K_s " << ks;
    }
}

TEST(GeigerApd, DarkCountRateIsRecoveredWithoutDeadTime) {
    OnePixel px;
    px.n_bins = 1000;
    GeigerConfig c = quiet_config();
    c.dark_count_rate_hz = 3e6;
    c.dead_time_s = 0.0;
    const GeigerApd apd(c, 1, 1);
    const int trials = 4000;
    double n = 0;
    std::vector<Detection> out;
    GeigerStats st;
    for (int t = 0; t < trials; ++t) {
        px.detect(apd, uint32_t(t), out, st);
        n += out.size();
        for (const auto& d : out) EXPECT_EQ(d.label, Label::kDark);
    }
    const double expect = c.dark_count_rate_hz * px.n_bins * px.bin_s * trials;  // Poisson
    EXPECT_NEAR(n, expect, kSigmas * std::sqrt(expect));
    EXPECT_EQ(st.by_label[int(Label::kDark)], uint64_t(n));
}

// Expected fires in [0, T] of a non-paralyzable counter starting armed: S_n = first arrival +
// (n − 1)(τ + Exp) so P(S_n ≤ T) = P(Gamma(n, λ) ≤ T − (n − 1)τ).
double nonparalyzable_expected_count(double rate, double tau, double T) {
    double e = 0;
    for (int n = 1;; ++n) {
        const double x = T - (n - 1) * tau;
        if (x <= 0) break;
        // P(Gamma(n, λ) ≤ x) = 1 − Σ_{i<n} Poisson(i; λx)
        double term = std::exp(-rate * x), sum = 0;
        for (int i = 0; i < n; ++i) sum += term, term *= rate * x / (i + 1);
        e += 1 - sum;
        if (1 - sum < 1e-15) break;
    }
    return e;
}

TEST(GeigerApd, DeadTimeCountRateMatchesNonParalyzableModel) {
    OnePixel px;
    px.n_bins = 2000;  // 2 µs gate
    GeigerConfig c = quiet_config();
    c.dark_count_rate_hz = 2e7;
    c.dead_time_s = 50e-9;
    const GeigerApd apd(c, 1, 1);
    const double T = px.n_bins * px.bin_s;
    const double expect_one = nonparalyzable_expected_count(c.dark_count_rate_hz, c.dead_time_s, T);
    // Long-gate limit: T·λ/(1 + λτ).
    EXPECT_NEAR(expect_one, T * c.dark_count_rate_hz / (1 + c.dark_count_rate_hz * c.dead_time_s),
                1.0);
    const int trials = 2000;
    std::vector<double> n;
    std::vector<Detection> out;
    GeigerStats st;
    for (int t = 0; t < trials; ++t) {
        px.detect(apd, uint32_t(t), out, st);
        n.push_back(double(out.size()));
        for (size_t i = 1; i < out.size(); ++i)
            EXPECT_GE(out[i].time_s - out[i - 1].time_s, c.dead_time_s - 1e-15);
    }
    const double mean = std::accumulate(n.begin(), n.end(), 0.0) / trials;
    double var = 0;
    for (double x : n) var += (x - mean) * (x - mean);
    var /= trials - 1;
    EXPECT_NEAR(mean, expect_one, kSigmas * std::sqrt(var / trials));
}

TEST(GeigerApd, CrosstalkFractionIsRecovered) {
    const uint32_t rows = 8, cols = 8;
    GeigerConfig c = quiet_config();
    c.dark_count_rate_hz = 5e5;  // 0.1 primaries per pixel per 200 ns gate
    c.crosstalk_probability = 0.005;
    const GeigerApd apd(c, rows, cols);
    std::vector<PixelInput> pixels(rows * cols);
    std::vector<Detection> out;
    GeigerStats st;
    const int trials = 3000;
    for (int t = 0; t < trials; ++t) {
        for (uint32_t p = 0; p < rows * cols; ++p) {
            pixels[p] = OnePixel{}.input(uint32_t(t));
            pixels[p].row = p / cols, pixels[p].col = p % cols;
        }
        apd.detect_pulse(pixels, out, st);
    }
    // Each fire triggers each armed 4-neighbour with probability p; a crosstalk fire's own
    // neighbours exclude its (dead) parent: expected crosstalk per primary n̄·p/(1 − 3p), n̄ the
    // mean neighbour count (3.5 on 8×8). Dead neighbours (fired earlier) are rare at 0.1 per pulse.
    const double nbar = (4.0 * rows * cols - 2.0 * rows - 2.0 * cols) / (rows * cols);
    const double p = c.crosstalk_probability;
    const double primaries = double(st.by_label[int(Label::kDark)]);
    const double xt = double(st.by_label[int(Label::kCrosstalk)]);
    // Correction for neighbours already dead: each has fired before with probability ≈ q/2,
    // q = d·T the primary probability per pulse.
    const double q = 1 - std::exp(-c.dark_count_rate_hz * 200e-9);
    const double expect = primaries * nbar * p / (1 - 3 * p) * (1 - q / 2);
    EXPECT_NEAR(xt, expect, kSigmas * std::sqrt(expect)) << "primaries " << primaries;
    EXPECT_GT(xt, 100);
}

TEST(GeigerApd, AfterpulsesFollowTheirParentAfterReArming) {
    OnePixel px;
    px.n_bins = 20000;  // 20 µs
    GeigerConfig c = quiet_config();
    c.dark_count_rate_hz = 2e4;  // 0.4 per gate
    c.dead_time_s = 100e-9;
    c.afterpulse_probability = 0.5;
    c.afterpulse_delay_s = 200e-9;
    const GeigerApd apd(c, 1, 1);
    std::vector<Detection> out;
    GeigerStats st;
    std::vector<double> delay;
    for (int t = 0; t < 4000; ++t) {
        px.detect(apd, uint32_t(t), out, st);
        // Parents late in the gate would lose their long-delay afterpulses past its end: keep
        // those with 10 mean delays to spare (truncation e^-10).
        const double t_end = px.gate_start_s + px.n_bins * px.bin_s;
        for (size_t i = 1; i < out.size(); ++i)
            if (out[i].label == Label::kAfterpulse &&
                out[i - 1].time_s < t_end - c.dead_time_s - 10 * c.afterpulse_delay_s)
                delay.push_back(out[i].time_s - out[i - 1].time_s - c.dead_time_s);
    }
    ASSERT_GT(delay.size(), 800u);
    const double mean = std::accumulate(delay.begin(), delay.end(), 0.0) / delay.size();
    // Exponential delay: SE = mean/√n. A dark fire can come first and cut a long afterpulse
    // delay short; at 2e4/s over 200 ns that is a 0.4 % effect, far inside 5 SE (~6 %).
    EXPECT_NEAR(mean, c.afterpulse_delay_s,
                kSigmas * c.afterpulse_delay_s / std::sqrt(double(delay.size())));
    for (double d : delay) EXPECT_GE(d, -1e-15);
}

TEST(GeigerApd, FractionalInputsAreNeitherTruncatedNorOverflowing) {
    OnePixel px;
    px.first_bin = 100;
    px.signal = {1e6f};
    GeigerConfig c = quiet_config();
    const GeigerApd apd(c, 1, 1);
    std::vector<Detection> out;
    GeigerStats st;
    for (int t = 0; t < 200; ++t) {
        px.detect(apd, uint32_t(t), out, st);
        ASSERT_EQ(out.size(), 1u);
        const double k = (out[0].time_s - px.gate_start_s) / px.bin_s;
        // 4e5 expected events in the bin: the first comes within its first 1e-4 of a bin.
        EXPECT_GE(k, 100.0);
        EXPECT_LT(k, 100.001);
    }
    // 1e-6 photons: kept exactly in the expected-value pass-through.
    c.expected_value = true;
    px.signal = {1e-6f};
    const GeigerApd ev(c, 1, 1);
    px.detect(ev, 0, out, st);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_NEAR(out[0].amplitude, c.pde * 1e-6, 1e-12);
}

TEST(GeigerApd, SameSeedSameDetections) {
    OnePixel px;
    px.first_bin = 10;
    px.signal = {0.5f, 1.0f, 0.5f};
    px.background_hz = 1e7;
    GeigerConfig c = quiet_config();
    c.dead_time_s = 5e-9;
    c.jitter_s = 1e-10;
    const GeigerApd apd(c, 1, 1);
    std::vector<Detection> a, b, d;
    GeigerStats st;
    const PixelInput in = px.input(7), other = px.input(8);
    apd.detect_pulse(std::span<const PixelInput>(&in, 1), a, st);
    apd.detect_pulse(std::span<const PixelInput>(&in, 1), b, st);
    apd.detect_pulse(std::span<const PixelInput>(&other, 1), d, st);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].time_s, b[i].time_s);
    bool differs = a.size() != d.size();
    for (size_t i = 0; !differs && i < a.size(); ++i) differs = a[i].time_s != d[i].time_s;
    EXPECT_TRUE(differs);
    for (size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].return_number, i + 1);
        EXPECT_EQ(a[i].return_count, a.size());
    }
}

}  // namespace
}  // namespace photongate::detect
