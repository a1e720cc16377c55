// The receiver calibration (detect/range_calibration.h, receiver_calibration.h) against closed
// forms: T0 of a Gaussian pulse through a Gaussian impulse response for each discriminator, and
// the walk table against fresh calibration-target shots.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <vector>

#include "detect/apd_geiger.h"
#include "detect/apd_linear.h"
#include "detect/receiver_calibration.h"
#include "sim/core/error.h"
#include "sim/core/h5.h"
#include "sim/core/rng.h"
#include "sim/core/units.h"

namespace photongate::detect {
namespace {

constexpr double kNs = 1e-9;

double std_normal_cdf(double x) {
    return 0.5 * std::erfc(-x / std::sqrt(2.0));
}

// A cube header with a Gaussian pulse of this FWHM, tabulated as the simulator tabulates it.
sim::CubeHeader gaussian_cube(double pulse_fwhm_s, double bin_s) {
    sim::CubeHeader h;
    h.gate_delta_s = bin_s;
    h.pulse_shape = "gaussian";
    h.pulse_fwhm_s = pulse_fwhm_s;
    h.pulse_sigma_s = pulse_fwhm_s / kFwhmPerSigma;
    const int n = 2049;
    for (int i = 0; i < n; ++i) {
        const double t = h.pulse_sigma_s * (-7.0 + 14.0 * i / (n - 1));
        h.pulse_cdf_t_s.push_back(t);
        h.pulse_cdf.push_back(i == 0       ? 0.0
                              : i == n - 1 ? 1.0
                                           : std_normal_cdf(t / h.pulse_sigma_s));
    }
    return h;
}

LinearConfig fine_receiver(Discriminator discriminator) {
    LinearConfig c;
    c.quantum_efficiency = 0.8;
    c.gain = 100;
    c.excess_noise_k = 0.02;
    c.impulse_response_fwhm_s = 2.0 * kNs;
    c.thermal_noise_electrons = 100;
    c.sample_period_s = 0.04 * kNs;  // fine sampling: the continuous-time closed forms apply
    c.adc_bits = 0;
    c.threshold_sigma = 5;
    c.discriminator = discriminator;
    c.calibration = CalibrationMethod::kT0;
    c.seed = 7;
    return c;
}

// The waveform is the pulse ⊗ impulse response, a Gaussian of σ_w² = σ_p² + σ_h², widened by
// the sample's box (T²/12) and the bins' centre placement (Δ²/12). What the closed form leaves
// out is the linear interpolation between samples: |error| ≤ (T²/8)·|v''/v'| at the crossing
// (x before the peak: |v''/v'| = |x²/σ_w² − 1| / x), which bounds the tolerance (×2).
struct Waveform {
    double sigma_w, interp_bound_s;
    Waveform(const LinearConfig& c, const sim::CubeHeader& h, double x_over_sigma) {
        const double sp = h.pulse_sigma_s, sh = c.impulse_response_fwhm_s / kFwhmPerSigma,
                     T = c.sample_period_s;
        sigma_w = std::sqrt(sp * sp + sh * sh + T * T / 12 + h.gate_delta_s * h.gate_delta_s / 12);
        const double x = x_over_sigma * sigma_w;
        interp_bound_s = T * T / 8 * std::abs(x * x / (sigma_w * sigma_w) - 1) / x;
    }
};

TEST(RangeCalibration, T0OfAGaussianPulseAtTheConstantFractionCrossing) {
    for (double fwhm_ns : {1.0, 3.2, 6.0}) {
        const sim::CubeHeader h = gaussian_cube(fwhm_ns * kNs, 0.01 * kNs);
        LinearConfig c = fine_receiver(Discriminator::kConstantFraction);
        c.cfd_fraction = 0.3;
        const RangeCalibration cal = calibrate(c, h);
        // Raw CFD time = crossing of f·A, σ_w √(2 ln 1/f) before the peak, plus the detector's
        // constant delay (calibrated on the impulse response alone).
        const double k = std::sqrt(2 * std::log(1 / c.cfd_fraction));
        const Waveform w(c, h, k);
        const double expected = LinearApd(c).cfd_delay_s() - w.sigma_w * k;
        EXPECT_EQ(cal.method, CalibrationMethod::kT0);
        EXPECT_NEAR(cal.t0_s, expected, 2 * w.interp_bound_s) << "pulse FWHM " << fwhm_ns << " ns";
        EXPECT_LT(cal.t0_s, -0.05 * kNs);  // the pulse makes the CFD fire early: the raw offset
    }
}

TEST(RangeCalibration, T0OfAGaussianPulseAtTheLeadingEdgeThreshold) {
    for (double fwhm_ns : {1.0, 4.0}) {
        const sim::CubeHeader h = gaussian_cube(fwhm_ns * kNs, 0.01 * kNs);
        const LinearConfig c = fine_receiver(Discriminator::kThreshold);
        const RangeCalibration cal = calibrate(c, h);
        // Without an ADC the pick-off peaks at 1000 thresholds: the leading edge crosses θ at
        // σ_w √(2 ln 1000) before the peak.
        const double k = std::sqrt(2 * std::log(1000.0));
        const Waveform w(c, h, k);
        EXPECT_NEAR(cal.t0_s, -w.sigma_w * k, 2 * w.interp_bound_s + 1e-4 * w.sigma_w)
            << "pulse FWHM " << fwhm_ns;
    }
}

TEST(RangeCalibration, T0OfAGaussianPulseAtThePeakIsZero) {
    const sim::CubeHeader h = gaussian_cube(3.0 * kNs, 0.1 * kNs);
    LinearConfig c = fine_receiver(Discriminator::kPeak);
    c.sample_period_s = 1.0 * kNs;  // coarse: the parabola is biased per phase, not on average
    const RangeCalibration cal = calibrate(c, h);
    EXPECT_NEAR(cal.t0_s, 0.0, 1e-4 * kNs);
    EXPECT_GT(cal.t0_phase_sigma_s, 0.0);
}

TEST(RangeCalibration, GeigerT0OfAnAsymmetricPulseIsItsCentroidNotItsPeak) {
    // A triangular pulse rising over 1 ns to its peak at 0 and falling over 3 ns: power
    // ∝ (t + 1) before the peak, (3 − t)/3 after; its centroid is (−1 + 0 + 3)/3 = 2/3 ns.
    sim::CubeHeader h;
    h.gate_delta_s = 0.1 * kNs;
    h.pulse_shape = "table";
    const int n = 4001;
    for (int i = 0; i < n; ++i) {
        const double t = -1.0 + 4.0 * i / (n - 1);  // ns
        const double F = t <= 0 ? (t + 1) * (t + 1) / 4
                                : 1 - (3 - t) * (3 - t) / 12;  // area 1/2 + 3/2 = 2, normalised
        h.pulse_cdf_t_s.push_back(t * kNs);
        h.pulse_cdf.push_back(i == n - 1 ? 1.0 : F);
    }
    GeigerConfig g;
    const RangeCalibration cal = calibrate(g, h);
    // The table's centroid is exact for piecewise-linear power up to the segments' midpoints.
    EXPECT_NEAR(cal.t0_s, 2.0 / 3.0 * kNs, 1e-4 * kNs);
}

TEST(RangeCalibration, GeigerT0IsThePulseCentroidAndNoneIsZero) {
    const sim::CubeHeader h = gaussian_cube(2.0 * kNs, 0.1 * kNs);
    GeigerConfig g;
    const RangeCalibration t0 = calibrate(g, h);
    EXPECT_EQ(t0.method, CalibrationMethod::kT0);
    EXPECT_NEAR(t0.t0_s, 0.0, 1e-15);
    EXPECT_EQ(t0.correction_s(1.0), t0.t0_s);
    g.calibration = CalibrationMethod::kNone;
    EXPECT_EQ(calibrate(g, h).correction_s(1.0), 0.0);
    LinearConfig l = fine_receiver(Discriminator::kThreshold);
    l.calibration = CalibrationMethod::kNone;
    const RangeCalibration none = calibrate(l, h);
    EXPECT_TRUE(none.empty());
    EXPECT_EQ(none.correction_s(1234.0), 0.0);
}

// Fresh flat-target shots (another seed, fixed amplitudes) through the noisy detector: after
// the walk table the mean timing error is zero within 4σ of the shots' and the table's
// statistical errors, for the threshold discriminator whose raw walk is nanoseconds.
TEST(RangeCalibration, WalkTableRemovesTheWalkOfFreshShots) {
    for (Discriminator d : kDiscriminatorNames.values()) {
        const char* disc = discriminator_name(d);
        const sim::CubeHeader h = gaussian_cube(3.0 * kNs, 0.1 * kNs);
        LinearConfig c;
        c.impulse_response_fwhm_s = 2.6 * kNs;
        c.sample_period_s = 0.5 * kNs;
        c.adc_bits = 12;
        c.discriminator = d;
        c.calibration = CalibrationMethod::kT0Walk;
        c.calibration_shots = 8192;
        const RangeCalibration cal = calibrate(c, h);
        ASSERT_EQ(cal.method, CalibrationMethod::kT0Walk);
        ASSERT_GE(cal.walk_amplitude.size(), 32u);
        ASSERT_GT(cal.shots_detected, cal.shots / 2);

        LinearConfig fresh = c;
        fresh.seed = 991;
        const LinearApd apd(fresh);
        const EmittedPulse pulse(h);
        const double theta = c.threshold_sigma * apd.noise_sigma_electrons(0);
        const uint32_t n_bins = 800;
        std::vector<float> bins(n_bins);
        std::vector<Detection> found;
        LinearStats st;
        LinearScratch scratch;
        auto fill = [&](double photons, double tau) {
            for (uint32_t k = 0; k < n_bins; ++k) {
                const double a = k * h.gate_delta_s - tau;
                bins[k] = float(photons * (pulse.cdf(a + h.gate_delta_s) - pulse.cdf(a)));
            }
        };
        // Electrons of peak amplitude per photon, from the noiseless detector.
        LinearConfig ideal_cfg = fresh;
        ideal_cfg.expected_value = true;
        ideal_cfg.adc_bits = 0;  // the probe's 1e6 photons would clip
        PixelInput probe;
        probe.bin_s = h.gate_delta_s, probe.n_bins = n_bins, probe.signal_photons = bins;
        fill(1e6, 30.25 * kNs);
        found.clear();
        LinearApd(ideal_cfg).detect(probe, found, st, nullptr, scratch);
        ASSERT_FALSE(found.empty());
        const double amp_per_photon = found.front().amplitude / 1e6;
        double raw_spread = 0;  // how far apart the raw mean offsets of the levels are
        double raw_first = 0;
        // The ADC's full scale is ~205 thresholds here: 400 and 2000 are clipped returns, whose
        // amplitude is their clipped width (apd_linear.h).
        for (double level : {4.0, 20.0, 100.0, 400.0, 2000.0}) {
            const int n = 800;
            double sum = 0, sum2 = 0, raw = 0, table_var = 0;
            int used = 0;
            for (int i = 0; i < n; ++i) {
                Rng rng(5, uint64_t(i), RngStream::kCalibration, 1);
                const double tau = 30 * kNs + rng.uniform() * 4 * kNs;
                fill(level * theta / amp_per_photon,
                     tau);  // a noiseless peak of `level` thresholds
                PixelInput in;
                in.pulse = uint32_t(i), in.bin_s = h.gate_delta_s, in.n_bins = n_bins,
                in.signal_photons = bins;
                found.clear();
                apd.detect(in, found, st, nullptr, scratch);
                const Detection* best = nullptr;
                for (const auto& d : found)
                    if (d.label == Label::kSignal &&
                        (!best || std::abs(d.time_s - tau) < std::abs(best->time_s - tau)))
                        best = &d;
                if (!best) continue;
                const double e = best->time_s - tau - cal.correction_s(best->amplitude);
                sum += e, sum2 += e * e, raw += best->time_s - tau, ++used;
                // The table entry's own standard error at this amplitude.
                size_t j = 0;
                while (j + 1 < cal.walk_amplitude.size() &&
                       cal.walk_amplitude[j + 1] < best->amplitude)
                    ++j;
                table_var += cal.walk_sigma_s[j] * cal.walk_sigma_s[j] / cal.walk_shots[j];
            }
            ASSERT_GT(used, n / 2) << disc << " level " << level;
            const double mean = sum / used;
            const double sd = std::sqrt(std::max(0.0, sum2 / used - mean * mean));
            const double se = std::sqrt(sd * sd / used + table_var / used);
            EXPECT_NEAR(mean, 0.0, 4 * se) << disc << " at " << level << " thresholds (raw mean "
                                           << raw / used / kNs << " ns, sd " << sd / kNs << " ns)";
            if (level == 4.0) raw_first = raw / used;
            raw_spread = std::max(raw_spread, std::abs(raw / used - raw_first));
        }
        // The test can fail: for the threshold the raw walk across the levels is far above 4σ.
        if (std::string(disc) == "threshold") EXPECT_GT(raw_spread, 0.5 * kNs);
    }
}

// The by-true-amplitude table: the detected fraction rises from near 0 half a threshold up to
// 1, and well above the threshold the residual after correction is zero within 4 standard
// errors of its bin (σ/√n, n ≥ 16 detected shots; bins hold ~170 shots here).
TEST(RangeCalibration, ByTrueAmplitudeTableGivesDetectionAndResidual) {
    const sim::CubeHeader h = gaussian_cube(3.0 * kNs, 0.1 * kNs);
    LinearConfig c;
    c.impulse_response_fwhm_s = 2.6 * kNs;
    c.sample_period_s = 0.5 * kNs;
    c.discriminator = Discriminator::kConstantFraction;
    c.calibration = CalibrationMethod::kT0Walk;
    c.calibration_shots = 8192;
    const RangeCalibration cal = calibrate(c, h);
    ASSERT_GE(cal.true_amplitude.size(), 40u);
    const double theta = c.threshold_sigma * LinearApd(c).noise_sigma_electrons(0);
    EXPECT_LT(cal.detection_probability(0.6 * theta), 0.5);
    EXPECT_GT(cal.detection_probability(3 * theta), 0.99);
    for (size_t i = 0; i < cal.true_amplitude.size(); ++i) {
        if (cal.true_amplitude[i] < 5 * theta || cal.true_amplitude[i] > 100 * theta) continue;
        const double n = 8192.0 / 2 / 48 * 0.5;  // a conservative floor on the bin's detected shots
        // + 1 ps: the walk table's own interpolation between its entries.
        EXPECT_NEAR(cal.residual_by_true_s[i], 0.0,
                    4 * cal.sigma_by_true_s[i] / std::sqrt(n) + 1e-3 * kNs)
            << "at " << cal.true_amplitude[i] / theta << " thresholds";
    }
}

// The detections file's /calibration: written and read back exactly; a damaged one is an input
// error naming the file and what is wrong, never a silent correction.
TEST(RangeCalibration, FileRoundTripAndDamagedRecordsAreInputErrors) {
    RangeCalibration c;
    c.method = CalibrationMethod::kT0Walk;
    c.t0_s = -3e-10, c.t0_phase_sigma_s = 5e-12, c.shots = 100, c.shots_detected = 90;
    c.walk_amplitude = {10, 100}, c.walk_s = {1e-10, 2e-10}, c.walk_sigma_s = {3e-10, 1e-10},
    c.walk_shots = {45, 45};
    c.walk_width_s = {2e-9, 3e-9}, c.walk_width_sigma_s = {1e-10, 2e-10},
    c.walk_width_slope = {0.0, -0.5};
    c.walk_width_noiseless_s = {1.9e-9, 2.8e-9};
    c.basis = "test";
    const auto path = std::filesystem::temp_directory_path() /
                      ("photongate_cal_" + std::to_string(::getpid()) + ".h5");
    {
        h5::File f = h5::File::create(path);
        write_calibration(f, c);
    }
    const RangeCalibration back = read_calibration(h5::File::open(path));
    EXPECT_EQ(back.method, c.method);
    EXPECT_EQ(back.t0_s, c.t0_s);
    EXPECT_EQ(back.walk_s, c.walk_s);
    EXPECT_EQ(back.walk_shots, c.walk_shots);
    EXPECT_EQ(back.walk_width_s, c.walk_width_s);
    EXPECT_EQ(back.walk_width_slope, c.walk_width_slope);
    EXPECT_DOUBLE_EQ(back.correction_s(100.0), c.t0_s + 2e-10);
    EXPECT_DOUBLE_EQ(back.correction_s(100.0, 3.1e-9), c.t0_s + 2e-10 - 0.5 * 1e-10);
    // A noiseless return's width is compared with the noiseless target's.
    EXPECT_EQ(back.walk_width_noiseless_s, c.walk_width_noiseless_s);
    EXPECT_DOUBLE_EQ(back.noiseless_correction_s(100.0, 3.1e-9), c.t0_s + 2e-10 - 0.5 * 3e-10);
    auto expect_input_error = [&](const RangeCalibration& bad, const std::string& what) {
        {
            h5::File f = h5::File::create(path);
            write_calibration(f, bad);
        }
        try {
            read_calibration(h5::File::open(path));
            ADD_FAILURE() << "no error for " << what;
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("/calibration"), std::string::npos) << e.what();
        }
    };
    RangeCalibration decreasing = c;
    decreasing.walk_amplitude = {100, 10};
    expect_input_error(decreasing, "decreasing amplitudes");
    RangeCalibration no_table = c;
    no_table.walk_amplitude.clear(), no_table.walk_s.clear(), no_table.walk_sigma_s.clear(),
        no_table.walk_shots.clear();
    expect_input_error(no_table, "t0_walk without a table");
    RangeCalibration nan_entry = c;
    nan_entry.walk_s[1] = std::nan("");
    expect_input_error(nan_entry, "a non-finite walk");
    RangeCalibration nan_width = c;
    nan_width.walk_width_slope[0] = std::nan("");
    expect_input_error(nan_width, "a non-finite width slope");
    RangeCalibration negative_width_sigma = c;
    negative_width_sigma.walk_width_sigma_s[0] = -1e-10;
    expect_input_error(negative_width_sigma, "a negative width spread");
    // A table written before the width term reads as amplitude only.
    RangeCalibration amplitude_only = c;
    amplitude_only.walk_width_s.clear(), amplitude_only.walk_width_sigma_s.clear(),
        amplitude_only.walk_width_slope.clear(), amplitude_only.walk_width_noiseless_s.clear();
    {
        h5::File f = h5::File::create(path);
        write_calibration(f, amplitude_only);
    }
    const RangeCalibration old = read_calibration(h5::File::open(path));
    EXPECT_TRUE(old.walk_width_slope.empty());
    EXPECT_DOUBLE_EQ(old.correction_s(100.0, 9e-9), c.t0_s + 2e-10);
    EXPECT_DOUBLE_EQ(old.noiseless_correction_s(100.0, 9e-9), c.t0_s + 2e-10);
    std::filesystem::remove(path);
    // A method none applies nothing, whatever else the record holds.
    RangeCalibration none = c;
    none.method = CalibrationMethod::kNone;
    EXPECT_EQ(none.correction_s(100.0), 0.0);
}

TEST(RangeCalibration, CorrectionInterpolatesInLogAmplitudeAndClampsAtTheEnds) {
    RangeCalibration c;
    c.method = CalibrationMethod::kT0Walk;
    c.t0_s = 1.0;
    c.walk_amplitude = {10, 100, 1000};
    c.walk_s = {0.0, 2.0, 4.0};
    c.walk_sigma_s = {1, 1, 1};
    c.walk_shots = {1, 1, 1};
    EXPECT_DOUBLE_EQ(c.correction_s(1.0), 1.0);
    EXPECT_DOUBLE_EQ(c.correction_s(std::sqrt(10.0 * 100.0)), 2.0);
    EXPECT_DOUBLE_EQ(c.correction_s(100.0), 3.0);
    EXPECT_DOUBLE_EQ(c.correction_s(1e6), 5.0);
}

TEST(RangeCalibration, WidthTermIsTheSlopeTimesTheExcessWidthClampedAtThreeSigma) {
    RangeCalibration c;
    c.method = CalibrationMethod::kT0Walk;
    c.t0_s = 1.0;
    c.walk_amplitude = {10, 1000};
    c.walk_s = {0.0, 2.0};
    c.walk_sigma_s = {1, 1};
    c.walk_shots = {1, 1};
    c.walk_width_s = {4.0, 8.0};
    c.walk_width_sigma_s = {1.0, 3.0};
    c.walk_width_slope = {-0.5, -0.3};
    // At 100 (halfway in log amplitude): walk 1, mean width 6, σ 2, slope −0.4.
    EXPECT_DOUBLE_EQ(c.correction_s(100.0), 2.0);  // width unknown: amplitude only
    EXPECT_DOUBLE_EQ(c.correction_s(100.0, 6.0), 2.0);
    EXPECT_DOUBLE_EQ(c.correction_s(100.0, 7.0), 2.0 - 0.4);
    EXPECT_DOUBLE_EQ(c.correction_s(100.0, 100.0), 2.0 - 0.4 * 6.0);  // clamped at +3σ
    EXPECT_DOUBLE_EQ(c.correction_s(100.0, 0.0), 2.0 + 0.4 * 6.0);    // and at −3σ
    EXPECT_DOUBLE_EQ(c.correction_s(1.0, 5.0), 1.0 - 0.5);            // below the table
    c.method = CalibrationMethod::kT0;
    EXPECT_DOUBLE_EQ(c.correction_s(100.0, 7.0), 1.0);  // T0 only: no walk, no width term
}

// Time over threshold of a noiseless Gaussian waveform: the run above θ spans
// 2 σ_w √(2 ln(A/θ)), each end within the linear interpolation's bound.
TEST(LinearApd, TimeOverThresholdOfAGaussianWaveform) {
    for (double fwhm_ns : {1.0, 4.0}) {
        const sim::CubeHeader h = gaussian_cube(fwhm_ns * kNs, 0.01 * kNs);
        LinearConfig c = fine_receiver(Discriminator::kThreshold);
        c.expected_value = true;
        const LinearApd apd(c);
        const double theta = c.threshold_sigma * apd.noise_sigma_electrons(0.0);
        const double k = std::sqrt(2 * std::log(1000.0));
        const Waveform w(c, h, k);
        // A return whose noiseless peak is 1000 θ: the photons that give it, from the peak of a
        // Gaussian of σ_w sampled by the detector (gain, quantum efficiency).
        const double photons = 1000 * theta * std::sqrt(2 * kPi) * w.sigma_w /
                               (c.quantum_efficiency * c.gain * h.gate_delta_s);
        const uint32_t n_bins = uint32_t(std::ceil((40 * kNs + 20 * w.sigma_w) / h.gate_delta_s));
        // The detections of the return arriving tau after the gate opens.
        auto detect_at = [&](double tau) {
            std::vector<float> bins(n_bins, 0.0f);
            for (uint32_t b = 0; b < n_bins; ++b)
                bins[b] = float(
                    photons * (std_normal_cdf(((b + 1) * h.gate_delta_s - tau) / h.pulse_sigma_s) -
                               std_normal_cdf((b * h.gate_delta_s - tau) / h.pulse_sigma_s)));
            PixelInput in;
            in.gate_start_s = 0, in.bin_s = h.gate_delta_s, in.n_bins = n_bins, in.first_bin = 0;
            in.signal_photons = bins;
            std::vector<Detection> out;
            LinearStats st;
            apd.detect(in, out, st, nullptr);
            return out;
        };
        // Cut by the gate's start or end, a run has one crossing: its width is unknown.
        for (double edge : {0.0, n_bins * h.gate_delta_s}) {
            const std::vector<Detection> cut = detect_at(edge);
            ASSERT_FALSE(cut.empty()) << fwhm_ns;
            EXPECT_TRUE(std::isnan(cut.front().width_s)) << "return at " << edge;
        }
        const std::vector<Detection> out = detect_at(20 * kNs);
        ASSERT_EQ(out.size(), 1u) << fwhm_ns;
        // The peak amplitude sets the crossing: use the measured one (the photons' conversion
        // above is only approximate).
        const double kk = std::sqrt(2 * std::log(out[0].amplitude / theta));
        EXPECT_NEAR(out[0].width_s, 2 * w.sigma_w * kk, 4 * Waveform(c, h, kk).interp_bound_s)
            << "pulse FWHM " << fwhm_ns << " ns";
    }
}

// Fresh shots of a bright return through the noisy detector, 6 ns pulse, leading-edge
// threshold: the leading crossing's jitter is that of the first photoelectrons on a slow edge,
// and the trailing crossing's is independent of it, so the time over threshold carries half
// the leading jitter with the opposite sign. The table's width term removes that part: the
// spread after it is σ/√2 for equal edge jitters. Held to ≤ 0.8 of the amplitude-only spread:
// the two spreads come from the same shots, so their ratio's standard error is at most one
// spread's, 1/√(2n) = 1.6 % for 2000 shots, and 0.8 lies 5.7 of them above 1/√2. The mean is
// held within 4 standard errors of 0: the fresh shots' σ/√n and the table entry's own error,
// bounded by its single-shot σ over its shot count.
TEST(RangeCalibration, WidthTermRemovesTheLeadingEdgeJitterItShares) {
    const sim::CubeHeader h = gaussian_cube(6.0 * kNs, 0.1 * kNs);
    LinearConfig c;
    c.quantum_efficiency = 0.38, c.gain = 100, c.excess_noise_k = 0.02;
    c.impulse_response_fwhm_s = 2.6 * kNs, c.thermal_noise_electrons = 100;
    c.sample_period_s = 0.5 * kNs, c.adc_bits = 16, c.threshold_sigma = 5;
    c.discriminator = Discriminator::kThreshold;
    c.calibration = CalibrationMethod::kT0Walk;
    c.seed = 5;
    const RangeCalibration cal = calibrate(c, h);
    ASSERT_FALSE(cal.walk_width_slope.empty());
    LinearConfig fresh = c;
    fresh.seed = 99;  // shots the table has not seen
    const LinearApd apd(fresh);
    const double sigma = h.pulse_sigma_s;
    const uint32_t n_bins = 1500;
    const int n = 2000;
    std::vector<double> e_amp, e_width, amplitudes;
    for (int s = 0; s < n; ++s) {
        Rng rng(17, uint64_t(s), RngStream::kCalibration, 0);
        const double tau = 50 * kNs + 5 * kNs * rng.uniform();
        std::vector<float> bins(n_bins);
        for (uint32_t b = 0; b < n_bins; ++b)
            bins[b] = float(3e4 * (std_normal_cdf(((b + 1) * h.gate_delta_s - tau) / sigma) -
                                   std_normal_cdf((b * h.gate_delta_s - tau) / sigma)));
        PixelInput in;
        in.pulse = uint32_t(s), in.gate_start_s = 0, in.bin_s = h.gate_delta_s;
        in.n_bins = n_bins, in.first_bin = 0, in.signal_photons = bins;
        std::vector<Detection> out;
        LinearStats st;
        apd.detect(in, out, st, nullptr);
        if (out.empty()) continue;
        const Detection* d = &out[0];
        for (const Detection& x : out)
            if (x.amplitude > d->amplitude) d = &x;
        amplitudes.push_back(d->amplitude);
        e_amp.push_back(d->time_s - tau - cal.correction_s(d->amplitude));
        e_width.push_back(d->time_s - tau - cal.correction_s(d->amplitude, d->width_s));
    }
    ASSERT_GT(e_amp.size(), size_t(0.95 * n));
    auto moments = [](const std::vector<double>& v) {
        double m = 0, m2 = 0;
        for (double x : v) m += x;
        m /= double(v.size());
        for (double x : v) m2 += (x - m) * (x - m);
        return std::pair{m, std::sqrt(m2 / double(v.size()))};
    };
    const auto [mean_a, std_a] = moments(e_amp);
    const auto [mean_w, std_w] = moments(e_width);
    std::printf(
        "6 ns threshold, fresh shots: std %.4f ns amplitude only, %.4f ns with the width "
        "term (ratio %.3f); means %+.4f, %+.4f ns\n",
        std_a * 1e9, std_w * 1e9, std_w / std_a, mean_a * 1e9, mean_w * 1e9);
    EXPECT_LE(std_w, 0.8 * std_a);
    double amplitude = 0;
    for (double a : amplitudes) amplitude += a / double(amplitudes.size());
    size_t entry = 0;  // the table entry nearest the shots' mean amplitude
    for (size_t j = 1; j < cal.walk_amplitude.size(); ++j)
        if (std::abs(std::log(cal.walk_amplitude[j] / amplitude)) <
            std::abs(std::log(cal.walk_amplitude[entry] / amplitude)))
            entry = j;
    const double table_var =
        cal.walk_sigma_s[entry] * cal.walk_sigma_s[entry] / cal.walk_shots[entry];
    EXPECT_NEAR(mean_w, 0.0, 4 * std::sqrt(std_w * std_w / double(e_width.size()) + table_var));
}

}  // namespace
}  // namespace photongate::detect
