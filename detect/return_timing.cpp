#include "detect/return_timing.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "detect/first_fire.h"
#include "sim/core/units.h"

namespace photongate::detect {

ReturnTimingModel::ReturnTimingModel(const DetectorConfig& detector, const sim::CubeHeader& h,
                                     const RangeCalibration& calibration)
    : geiger_(std::get_if<GeigerConfig>(&detector)),
      linear_(std::get_if<LinearConfig>(&detector)),
      calibration_(calibration),
      delta_s_(h.gate_delta_s),
      n_bins_(h.n_bins) {
    if (linear_) {
        LinearConfig c = *linear_;
        c.expected_value = true;
        noiseless_.emplace(c);
    }
}

std::optional<ReturnTiming> ReturnTimingModel::timing(std::span<const double> photons,
                                                      double t_surface_s, double spread_s2) {
    double sum = 0;
    for (double v : photons) sum += v;
    double weight = 0, t_bias = 0, t_var = 0, det_var = 0, mean_events = 0;
    if (geiger_) {
        const double eff = geiger_->pde * geiger_->fill_factor;
        events_.assign(photons.size(), 0.0);
        for (size_t k = 0; k < photons.size(); ++k) events_[k] = eff * photons[k];
        const FirstFireMoments ff = first_fire_moments(events_, delta_s_);
        if (ff.p_fire < 1e-12) return std::nullopt;
        weight = ff.p_fire;
        t_bias = ff.mean_s - calibration_.t0_s - t_surface_s;
        for (double e : events_) mean_events += e;
        const double fire_var = ff.var_s2;
        t_var = fire_var + geiger_->jitter_s * geiger_->jitter_s;
        det_var = fire_var - spread_s2;  // what the first-photon statistics change (can be < 0)
    } else {
        const double n_pe = linear_->quantum_efficiency * sum;
        const double sir = linear_->impulse_response_fwhm_s / kFwhmPerSigma;
        // The digitizer places each bin's charge at the bin centre (detect/apd_linear.h),
        // so the waveform's width is the bin-centre spread with the impulse response:
        // no Δ²/12 for positions inside a bin (that is Geiger's exact in-bin arrival).
        const double sw2 = std::max(0.0, spread_s2 - delta_s_ * delta_s_ / 12.0) + sir * sir;
        const double sw = std::sqrt(sw2);
        const double G = linear_->gain, F = linear_->excess_noise_factor();
        // Peak height per sample over the thermal noise: the threshold decides detection.
        const double peak = n_pe * G * linear_->sample_period_s / (std::sqrt(2 * kPi) * sw);
        // With the calibration's by-true-amplitude table, a return is detected with its
        // probability there and keeps its low-SNR walk; without it (calibration t0 or
        // none), the threshold on the noiseless peak decides.
        const bool by_true = !calibration_.true_amplitude.empty();
        if (!by_true && peak < linear_->threshold_sigma * linear_->thermal_noise_electrons)
            return std::nullopt;
        wave_in_.assign(photons.begin(), photons.end());
        PixelInput pin;
        pin.gate_start_s = 0.0;
        pin.bin_s = delta_s_;
        pin.n_bins = n_bins_;
        pin.signal_photons = wave_in_;
        found_.clear();
        noiseless_->detect(pin, found_, lstats_, nullptr, scratch_);
        double best = std::numeric_limits<double>::infinity(), best_amplitude = peak;
        for (const auto& d : found_) {
            const double e = d.time_s -
                             calibration_.noiseless_correction_s(d.amplitude, d.width_s) -
                             t_surface_s;
            if (std::abs(e) < std::abs(best)) best = e, best_amplitude = d.amplitude;
        }
        weight = by_true ? calibration_.detection_probability(best_amplitude) : 1.0;
        if (weight < 1e-3) return std::nullopt;
        if (std::isfinite(best)) t_bias = best;
        if (by_true) t_bias += calibration_.residual_after_correction_s(best_amplitude);
        const double th2 = linear_->thermal_noise_electrons * linear_->thermal_noise_electrons;
        // Shot and excess noise: the primaries' arrival times and gains scale and jitter
        // the whole return (a constant-fraction or centroid estimate cancels the common
        // scale), so their timing variance is the centroid's s_w² F / N. Amplifier noise is
        // independent sample to sample: for the constant fraction f it moves the crossing,
        // x = s_w √(2 ln(1/f)) before the peak, by (noise at the crossing − f · noise of
        // the peak sample) / slope (interpolated between two samples); for threshold and
        // peak, the centroid's σ_th² n_w s_w²/(NG)².
        double thermal_var;
        if (linear_->discriminator == Discriminator::kConstantFraction) {
            const double f = linear_->cfd_fraction;
            const double x = sw * std::sqrt(2 * std::log(1 / f));
            const double slope = f * peak * x / sw2;  // electrons per second on the rising edge
            // The crossing is interpolated linearly between the samples either side of it,
            // at a uniform fraction α of the period: E[(1 − α)² + α²] = 2/3 of one sample's
            // noise; the level f·A carries f² of the peak sample's.
            thermal_var = th2 * (2.0 / 3.0 + f * f) / (slope * slope);
        } else {
            const double nw = 4.0 * sw / linear_->sample_period_s;
            thermal_var = th2 * nw * sw2 / ((n_pe * G) * (n_pe * G));
        }
        t_var = sw2 * F / n_pe + thermal_var;
        // The calibration shots' own single-shot spread at this true amplitude is exact for
        // a flat target (shot, excess and amplifier noise, sampling): it replaces the
        // approximate formulas, which overstate it near the threshold.
        if (by_true) t_var = std::pow(calibration_.timing_sigma_s(best_amplitude), 2);
        det_var = t_var;
    }
    return ReturnTiming{weight, t_bias, t_var, det_var, mean_events};
}

}  // namespace photongate::detect
