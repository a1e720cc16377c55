// Linear-mode APD (LmAPD) with a waveform digitizer: one pixel's expected photon counts for one
// pulse become a digitised waveform and up to max_returns discriminated returns (DESIGN §6).
//
// Notation: gate bins k = 0..n_bins−1 of width Δ with centres t_k = t0 + (k + ½)Δ (t0 = gate
// start after emission); digitizer samples j = 0..n−1 of period T, sample j covering
// [t0 + jT, t0 + (j+1)T), n = ceil(n_bins·Δ / T) (1e-9 relative tolerance, so 1000 bins of 0.5 ns
// at 0.5 ns are 1000 samples despite rounding). η quantum efficiency, s_k the cube's expected
// photons of bin k (zero outside the span), b the pixel's background photon rate (Hz), d the dark
// electron rate (Hz), M the mean gain, σ_th the amplifier noise per sample (electrons).
//
//  1. Primary electrons: n_k ~ Poisson(λ_k), λ_k = η(s_k + bΔ) + dΔ. λ_k is used as given (any
//     scale, 1e-6 to 1e6 and beyond; never rounded or truncated), drawn with sim/core/sampling.h
//     (inversion below a mean of 10, Hörmann's PTRS above: exact in distribution, the same on
//     every standard library). A bin whose mean is below 0.5 is not drawn on its own: those bins,
//     in order, form one Poisson process walked from electron to electron (an Exp(1) budget spent
//     bin by bin; where it runs out the bin holds a zero-truncated Poisson count). Outside the
//     span, where the mean is the constant background + dark one, the gap to the next bin
//     holding ≥ 1 electron is floor(Exp(λ)) bins. Both are the same process, with draws only
//     where there is charge.
//  2. Avalanche gain with McIntyre excess noise F = kM + (1 − k)(2 − 1/M) (McIntyre, IEEE Trans.
//     Electron Devices 13, 1966): the charge of n > 0 primaries is
//     Q ~ Gamma(shape n/(F − 1), scale M(F − 1)) (Marsaglia–Tsang, sim/core/sampling.h), so
//     E[Q|n] = nM, var(Q|n) = nM²(F − 1) and, with the Poisson n, E[Q] = λM, var(Q) = λM²F (the
//     standard gamma approximation of the McIntyre gain distribution). F = 1 (M = 1) gives Q = nM.
//  3. Receiver impulse response h: a Gaussian of the configured FWHM (σ_h = FWHM / (2√(2 ln 2))).
//     Bin k's charge, placed at t_k, goes to sample j with weight
//     w_kj = Φ((t0 + (j+1)T − t_k)/σ_h) − Φ((t0 + jT − t_k)/σ_h); FWHM 0 puts it all in the
//     sample containing t_k. Weights are precomputed for 257 (fewer for very wide responses)
//     sub-sample phases over ±(6.5σ_h + T), each normalised to sum 1, and interpolated linearly in
//     phase, so charge is conserved exactly (to rounding) and no erf runs per sample. Charge that
//     falls before sample 0 or after sample n−1 is lost (it left the digitised window).
//  4. Amplifier noise: x_j += N(0, σ_th²) (ziggurat, sim/core/sampling.h). ADC (adc_bits B > 0):
//     step lsb = adc_lsb_electrons, or σ_th/4, or M/16 (one primary electron's mean charge / 16) if
//     σ_th = 0; an offset puts the expected baseline at 1/16 of full scale FS = (2^B − 1)·lsb,
//     code_j = clamp(round((x_j + FS/16 − baseline)/lsb), 0, 2^B − 1), and the reported sample is
//     code_j·lsb − (FS/16 − baseline): electrons again, baseline included, clipped at both ends.
//  5. Discriminator on v_j = x_j − baseline, baseline = M(ηb + d)T (the expected per-sample charge
//     away from the gate edges), threshold θ = threshold_sigma · σ_n with
//     σ_n² = σ_th² + M²F(ηb + d)T (+ lsb²/12 if B > 0): the shot + excess noise of the background
//     and dark charge of one sample as if it were not spread by h (conservative). Each maximal run
//     of samples with v_j > θ is one return; times use sample centres c_j = t0 + (j + ½)T:
//     "threshold": leading edge, linear interpolation of the θ crossing between the run's first
//         sample and the one before (c_0 if the run starts at sample 0); keeps its amplitude walk
//         (σ√(2 ln(A/θ)) early for a Gaussian pulse of height A).
//     "constant_fraction": linear interpolation of the crossing of cfd_fraction·A (A the run's
//         highest sample) on the rising edge, searched back from the peak (through the samples
//         before the run if cfd_fraction·A < θ, never into the previous return), plus the constant
//         delay from that crossing to the peak of the sampled impulse response (what a CFD is
//         calibrated with), so its times refer to the pulse peak like the others.
//     "peak": vertex of the parabola through the highest sample and its neighbours (within ±T/2),
//         in log amplitude by default (peak_interpolation "gaussian": exact for a Gaussian
//         waveform, so no sampling-phase error; falls back to the linear parabola when a
//         neighbour is ≤ 0) or in amplitude ("parabolic": its error swings with the phase of the
//         peak between samples, ±0.05 T for a waveform σ ≈ 2 T).
//     Amplitude = A (electrons above baseline). A return clipped at the top ADC code (A_clip =
//     15/16 of full scale above the baseline) reports A_clip·(n + f₋ + f₊) instead, n its
//     clipped samples and f₋, f₊ its two neighbours' fractions of A_clip (monotone in the true
//     height, for the walk table); "peak" takes the plateau's middle and "constant_fraction"
//     the fraction of A_clip. The earliest max_returns runs are kept.
//  6. Label: the expected primary electrons from signal (Σ η s_k), background (ηb·len) and dark
//     (d·len) over the run's time span widened by one FWHM each side (bins weighted by overlap);
//     the largest wins, and if their sum is below 0.1 electron the return is Label::kThermal.
//  7. expected_value: x_j is the mean (λ_k M spread by h): no Poisson, gain, amplifier noise or
//     ADC steps, but clipped to the ADC's range as step 4 would; thresholded with the same σ_n.
//
// All randomness of one pixel and pulse comes from Rng(seed, pulse, RngStream::kDetector,
// row·65536 + col), drawn in a fixed order (bins, then samples): results do not depend on threads.
#pragma once

#include <cstdint>
#include <vector>

#include "detect/detect_records.h"
#include "detect/detector.h"
#include "detect/pixel_input.h"
#include "sim/core/rng.h"

namespace photongate::detect {

// Counters of one thread; merge() them in any order at the end.
struct LinearStats {
    uint64_t waveforms = 0, returns = 0;
    uint64_t by_label[kLabelCount] = {};
    void merge(const LinearStats& o);
};

// Per-thread working memory for LinearApd::detect, reused across pixels so the hot loop does not
// allocate. Not thread-safe: one per thread.
struct LinearScratch {
    std::vector<double> wave_electrons;
};

// The linear-mode detector model. Read-only after construction: detect() is thread-safe as long
// as each thread passes its own outputs, stats and scratch.
class LinearApd {
  public:
    explicit LinearApd(const LinearConfig& c);

    // Digitises one pixel's pulse and appends up to max_returns detections, earliest first, with
    // return_number/return_count filled. If waveform != nullptr it receives the digitised
    // samples (electrons, baseline included). This overload allocates its scratch per call.
    void detect(const PixelInput& in, std::vector<Detection>& out, LinearStats& stats,
                std::vector<float>* waveform) const;
    void detect(const PixelInput& in, std::vector<Detection>& out, LinearStats& stats,
                std::vector<float>* waveform, LinearScratch& scratch) const;

    // σ_n (electrons) the threshold is set from, for a pixel with this background rate.
    double noise_sigma_electrons(double background_hz) const;
    // Expected charge per sample from background and dark, M(ηb + d)T (electrons).
    double baseline_electrons(double background_hz) const;
    uint32_t samples(const PixelInput& in) const;
    const LinearConfig& config() const { return cfg_; }
    double adc_lsb_electrons() const { return lsb_e_; }
    // A sample at the top ADC code, above the baseline (15/16 of full scale); 0 without an ADC.
    double clip_electrons() const { return clip_e_; }
    // Delay added to the constant-fraction crossing (s).
    double cfd_delay_s() const { return cfd_delay_s_; }

  private:
    void spread(double charge_e, double pos_samples, std::vector<double>& wave) const;
    void deposit_expected(const PixelInput& in, std::vector<double>& wave) const;
    void deposit_sampled(const PixelInput& in, Rng& rng, std::vector<double>& wave) const;
    void discriminate(const PixelInput& in, const std::vector<double>& wave,
                      std::vector<Detection>& out, LinearStats& stats) const;
    void digitise(Rng& rng, double baseline_e, std::vector<double>& wave) const;
    Label label_of(const PixelInput& in, double t_begin_s, double t_end_s) const;

    LinearConfig cfg_;
    double excess_noise_ = 1.0;  // F
    double lsb_e_ = 0.0;         // ADC step (electrons), 0 without ADC
    double clip_e_ =
        0.0;  // a sample at the top code, above baseline (15/16 of full scale); 0: no clipping
    double cfd_delay_s_ = 0.0;
    int kernel_half_ = 0;         // H: a kernel covers samples j0 − H .. j0 + H
    int kernel_phases_ = 1;       // P: rows at phases p/P, p = 0..P
    std::vector<double> kernel_;  // (P + 1) × (2H + 1) weights
};

}  // namespace photongate::detect
