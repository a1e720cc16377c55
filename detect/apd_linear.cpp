#include "detect/apd_linear.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "sim/core/check.h"
#include "sim/core/error.h"
#include "sim/core/sampling.h"
#include "sim/core/units.h"

namespace photongate::detect {
namespace {

constexpr double kKernelHalfWidthSigmas = 6.5;  // Φ(−6.5) = 4e-11 of the charge outside
constexpr int kMaxKernelPhases = 256;
constexpr int kMinKernelPhases = 16;
constexpr int kKernelTableEntries = 65536;  // caps the phase count of wide kernels
constexpr double kThermalLabelElectrons = 0.1;
constexpr double kSampleCountTolerance = 1e-9;
constexpr double kSparseBackgroundMean = 0.5;  // below: skip to the next occupied bin

double std_normal_cdf(double x) {
    return 0.5 * std::erfc(-x * 0.70710678118654752440);
}

}  // namespace

void LinearStats::merge(const LinearStats& o) {
    waveforms += o.waveforms;
    returns += o.returns;
    for (int i = 0; i < kLabelCount; ++i) by_label[i] += o.by_label[i];
}

LinearApd::LinearApd(const LinearConfig& c) : cfg_(c) {
    PG_CHECK_OP(cfg_.sample_period_s, >, 0.0);
    PG_CHECK_OP(cfg_.gain, >=, 1.0);
    PG_CHECK_OP(cfg_.impulse_response_fwhm_s, >=, 0.0);
    PG_CHECK_OP(cfg_.max_returns, >=, 1u);
    PG_CHECK_OP(cfg_.max_returns, <=, 255u);  // return_number is a uint8
    excess_noise_ = std::max(1.0, cfg_.excess_noise_factor());
    if (cfg_.adc_bits > 0) {
        lsb_e_ = cfg_.adc_lsb_electrons > 0         ? cfg_.adc_lsb_electrons
                 : cfg_.thermal_noise_electrons > 0 ? cfg_.thermal_noise_electrons / 4
                                                    : cfg_.gain / 16;
        clip_e_ = (std::ldexp(1.0, cfg_.adc_bits) - 1) * lsb_e_ * 15.0 / 16.0;
    }

    const double period_s = cfg_.sample_period_s;
    const double sigma_s = cfg_.impulse_response_fwhm_s / kFwhmPerSigma;
    if (sigma_s > 0) {
        // Kernel rows: phase φ = p/P of the charge inside sample j0; weight of sample j0 + m is
        // Φ((m + 1 − φ)/s) − Φ((m − φ)/s), s = σ_h / T, m = −H..H.
        const double s = sigma_s / period_s;
        kernel_half_ = int(std::ceil(kKernelHalfWidthSigmas * s)) + 1;
        const int width = 2 * kernel_half_ + 1;
        kernel_phases_ =
            std::clamp(kKernelTableEntries / width, kMinKernelPhases, kMaxKernelPhases);
        kernel_.assign(size_t(kernel_phases_ + 1) * width, 0.0);
        for (int p = 0; p <= kernel_phases_; ++p) {
            const double phase = double(p) / kernel_phases_;
            double* row = &kernel_[size_t(p) * width];
            double sum = 0;
            for (int m = -kernel_half_; m <= kernel_half_; ++m) {
                const double w =
                    std_normal_cdf((m + 1 - phase) / s) - std_normal_cdf((m - phase) / s);
                row[m + kernel_half_] = w;
                sum += w;
            }
            for (int i = 0; i < width; ++i) row[i] /= sum;
        }
        // CFD delay: the sampled pulse shape is g(x) = Φ((x + T/2)/σ) − Φ((x − T/2)/σ) (a
        // sample centred x from the charge); find x > 0 with g(x) = f·g(0) by bisection.
        auto g = [&](double x) {
            return std_normal_cdf((x + period_s / 2) / sigma_s) -
                   std_normal_cdf((x - period_s / 2) / sigma_s);
        };
        const double level = cfg_.cfd_fraction * g(0);
        double lo = 0, hi = period_s / 2 + 10 * sigma_s;
        for (int i = 0; i < 100; ++i) {
            const double mid = 0.5 * (lo + hi);
            (g(mid) > level ? lo : hi) = mid;
        }
        cfd_delay_s_ = 0.5 * (lo + hi);
    } else {
        // A one-sample spike: linear interpolation from the zero before it crosses f·A at
        // (1 − f)T before the sample centre.
        cfd_delay_s_ = (1 - cfg_.cfd_fraction) * period_s;
    }
}

double LinearApd::baseline_electrons(double background_hz) const {
    return cfg_.gain * (cfg_.quantum_efficiency * background_hz + cfg_.dark_count_rate_hz) *
           cfg_.sample_period_s;
}

double LinearApd::noise_sigma_electrons(double background_hz) const {
    const double th = cfg_.thermal_noise_electrons;
    double var = th * th + cfg_.gain * excess_noise_ * baseline_electrons(background_hz);
    if (cfg_.adc_bits > 0) var += lsb_e_ * lsb_e_ / 12;
    return std::sqrt(var);
}

uint32_t LinearApd::samples(const PixelInput& in) const {
    const double x = double(in.n_bins) * in.bin_s / cfg_.sample_period_s;
    return uint32_t(std::ceil(x * (1 - kSampleCountTolerance)));
}

// Adds charge_e at pos_samples (sample units from the gate start) with the impulse response.
void LinearApd::spread(double charge_e, double pos_samples, std::vector<double>& wave) const {
    const int64_t n = int64_t(wave.size());
    const double floor_pos = std::floor(pos_samples);
    const int64_t j0 = int64_t(floor_pos);
    if (kernel_half_ == 0) {
        if (j0 >= 0 && j0 < n) wave[size_t(j0)] += charge_e;
        return;
    }
    const double p = (pos_samples - floor_pos) * kernel_phases_;
    const int row = std::min(int(p), kernel_phases_ - 1);
    const double a = p - row;
    const int width = 2 * kernel_half_ + 1;
    const double* k0 = &kernel_[size_t(row) * width];
    const double* k1 = k0 + width;
    const double c0 = charge_e * (1 - a), c1 = charge_e * a;
    const int64_t first = j0 - kernel_half_;
    const int64_t m_begin = std::max<int64_t>(0, -first);
    const int64_t m_end = std::min<int64_t>(width, n - first);
    if (a == 0.0) {
        // On a tabulated phase (bin centres usually are: bins divide the sample period): one row.
        for (int64_t m = m_begin; m < m_end; ++m) wave[size_t(first + m)] += c0 * k0[m];
        return;
    }
    for (int64_t m = m_begin; m < m_end; ++m) wave[size_t(first + m)] += c0 * k0[m] + c1 * k1[m];
}

void LinearApd::digitise(Rng& rng, double baseline_e, std::vector<double>& wave) const {
    const size_t n = wave.size();
    const double th = cfg_.thermal_noise_electrons;
    if (th > 0) add_normal_noise(rng, th, wave);
    if (cfg_.adc_bits <= 0) return;
    const double max_code = std::ldexp(1.0, cfg_.adc_bits) - 1;
    const double offset_e = max_code * lsb_e_ / 16 - baseline_e;
    for (size_t j = 0; j < n; ++j) {
        const double code =
            std::clamp(std::floor((wave[j] + offset_e) / lsb_e_ + 0.5), 0.0, max_code);
        wave[j] = code * lsb_e_ - offset_e;
    }
}

Label LinearApd::label_of(const PixelInput& in, double t_begin_s, double t_end_s) const {
    const double gate_end_s = in.gate_start_s + in.n_bins * in.bin_s;
    const double a_s = std::max(t_begin_s, in.gate_start_s), b_s = std::min(t_end_s, gate_end_s);
    if (b_s <= a_s) return Label::kThermal;
    const double len_s = b_s - a_s;
    const double eta = cfg_.quantum_efficiency;
    const double background_e = eta * in.background_hz * len_s;
    const double dark_e = cfg_.dark_count_rate_hz * len_s;
    double signal_e = 0;
    if (!in.signal_photons.empty() && in.bin_s > 0) {
        const int64_t span_begin = in.first_bin;
        const int64_t span_end = span_begin + int64_t(in.signal_photons.size());
        const int64_t k_begin =
            std::max<int64_t>(span_begin, int64_t(std::floor((a_s - in.gate_start_s) / in.bin_s)));
        const int64_t k_end =
            std::min<int64_t>(span_end, int64_t(std::ceil((b_s - in.gate_start_s) / in.bin_s)));
        for (int64_t k = k_begin; k < k_end; ++k) {
            const double lo_s = in.gate_start_s + k * in.bin_s;
            const double overlap_s = std::min(b_s, lo_s + in.bin_s) - std::max(a_s, lo_s);
            if (overlap_s > 0)
                signal_e +=
                    eta * in.signal_photons[size_t(k - span_begin)] * (overlap_s / in.bin_s);
        }
    }
    if (signal_e + background_e + dark_e < kThermalLabelElectrons) return Label::kThermal;
    if (signal_e >= background_e && signal_e >= dark_e) return Label::kSignal;
    return background_e >= dark_e ? Label::kBackground : Label::kDark;
}

void LinearApd::detect(const PixelInput& in, std::vector<Detection>& out, LinearStats& stats,
                       std::vector<float>* waveform) const {
    LinearScratch scratch;
    detect(in, out, stats, waveform, scratch);
}

void LinearApd::deposit_expected(const PixelInput& in, std::vector<double>& wave) const {
    const double eta = cfg_.quantum_efficiency;
    const double lambda_bg = (eta * in.background_hz + cfg_.dark_count_rate_hz) * in.bin_s;
    const double bin_in_samples = in.bin_s / cfg_.sample_period_s;
    const uint32_t span_begin = in.first_bin;
    const uint32_t span_end = in.first_bin + uint32_t(in.signal_photons.size());
    const uint32_t k_begin = lambda_bg > 0 ? 0 : span_begin;
    const uint32_t k_end = lambda_bg > 0 ? in.n_bins : span_end;
    // Bins dividing the sample period into B equal parts, their centres on tabulated kernel
    // phases (the usual case): each bin's weights are one kernel row, the same B rows
    // throughout, so the loop below runs without spread()'s per-call set-up. Same sums in the
    // same order as spread() would make.
    const double inv = 1.0 / bin_in_samples;
    const int B = int(std::lround(inv));
    if (kernel_half_ > 0 && B >= 1 && B <= 64 && std::abs(inv - B) < 1e-12 * inv) {
        const int width = 2 * kernel_half_ + 1;
        int rows[64];
        bool on_grid = true;
        for (int r = 0; r < B && on_grid; ++r) {
            const double p = ((r + 0.5) / B) * kernel_phases_;
            rows[r] = int(p);
            on_grid = p == double(rows[r]) && rows[r] < kernel_phases_;
        }
        if (on_grid) {
            const int64_t n = int64_t(wave.size());
            double* __restrict w = wave.data();
            const double* __restrict kern = kernel_.data();
            for (uint32_t k = k_begin; k < k_end; ++k) {
                const bool in_span = k >= span_begin && k < span_end;
                const double lambda =
                    lambda_bg + (in_span ? eta * double(in.signal_photons[k - span_begin]) : 0.0);
                if (!(lambda > 0)) continue;
                const double c0 = cfg_.gain * lambda;
                const int64_t first = int64_t(k / uint32_t(B)) - kernel_half_;
                const double* k0 = kern + size_t(rows[k % uint32_t(B)]) * width;
                const int64_t m_begin = std::max<int64_t>(0, -first);
                const int64_t m_end = std::min<int64_t>(width, n - first);
                for (int64_t m = m_begin; m < m_end; ++m) w[first + m] += c0 * k0[m];
            }
            return;
        }
    }
    for (uint32_t k = k_begin; k < k_end; ++k) {
        const bool in_span = k >= span_begin && k < span_end;
        const double lambda =
            lambda_bg + (in_span ? eta * double(in.signal_photons[k - span_begin]) : 0.0);
        if (lambda > 0) spread(cfg_.gain * lambda, (k + 0.5) * bin_in_samples, wave);
    }
}

void LinearApd::deposit_sampled(const PixelInput& in, Rng& rng, std::vector<double>& wave) const {
    const double eta = cfg_.quantum_efficiency, gain = cfg_.gain;
    const double lambda_bg = (eta * in.background_hz + cfg_.dark_count_rate_hz) * in.bin_s;
    const double bin_in_samples = in.bin_s / cfg_.sample_period_s;
    const uint32_t span_begin = in.first_bin;
    const uint32_t span_end = in.first_bin + uint32_t(in.signal_photons.size());
    const double f_minus_1 = excess_noise_ - 1;
    const bool gain_noise = f_minus_1 > 1e-12;
    auto deposit = [&](uint32_t k, int64_t electrons) {
        const double charge_e = gain_noise
                                    ? gain * f_minus_1 * gamma(rng, double(electrons) / f_minus_1)
                                    : gain * double(electrons);
        spread(charge_e, (k + 0.5) * bin_in_samples, wave);
    };

    // Bins with background and dark only. A small mean per bin would make most per-bin draws
    // zero, so jump straight to the next bin holding ≥ 1 electron (the gap is geometric,
    // floor(Exp(λ)) bins) and draw its count from the zero-truncated Poisson: exact in
    // distribution, and the process is memoryless, so it restarts freely after the span.
    auto background_only = [&](uint32_t k_begin, uint32_t k_end) {
        if (!(lambda_bg > 0)) return;
        if (lambda_bg >= kSparseBackgroundMean) {
            for (uint32_t k = k_begin; k < k_end; ++k)
                if (const int64_t n = poisson(rng, lambda_bg); n > 0) deposit(k, n);
            return;
        }
        for (double pos = k_begin;;) {
            pos += std::floor(-std::log(rng.uniform_open0()) / lambda_bg);
            if (pos >= k_end) return;
            deposit(uint32_t(pos), zero_truncated_poisson(rng, lambda_bg));
            pos += 1;
        }
    };

    // The span: bins of mean ≥ kSparseBackgroundMean get one Poisson draw each; the others, taken
    // together in order, are one Poisson process over their summed means, walked from electron to
    // electron: an Exp(1) budget is spent bin by bin, and the bin where it runs out holds
    // zero-truncated Poisson(λ_k) electrons (no electron in the bins before it, ≥ 1 in it), after
    // which a fresh budget starts. Exact in distribution, independent of the dense bins' draws,
    // and one draw per electron-holding bin instead of one per bin.
    background_only(0, span_begin);
    double budget = -1;  // < 0: none drawn
    for (uint32_t k = span_begin; k < span_end; ++k) {
        const double signal_photons = double(in.signal_photons[k - span_begin]);
        PG_DCHECK(signal_photons >= 0);
        const double lambda = lambda_bg + eta * signal_photons;
        if (!(lambda > 0)) continue;
        if (lambda >= kSparseBackgroundMean) {
            if (const int64_t n = poisson(rng, lambda); n > 0) deposit(k, n);
            continue;
        }
        if (budget < 0) budget = -std::log(rng.uniform_open0());
        if (budget >= lambda) {
            budget -= lambda;
            continue;
        }
        deposit(k, zero_truncated_poisson(rng, lambda));
        budget = -1;
    }
    background_only(span_end, in.n_bins);
}

void LinearApd::detect(const PixelInput& in, std::vector<Detection>& out, LinearStats& stats,
                       std::vector<float>* waveform, LinearScratch& scratch) const {
    PG_DCHECK_OP(uint64_t(in.first_bin) + in.signal_photons.size(), <=, uint64_t(in.n_bins));
    ++stats.waveforms;
    const uint32_t n = samples(in);
    std::vector<double>& wave = scratch.wave_electrons;
    wave.assign(n, 0.0);
    const double baseline_e = baseline_electrons(in.background_hz);
    if (cfg_.expected_value) {
        deposit_expected(in, wave);
        // The ADC's range without its noise and steps, so a noiseless return clips as a real one.
        if (clip_e_ > 0)
            for (double& x : wave)
                x = std::clamp(x, baseline_e - clip_e_ / 15, baseline_e + clip_e_);
    } else {
        Rng rng(cfg_.seed, in.pulse, RngStream::kDetector, uint64_t(in.row) * 65536 + in.col);
        deposit_sampled(in, rng, wave);
        digitise(rng, baseline_e, wave);
    }
    if (waveform) {
        waveform->resize(n);
        for (uint32_t j = 0; j < n; ++j) (*waveform)[j] = float(wave[j]);
    }
    discriminate(in, wave, out, stats);
}

void LinearApd::discriminate(const PixelInput& in, const std::vector<double>& wave,
                             std::vector<Detection>& out, LinearStats& stats) const {
    const int64_t n = int64_t(wave.size());
    const double baseline_e = baseline_electrons(in.background_hz);
    // Discriminator: runs of v_j = x_j − baseline above θ.
    const double theta_e = cfg_.threshold_sigma * noise_sigma_electrons(in.background_hz);
    const double period_s = cfg_.sample_period_s;
    const double fwhm_s = cfg_.impulse_response_fwhm_s;
    auto v = [&](int64_t j) { return wave[size_t(j)] - baseline_e; };
    auto centre_s = [&](double j) { return in.gate_start_s + (j + 0.5) * period_s; };
    const size_t first_out = out.size();
    uint32_t kept = 0;
    int64_t prev_end = -1;  // last sample of the previous return
    for (int64_t j = 0; j < n && kept < cfg_.max_returns;) {
        if (!(v(j) > theta_e)) {
            ++j;
            continue;
        }
        const int64_t run_begin = j;
        int64_t peak = j;
        for (; j < n && v(j) > theta_e; ++j)
            if (v(j) > v(peak)) peak = j;
        const int64_t run_end = j - 1;
        double amplitude_e = v(peak);
        // A return clipped at the ADC's full scale: its samples at the top code tell nothing of
        // its height, its clipped width does. The amplitude becomes A_clip·(1 + L), L the clipped
        // width in samples with the neighbours' fractions of A_clip (monotone in the true height,
        // so the walk table resolves saturated returns too), and the peak is the plateau's middle.
        bool clipped = false;
        int64_t clip_first = peak, clip_last = peak;  // the clipped plateau
        if (clip_e_ > 0 && amplitude_e >= clip_e_ - 0.5 * lsb_e_) {
            while (clip_first > run_begin && v(clip_first - 1) >= clip_e_ - 0.5 * lsb_e_)
                --clip_first;
            while (clip_last < run_end && v(clip_last + 1) >= clip_e_ - 0.5 * lsb_e_) ++clip_last;
            const double left = clip_first > 0 ? std::max(0.0, v(clip_first - 1)) / clip_e_ : 0.0;
            const double right =
                clip_last + 1 < n ? std::max(0.0, v(clip_last + 1)) / clip_e_ : 0.0;
            amplitude_e = clip_e_ * (double(clip_last - clip_first + 1) + left + right);
            peak = (clip_first + clip_last) / 2;
            clipped = true;
        }

        // The crossings of θ on both edges of the run, in samples, interpolated; a run that
        // touches the gate's start or end has no crossing there.
        const bool lead_seen = run_begin > 0, trail_seen = run_end + 1 < n;
        const double lead_j = lead_seen
                                  ? double(run_begin - 1) + (theta_e - v(run_begin - 1)) /
                                                                (v(run_begin) - v(run_begin - 1))
                                  : 0.0;
        const double trail_j =
            trail_seen ? double(run_end) + (v(run_end) - theta_e) / (v(run_end) - v(run_end + 1))
                       : double(run_end);

        double time_s = centre_s(double(peak));
        switch (cfg_.discriminator) {
            case Discriminator::kThreshold:
                time_s = centre_s(lead_j);  // the gate's first sample when the run starts there
                break;
            case Discriminator::kConstantFraction: {
                const double level_e = cfg_.cfd_fraction * (clipped ? clip_e_ : amplitude_e);
                int64_t i = peak - 1;
                while (i > prev_end && v(i) > level_e) --i;
                if (i > prev_end) {
                    time_s = centre_s(double(i) + (level_e - v(i)) / (v(i + 1) - v(i)));
                } else {
                    time_s = centre_s(double(prev_end + 1));
                }
                time_s += cfd_delay_s_;
                break;
            }
            case Discriminator::kPeak:
                if (clipped) {
                    time_s =
                        centre_s(0.5 * double(clip_first + clip_last));  // the plateau's middle
                } else if (peak > 0 && peak + 1 < n) {
                    const double l = v(peak - 1), c = v(peak), r = v(peak + 1);
                    if (cfg_.peak_gaussian && l > 0 && r > 0) {
                        // Exact for a Gaussian waveform: the parabola through the log samples.
                        const double ll = std::log(l), lc = std::log(c), lr = std::log(r);
                        const double curvature = ll - 2 * lc + lr;
                        if (curvature < 0)
                            time_s = centre_s(double(peak) +
                                              std::clamp(0.5 * (ll - lr) / curvature, -0.5, 0.5));
                    } else {
                        const double curvature = l - 2 * c + r;
                        if (curvature < 0)
                            time_s = centre_s(double(peak) +
                                              std::clamp(0.5 * (l - r) / curvature, -0.5, 0.5));
                    }
                }
                break;
        }

        Detection d;
        d.pulse = in.pulse;
        d.row = in.row;
        d.col = in.col;
        d.time_s = time_s;
        d.amplitude = float(amplitude_e);
        // Time over threshold; unknown (NaN) for a run cut by the gate, which the calibration's
        // returns never are.
        d.width_s = lead_seen && trail_seen ? float((trail_j - lead_j) * period_s)
                                            : std::numeric_limits<float>::quiet_NaN();
        d.return_number = uint8_t(kept + 1);
        d.label = label_of(in, in.gate_start_s + double(run_begin) * period_s - fwhm_s,
                           in.gate_start_s + double(run_end + 1) * period_s + fwhm_s);
        out.push_back(d);
        ++stats.by_label[int(d.label)];
        ++kept;
        prev_end = run_end;
        // Re-armed min_return_separation after this return's time, and then only by a fresh
        // crossing: a run still above θ at re-arming is part of this return.
        if (cfg_.min_return_separation_s > 0.0) {
            const double rearm =
                (time_s + cfg_.min_return_separation_s - in.gate_start_s) / period_s - 0.5;
            j = std::max(j, int64_t(std::ceil(rearm)));
            while (j < n && v(j) > theta_e) ++j;
            prev_end = j - 1;  // the next return's constant-fraction search stops here
        }
    }
    for (size_t i = first_out; i < out.size(); ++i) out[i].return_count = uint8_t(kept);
    stats.returns += kept;
}

}  // namespace photongate::detect
