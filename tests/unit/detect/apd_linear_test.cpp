#include "detect/apd_linear.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <span>
#include <string>
#include <vector>

#include "tests/support/test_support.h"

namespace photongate::detect {
namespace {

constexpr double kNs = 1e-9;

double std_normal_cdf(double x) {
    return 0.5 * std::erfc(-x / std::sqrt(2.0));
}

// Base detector for the tests: no ADC, 0.5 ns samples, 1 ns FWHM.
LinearConfig base_config() {
    LinearConfig c;
    c.quantum_efficiency = 0.8;
    c.dark_count_rate_hz = 0.0;
    c.gain = 50;
    c.excess_noise_k = 0.02;
    c.impulse_response_fwhm_s = 1 * kNs;
    c.thermal_noise_electrons = 150;
    c.sample_period_s = 0.5 * kNs;
    c.adc_bits = 0;
    c.threshold_sigma = 5;
    c.discriminator = Discriminator::kConstantFraction;
    c.max_returns = 4;
    c.seed = 20240611;
    return c;
}

// One pixel: a gate of n_bins bins of bin_s starting at 100 ns, signal photons per bin; the
// span passed as PixelInput::signal_photons is [span_begin, span_end) (the whole gate unless set).
struct Pixel {
    std::vector<float> signal;
    double bin_s = 0.5 * kNs;
    double background_hz = 0.0;
    uint32_t row = 3, col = 5;
    uint32_t span_begin = 0, span_end = 0;

    Pixel(uint32_t n_bins, double bin) : signal(n_bins, 0.0f), bin_s(bin), span_end(n_bins) {}
    PixelInput input(uint32_t pulse) const {
        PixelInput in;
        in.pulse = pulse;
        in.row = row;
        in.col = col;
        in.gate_start_s = 100 * kNs;
        in.bin_s = bin_s;
        in.n_bins = uint32_t(signal.size());
        in.first_bin = span_begin;
        in.signal_photons =
            std::span<const float>(signal).subspan(span_begin, span_end - span_begin);
        in.background_hz = background_hz;
        return in;
    }
    double bin_centre_s(uint32_t k) const { return 100 * kNs + (k + 0.5) * bin_s; }
};

using test::Moments;

double total_charge(const std::vector<float>& w, double baseline_e) {
    double s = 0;
    for (float x : w) s += double(x) - baseline_e;
    return s;
}

TEST(LinearApd, ChargeMeanVarianceAndSnrMatchShotExcessAndThermalNoise) {
    struct Setting {
        double gain, k, thermal_e;
    };
    const Setting settings[] = {{50, 0.02, 150}, {10, 0.3, 40}};
    const double n_signal = 200;  // photons in one bin
    const int trials = 20000;
    for (const Setting& s : settings) {
        LinearConfig c = base_config();
        c.gain = s.gain;
        c.excess_noise_k = s.k;
        c.thermal_noise_electrons = s.thermal_e;
        const LinearApd apd(c);
        Pixel px(40, 0.5 * kNs);
        px.signal[20] = float(n_signal);
        const double f = c.excess_noise_factor();
        const double n_samples = apd.samples(px.input(0));
        ASSERT_EQ(n_samples, 40);
        const double mean_expected = c.gain * c.quantum_efficiency * n_signal;
        const double var_expected = c.gain * c.gain * f * c.quantum_efficiency * n_signal +
                                    n_samples * s.thermal_e * s.thermal_e;
        Moments m;
        LinearStats stats;
        LinearScratch scratch;
        std::vector<Detection> out;
        std::vector<float> wave;
        for (int i = 0; i < trials; ++i) {
            out.clear();
            apd.detect(px.input(uint32_t(i)), out, stats, &wave, scratch);
            m.add(total_charge(wave, 0.0));
        }
        // 5 SE: SE(mean) = σ/√N; SE(s²) ≈ σ²·√(2/(N−1)), exact for Gaussian data — the total is
        // thermal (Gaussian) plus a compound Poisson of λ = 160 electrons, whose excess kurtosis
        // (≈ E[Q₁⁴]/(λ E[Q₁²]²) < 0.1) changes the SE by a few per cent at most.
        EXPECT_NEAR(m.mean, mean_expected, 5 * std::sqrt(var_expected / trials));
        EXPECT_NEAR(m.var(), var_expected, 5 * var_expected * std::sqrt(2.0 / (trials - 1)));
        // SNR = μ/σ; delta method for Gaussian data: var(SNR^) ≈ (1 + SNR²/2)/N.
        const double snr = m.mean / std::sqrt(m.var());
        const double snr_expected = mean_expected / std::sqrt(var_expected);
        EXPECT_NEAR(snr, snr_expected,
                    5 * std::sqrt((1 + snr_expected * snr_expected / 2) / trials));
        std::printf(
            "M=%g k=%g F=%.4f: mean %.1f (%.1f), var %.4g (%.4g), SNR %.3f (analytic %.3f)\n",
            c.gain, c.excess_noise_k, f, m.mean, mean_expected, m.var(), var_expected, snr,
            snr_expected);
        EXPECT_EQ(stats.waveforms, uint64_t(trials));
    }
}

TEST(LinearApd, FalseAlarmsMatchUpcrossingsOfGaussianNoise) {
    // η·s = b = d = 0 and no impulse response: samples are iid N(0, σ_th²). A run above T·σ starts
    // at sample 0 (probability q = 1 − Φ(T)) or at an upcrossing (probability (1 − q)·q each).
    const uint32_t n = 2000;
    struct Case {
        double t_sigma;
        int waveforms;
    };
    const Case cases[] = {{2, 1000}, {3, 2000}, {4, 10000}};
    for (const Case& cs : cases) {
        LinearConfig c = base_config();
        c.impulse_response_fwhm_s = 0;
        c.thermal_noise_electrons = 100;
        c.threshold_sigma = cs.t_sigma;
        c.max_returns = 255;
        const LinearApd apd(c);
        ASSERT_DOUBLE_EQ(apd.noise_sigma_electrons(0), 100);
        Pixel px(n, 0.5 * kNs);
        LinearStats stats;
        LinearScratch scratch;
        std::vector<Detection> out;
        for (int i = 0; i < cs.waveforms; ++i)
            apd.detect(px.input(uint32_t(i)), out, stats, nullptr, scratch);
        const double q = 1 - std_normal_cdf(cs.t_sigma);
        const double per_waveform = q + (n - 1) * (1 - q) * q;
        const double expected = per_waveform * cs.waveforms;
        // 5 SE with the Poisson SE √expected: upcrossings at neighbouring samples exclude each
        // other, so the true variance is a little below the Poisson one (conservative).
        EXPECT_NEAR(double(out.size()), expected, 5 * std::sqrt(expected)) << "T = " << cs.t_sigma;
        EXPECT_EQ(stats.returns, out.size());
        std::printf("T=%g sigma: %.5g returns/waveform (formula %.5g), %zu returns\n", cs.t_sigma,
                    double(out.size()) / cs.waveforms, per_waveform, out.size());
    }
}

TEST(LinearApd, BackgroundChargeMatchesCompoundPoisson) {
    // Background only, no impulse response or amplifier noise: the total charge of a gate of
    // n_bins bins is compound Poisson with λ = n_bins·ηbΔ, mean λM, variance λM²F, P(0) = e^−λ.
    // Sparse (0.004 electrons per bin: the skip-to-next-electron path) and dense (2 per bin), with
    // an empty signal span in the middle so the background restarts after it.
    struct Case {
        double lambda_bin;
        int trials;
    };
    const Case cases[] = {{0.004, 20000}, {2.0, 2000}};
    for (const auto [lambda_bin, trials] : cases) {
        LinearConfig c = base_config();
        c.impulse_response_fwhm_s = 0;
        c.thermal_noise_electrons = 0;
        const LinearApd apd(c);
        Pixel px(500, 0.5 * kNs);
        px.span_begin = 200;
        px.span_end = 210;
        px.background_hz = lambda_bin / (c.quantum_efficiency * px.bin_s);
        const double lambda = lambda_bin * 500;
        const double mean_expected = lambda * c.gain;
        const double var_expected = lambda * c.gain * c.gain * c.excess_noise_factor();
        std::vector<double> q(trials);
        int empty = 0;
        LinearStats stats;
        LinearScratch scratch;
        std::vector<Detection> out;
        for (int i = 0; i < trials; ++i) {
            out.clear();
            apd.detect(px.input(uint32_t(i)), out, stats, nullptr, scratch);
            q[i] =
                std::accumulate(scratch.wave_electrons.begin(), scratch.wave_electrons.end(), 0.0);
            empty += q[i] == 0.0;
        }
        Moments m;
        for (double x : q) m.add(x);
        double m4 = 0;
        for (double x : q) m4 += std::pow(x - m.mean, 4) / trials;
        // 5 SE; SE(s²) ≈ √((m₄ − s⁴)/N) from the measured fourth moment (the sparse case is far
        // from Gaussian).
        EXPECT_NEAR(m.mean, mean_expected, 5 * std::sqrt(var_expected / trials)) << lambda_bin;
        EXPECT_NEAR(m.var(), var_expected, 5 * std::sqrt((m4 - m.var() * m.var()) / trials))
            << lambda_bin;
        const double p0 = std::exp(-lambda);
        EXPECT_NEAR(double(empty) / trials, p0, 5 * std::sqrt(p0 * (1 - p0) / trials) + 1e-12)
            << lambda_bin;
        std::printf("background %.3g e/bin: mean %.5g (%.5g), var %.5g (%.5g), P(0) %.4f (%.4f)\n",
                    lambda_bin, m.mean, mean_expected, m.var(), var_expected,
                    double(empty) / trials, p0);
    }
}

TEST(LinearApd, SpanBinsOfSmallAndLargeMeanAreEachPoissonOccupied) {
    // A span mixing bins below the 0.5-electron mean (walked from electron to electron) with
    // bins drawn one by one, plus background around it: without impulse response or amplifier
    // noise and with one sample per bin, sample k holds charge iff bin k has ≥ 1 electron, which
    // happens with probability 1 − e^−λ_k, independently of the other bins; the total charge is
    // compound Poisson (mean ΛM, variance ΛM²F). Binomial and moment 5 SE.
    LinearConfig c = base_config();
    c.impulse_response_fwhm_s = 0;
    c.thermal_noise_electrons = 0;
    const LinearApd apd(c);
    Pixel px(64, 0.5 * kNs);
    px.background_hz = 0.01 / (c.quantum_efficiency * px.bin_s);  // 0.01 electrons per bin
    px.span_begin = 8;
    px.span_end = 40;
    const double photons[] = {0.001, 0.05, 0.3, 0.6, 0.61, 20.0, 0.2, 0.0, 0.1, 3.0, 0.45, 0.7};
    for (uint32_t k = px.span_begin; k < px.span_end; ++k)
        px.signal[k] = float(photons[(k - px.span_begin) % std::size(photons)]);
    std::vector<double> lambda(64);
    double total_lambda = 0;
    for (uint32_t k = 0; k < 64; ++k) {
        lambda[k] = 0.01 + c.quantum_efficiency * double(px.signal[k]);
        total_lambda += lambda[k];
    }
    const int trials = 20000;
    std::vector<int> occupied(64, 0);
    Moments m;
    LinearStats stats;
    LinearScratch scratch;
    std::vector<Detection> out;
    for (int i = 0; i < trials; ++i) {
        out.clear();
        apd.detect(px.input(uint32_t(i)), out, stats, nullptr, scratch);
        ASSERT_EQ(scratch.wave_electrons.size(), 64u);
        double q = 0;
        for (uint32_t k = 0; k < 64; ++k) {
            occupied[k] += scratch.wave_electrons[k] > 0;
            q += scratch.wave_electrons[k];
        }
        m.add(q);
    }
    // Per bin, and summed over the bins below the switch (a tight check of the walk: its
    // relative SE is 0.4%, where a single small-mean bin's is 30%).
    double small_seen = 0, small_p = 0, small_var = 0;
    for (uint32_t k = 0; k < 64; ++k) {
        const double p = -std::expm1(-lambda[k]);
        EXPECT_NEAR(double(occupied[k]) / trials, p, 5 * std::sqrt(p * (1 - p) / trials) + 1e-12)
            << "bin " << k << " λ " << lambda[k];
        if (lambda[k] < 0.5) small_seen += occupied[k], small_p += p, small_var += p * (1 - p);
    }
    EXPECT_NEAR(small_seen, small_p * trials, 5 * std::sqrt(small_var * trials));
    std::printf("bins below 0.5 e-: %.0f occupied, expected %.1f ± %.1f\n", small_seen,
                small_p * trials, std::sqrt(small_var * trials));
    const double mean = total_lambda * c.gain;
    const double var = total_lambda * c.gain * c.gain * c.excess_noise_factor();
    EXPECT_NEAR(m.mean, mean, 5 * std::sqrt(var / trials));
}

TEST(LinearApd, FractionalMeansAreNeitherTruncatedNorRounded) {
    LinearConfig c = base_config();
    Pixel px(40, 0.5 * kNs);

    {  // 1e6 photons: mean charge within 5 SE over 200 trials, no overflow
        const LinearApd apd(c);
        px.signal[20] = 1e6f;
        const double mean_expected = c.gain * c.quantum_efficiency * 1e6;
        const double var_expected =
            c.gain * c.gain * c.excess_noise_factor() * c.quantum_efficiency * 1e6 +
            40 * c.thermal_noise_electrons * c.thermal_noise_electrons;
        Moments m;
        LinearStats stats;
        std::vector<Detection> out;
        std::vector<float> wave;
        const int trials = 200;
        for (int i = 0; i < trials; ++i) {
            out.clear();
            apd.detect(px.input(uint32_t(i)), out, stats, &wave);
            for (float x : wave) ASSERT_TRUE(std::isfinite(x));
            ASSERT_EQ(out.size(), 1u);
            ASSERT_TRUE(std::isfinite(out[0].amplitude));
            ASSERT_TRUE(std::isfinite(out[0].time_s));
            m.add(total_charge(wave, 0.0));
        }
        EXPECT_NEAR(m.mean, mean_expected, 5 * std::sqrt(var_expected / trials));
    }
    {  // 1e6 photons through a 12-bit ADC: clipped to full scale, on the LSB grid, finite
        LinearConfig q = c;
        q.adc_bits = 12;
        const LinearApd apd(q);
        const double lsb = apd.adc_lsb_electrons();
        EXPECT_DOUBLE_EQ(lsb, q.thermal_noise_electrons / 4);
        const double offset = 4095 * lsb / 16;  // baseline 0 at 1/16 of full scale
        LinearStats stats;
        std::vector<Detection> out;
        std::vector<float> wave;
        apd.detect(px.input(0), out, stats, &wave);
        const double top = *std::max_element(wave.begin(), wave.end());
        EXPECT_NEAR(top, 4095 * lsb - offset, 1e-3);
        for (float x : wave) {
            ASSERT_GE(x, -offset - 1e-3);
            const double code = (x + offset) / lsb;
            ASSERT_NEAR(code, std::round(code), 1e-4);
        }
        ASSERT_EQ(out.size(), 1u);
        EXPECT_TRUE(std::isfinite(out[0].amplitude));
    }
    {  // 1e-6 photons, expected value: the waveform integrates to M·η·1e-6
        LinearConfig e = c;
        e.expected_value = true;
        const LinearApd apd(e);
        px.signal[20] = 1e-6f;
        LinearStats stats;
        std::vector<Detection> out;
        std::vector<float> wave;
        LinearScratch scratch;
        apd.detect(px.input(0), out, stats, &wave, scratch);
        const double integral =
            std::accumulate(scratch.wave_electrons.begin(), scratch.wave_electrons.end(), 0.0);
        const double expected = e.gain * e.quantum_efficiency * double(1e-6f);
        EXPECT_NEAR(integral, expected, 1e-9 * expected);
        EXPECT_TRUE(out.empty());
    }
    {  // η·s = 0.5 electron, no amplifier noise: P(no charge) = e^−0.5 (rounding would give 0 or 1)
        LinearConfig z = c;
        z.thermal_noise_electrons = 0;
        const LinearApd apd(z);
        px.signal[20] = 0.625f;
        const int trials = 20000;
        int empty = 0;
        LinearStats stats;
        std::vector<Detection> out;
        std::vector<float> wave;
        LinearScratch scratch;
        for (int i = 0; i < trials; ++i) {
            apd.detect(px.input(uint32_t(i)), out, stats, &wave, scratch);
            empty += total_charge(wave, 0.0) == 0.0;
        }
        const double p = std::exp(-0.5);
        EXPECT_NEAR(double(empty) / trials, p,
                    5 * std::sqrt(p * (1 - p) / trials));  // 5 SE, binomial
    }
}

TEST(LinearApd, DiscriminatorTimesMatchBinCentreAndLeadingEdgeWalk) {
    // Expected value, 1 ns FWHM (σ_h = 0.425 ns = 0.85 T), bins of T/4 so the return sits at four
    // sub-sample phases. Bounds, from evaluating the sampled pulse (Gaussian ⊗ T-box) over all
    // phases: the peak (log-parabola) vertex is within 0.001 T of the centre (the linear parabola's
    // within 0.058 T; bound 0.1 T), the linearly
    // interpolated half-maximum crossing plus the CFD delay within 0.145 T (bound 0.2 T); the
    // leading edge is σ_h·√(2 ln(A/θ)) early up to the box and interpolation terms (bound 1 T).
    LinearConfig c = base_config();
    c.expected_value = true;
    const double period = c.sample_period_s;
    const double sigma_h = c.impulse_response_fwhm_s / (2 * std::sqrt(2 * std::log(2.0)));
    double worst_peak = 0, worst_cfd = 0, worst_walk = 0;
    for (uint32_t bin = 400; bin < 404; ++bin) {
        Pixel px(800, period / 4);
        px.signal[bin] = 1e4f;
        const double centre = px.bin_centre_s(bin);
        for (Discriminator disc :
             {Discriminator::kPeak, Discriminator::kConstantFraction, Discriminator::kThreshold}) {
            c.discriminator = disc;
            const LinearApd apd(c);
            LinearStats stats;
            std::vector<Detection> out;
            apd.detect(px.input(0), out, stats, nullptr);
            ASSERT_EQ(out.size(), 1u) << discriminator_name(disc);
            const double err = out[0].time_s - centre;
            if (disc == Discriminator::kPeak) {
                EXPECT_LT(std::abs(err), 0.1 * period) << "bin " << bin;
                worst_peak = std::max(worst_peak, std::abs(err));
            } else if (disc == Discriminator::kConstantFraction) {
                EXPECT_LT(std::abs(err), 0.2 * period) << "bin " << bin;
                worst_cfd = std::max(worst_cfd, std::abs(err));
            } else {
                const double theta = c.threshold_sigma * apd.noise_sigma_electrons(0);
                const double walk = sigma_h * std::sqrt(2 * std::log(out[0].amplitude / theta));
                EXPECT_NEAR(err, -walk, period) << "bin " << bin;
                worst_walk = std::max(worst_walk, std::abs(err + walk));
            }
        }
    }
    std::printf("worst over phases: peak %.3f T, cfd %.3f T, leading edge vs walk %.3f T\n",
                worst_peak / period, worst_cfd / period, worst_walk / period);
}

TEST(LinearApd, GaussianPeakInterpolationRemovesMostOfTheSamplingPhaseError) {
    // Expected value, σ_h = 0.85 T, the return stepped over 16 sub-sample phases. The parabola
    // through the top three samples swings with the phase; the parabola through their logarithms
    // is exact for a Gaussian and leaves only the sample box's small departure from one
    // (deterministic; evaluated worst over the phases: parabolic 0.058 T, log-parabola 0.0003 T).
    LinearConfig c = base_config();
    c.expected_value = true;
    c.discriminator = Discriminator::kPeak;
    const double period = c.sample_period_s;
    double worst[2] = {0, 0};
    for (int gaussian = 0; gaussian < 2; ++gaussian) {
        c.peak_gaussian = gaussian == 1;
        const LinearApd apd(c);
        for (uint32_t bin = 800; bin < 816; ++bin) {
            Pixel px(1600, period / 16);
            px.signal[bin] = 1e4f;
            LinearStats stats;
            std::vector<Detection> out;
            apd.detect(px.input(0), out, stats, nullptr);
            ASSERT_EQ(out.size(), 1u);
            worst[gaussian] =
                std::max(worst[gaussian], std::abs(out[0].time_s - px.bin_centre_s(bin)));
        }
    }
    std::printf("worst over 16 phases: parabolic %.4f T, gaussian %.4f T\n", worst[0] / period,
                worst[1] / period);
    EXPECT_GT(worst[0], 0.03 * period);
    EXPECT_LT(worst[1], 0.002 * period);
}

TEST(LinearApd, SeparatedReturnsAreOrderedNumberedAndCapped) {
    LinearConfig c = base_config();
    Pixel px(100, 0.5 * kNs);
    px.signal[40] = 500;  // 120.25 ns
    px.signal[60] = 500;  // 130.25 ns: 10 FWHM later
    const LinearApd apd(c);
    c.max_returns = 1;
    const LinearApd first_only(c);
    for (uint32_t pulse = 0; pulse < 20; ++pulse) {
        LinearStats stats;
        std::vector<Detection> out;
        apd.detect(px.input(pulse), out, stats, nullptr);
        ASSERT_EQ(out.size(), 2u) << "pulse " << pulse;
        EXPECT_LT(out[0].time_s, out[1].time_s);
        EXPECT_NEAR(out[0].time_s, px.bin_centre_s(40), 0.5 * kNs);
        EXPECT_NEAR(out[1].time_s, px.bin_centre_s(60), 0.5 * kNs);
        EXPECT_EQ(out[0].return_number, 1);
        EXPECT_EQ(out[1].return_number, 2);
        EXPECT_EQ(out[0].return_count, 2);
        EXPECT_EQ(out[1].return_count, 2);
        EXPECT_EQ(out[0].pulse, pulse);
        EXPECT_EQ(out[0].row, px.row);
        EXPECT_EQ(out[0].col, px.col);

        std::vector<Detection> one;
        first_only.detect(px.input(pulse), one, stats, nullptr);
        ASSERT_EQ(one.size(), 1u);
        EXPECT_EQ(one[0].time_s, out[0].time_s);
        EXPECT_EQ(one[0].return_number, 1);
        EXPECT_EQ(one[0].return_count, 1);
    }
}

// A discrete-return receiver's dead zone: returns 10 ns apart (pulses of 1 ns FWHM) are two with an
// 8 ns separation and one with 12 ns (the second is inside the dead zone, and re-arming 2 ns
// after its peak finds no fresh crossing); a third 20 ns after the first is back.
TEST(LinearApd, MinReturnSeparationDropsReturnsInsideTheDeadZone) {
    LinearConfig c = base_config();
    Pixel px(120, 0.5 * kNs);
    px.signal[40] = 500;  // 120.25 ns
    px.signal[60] = 500;  // 130.25 ns
    px.signal[80] = 500;  // 140.25 ns
    c.min_return_separation_s = 8 * kNs;
    const LinearApd short_zone(c);
    c.min_return_separation_s = 12 * kNs;
    const LinearApd long_zone(c);
    for (uint32_t pulse = 0; pulse < 20; ++pulse) {
        LinearStats stats;
        std::vector<Detection> a, b;
        short_zone.detect(px.input(pulse), a, stats, nullptr);
        long_zone.detect(px.input(pulse), b, stats, nullptr);
        ASSERT_EQ(a.size(), 3u) << "pulse " << pulse;
        ASSERT_EQ(b.size(), 2u) << "pulse " << pulse;
        EXPECT_NEAR(b[0].time_s, px.bin_centre_s(40), 0.5 * kNs);
        EXPECT_NEAR(b[1].time_s, px.bin_centre_s(80), 0.5 * kNs);
        EXPECT_EQ(b[1].return_number, 2);
        EXPECT_EQ(b[1].return_count, 2);
        EXPECT_NEAR(a[1].time_s, px.bin_centre_s(60), 0.5 * kNs);
    }
}

// Runs `pulses` pulses of px and returns every detection.
std::vector<Detection> run(const LinearApd& apd, const Pixel& px, int pulses, LinearStats& stats) {
    std::vector<Detection> out;
    for (int i = 0; i < pulses; ++i) apd.detect(px.input(uint32_t(i)), out, stats, nullptr);
    return out;
}

TEST(LinearApd, LabelsNameTheDominantExpectedCharge) {
    {  // a signal return over weak background
        const LinearApd apd(base_config());
        Pixel px(100, 0.5 * kNs);
        px.signal[50] = 500;
        px.span_begin = 48;
        px.span_end = 53;
        px.background_hz = 1e8;
        LinearStats stats;
        const auto det = run(apd, px, 20, stats);
        ASSERT_EQ(det.size(), 20u);
        for (const Detection& d : det) EXPECT_EQ(d.label, Label::kSignal);
        EXPECT_EQ(stats.by_label[int(Label::kSignal)], 20u);
    }
    {  // amplifier noise alone at a 3σ threshold
        LinearConfig c = base_config();
        c.threshold_sigma = 3;
        const LinearApd apd(c);
        Pixel px(2000, 0.5 * kNs);
        LinearStats stats;
        const auto det = run(apd, px, 5, stats);
        ASSERT_GT(det.size(), 0u);
        for (const Detection& d : det) EXPECT_EQ(d.label, Label::kThermal);
        EXPECT_EQ(stats.by_label[int(Label::kThermal)], det.size());
    }
    // Shot noise of 0.8 primary electrons per sample dominates 10 electrons of amplifier noise.
    LinearConfig c = base_config();
    c.thermal_noise_electrons = 10;
    c.threshold_sigma = 3;
    {
        const LinearApd apd(c);
        Pixel px(400, 0.5 * kNs);
        px.background_hz = 2e9;
        LinearStats stats;
        const auto det = run(apd, px, 20, stats);
        ASSERT_GT(det.size(), 0u);
        for (const Detection& d : det) EXPECT_EQ(d.label, Label::kBackground);
    }
    {
        c.dark_count_rate_hz = 1.6e9;
        const LinearApd apd(c);
        Pixel px(400, 0.5 * kNs);
        LinearStats stats;
        const auto det = run(apd, px, 20, stats);
        ASSERT_GT(det.size(), 0u);
        for (const Detection& d : det) EXPECT_EQ(d.label, Label::kDark);
    }
}

TEST(LinearApd, SameInputGivesSameDetectionsAndOtherPulsesOtherNoise) {
    LinearConfig c = base_config();
    c.adc_bits = 12;
    c.threshold_sigma = 3;
    const LinearApd apd(c);
    Pixel px(400, 0.5 * kNs);
    px.signal[100] = 300;
    px.signal[101] = 0.3f;
    px.span_begin = 100;
    px.span_end = 102;
    px.background_hz = 2e8;
    LinearStats stats;
    std::vector<Detection> a, b, other;
    std::vector<float> wa, wb, wo;
    apd.detect(px.input(17), a, stats, &wa);
    LinearScratch scratch;
    apd.detect(px.input(17), b, stats, &wb, scratch);
    ASSERT_GE(a.size(), 1u);
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(wa, wb);
    for (size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].time_s, b[i].time_s);
        EXPECT_EQ(a[i].amplitude, b[i].amplitude);
        EXPECT_EQ(a[i].label, b[i].label);
        EXPECT_EQ(a[i].return_number, b[i].return_number);
        EXPECT_EQ(a[i].return_count, b[i].return_count);
    }
    apd.detect(px.input(18), other, stats, &wo);
    EXPECT_NE(wa, wo);
    px.col = 6;
    apd.detect(px.input(17), other, stats, &wo);
    EXPECT_NE(wa, wo);
}

TEST(LinearApd, SampleCountBaselineAndNoiseFollowTheConfig) {
    LinearConfig c = base_config();
    c.adc_bits = 10;
    c.dark_count_rate_hz = 1e6;
    const LinearApd apd(c);
    Pixel px(1000, 0.5 * kNs);
    EXPECT_EQ(apd.samples(px.input(0)), 1000u);
    px.bin_s = 0.1 * kNs;  // 100 ns / 0.5 ns despite 0.1 not being exact in binary
    EXPECT_EQ(apd.samples(px.input(0)), 200u);
    Pixel odd(3, 1 * kNs);
    c.sample_period_s = 2 * kNs;
    EXPECT_EQ(LinearApd(c).samples(odd.input(0)), 2u);

    const double b = 3e8, lambda = (0.8 * b + 1e6) * 0.5 * kNs;
    EXPECT_DOUBLE_EQ(apd.baseline_electrons(b), 50 * lambda);
    const double lsb = 150.0 / 4;
    const double var =
        150.0 * 150.0 + 50.0 * 50.0 * c.excess_noise_factor() * lambda + lsb * lsb / 12;
    EXPECT_NEAR(apd.noise_sigma_electrons(b), std::sqrt(var), 1e-9 * std::sqrt(var));

    LinearConfig quiet = base_config();
    quiet.adc_bits = 8;
    quiet.thermal_noise_electrons = 0;
    EXPECT_DOUBLE_EQ(LinearApd(quiet).adc_lsb_electrons(), quiet.gain / 16);

    LinearStats s1, s2;
    s1.waveforms = 2;
    s1.by_label[1] = 3;
    s2.waveforms = 5;
    s2.returns = 7;
    s2.by_label[1] = 1;
    s1.merge(s2);
    EXPECT_EQ(s1.waveforms, 7u);
    EXPECT_EQ(s1.returns, 7u);
    EXPECT_EQ(s1.by_label[1], 4u);
}

}  // namespace
}  // namespace photongate::detect
