// Receiver range calibration: what a lidar maker measures once so that ranges refer to the
// surface and not to the receiver chain. A detection's time of flight is
//
//   τ = time_s − correction(A, w),
//   correction(A, w) = t0 + walk(A) + b(A)·clamp(w − w̄(A), ±3σ_w(A)),
//
// applied by the products stage (the detections keep the discriminator's raw times).
//
// - T0 (timing reference, every mode): the emitted pulse, as the cube records it
//   (@pulse_cdf_t_s/@pulse_cdf), passed through the same receiver chain and discriminator; in
//   linear mode the noiseless waveform of a pick-off at a fixed amplitude (half the ADC's range
//   above the baseline, or 1000 thresholds without an ADC), averaged over 256 sub-sample phases
//   of the digitizer clock; in Geiger mode the low-flux limit of the first-fire time, the
//   pulse's energy centroid (0 for symmetric pulses). Ranges from T0 to the return's timing
//   point make the pulse shape cancel for every discriminator.
// - Walk table (linear mode, "t0_walk"): the mean timing error left after T0 as a function of
//   the measured amplitude, as instrument makers build it: returns from a flat target at normal
//   incidence and known range, shot by shot through the configured detector (Poisson
//   photoelectrons, gain and excess noise, dark current, amplifier noise, ADC; no background:
//   a calibration range is dark), at amplitudes from half the threshold to 16× the ADC's clip
//   level (1e7 thresholds without an ADC), half of them below 20 thresholds, arrival phases
//   uniform over the bins and samples. Shots are sorted by measured
//   amplitude and cut into equal-count groups; each group's mean amplitude and mean
//   (t − τ_true − t0) is one table entry, linear in log amplitude between entries and constant
//   beyond the ends. This removes the threshold discriminator's amplitude walk and the
//   constant-fraction and peak discriminators' sampling and noise walk.
// - Width term: each entry also holds its shots' mean time over threshold w̄ and its spread
//   σ_w (Detection::width_s), and the least-squares slope b of the timing error on w (0 where
//   within 3 standard errors of 0). At a fixed amplitude the leading and trailing crossings
//   jitter independently, so w carries the leading jitter with the opposite sign (b ≈ −½ for
//   the threshold discriminator): the term removes that share of the single-shot spread, and
//   the early crossing of a symmetrically widened return (a tilted surface), whose w grows by
//   twice its lead. The excess width is clamped to ±3σ_w: a run over two surfaces is not a
//   calibration-like return.
// - What it cannot remove: a return wider than the calibration target's (a tilted or rough
//   surface, several surfaces in one footprint) crosses a threshold or a fraction earlier at
//   the same amplitude (σ√(2 ln(A/θ)) and σ√(2 ln(1/f)) before the peak for a Gaussian return
//   of width σ): the width term removes most of it for the threshold discriminator, little
//   for the constant fraction (its slopes are weak), and none past 3σ_w; the Geiger
//   first-photon bias, which is physics and has its own optional correction in the products
//   stage (products/first_photon.h).
// "none" keeps today's raw times (correction 0) for studying the uncalibrated instrument.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "sim/core/enum_names.h"
#include "sim/core/h5.h"
#include "sim/sim_records.h"

namespace photongate::detect {

// What the receiver calibration removes: nothing (the raw instrument), the T0 reference, or T0
// and the amplitude walk table. A closed family; the detector file names it once.
enum class CalibrationMethod : uint8_t { kNone, kT0, kT0Walk };
inline constexpr EnumNames<CalibrationMethod, 3> kCalibrationMethodNames{{"none", "t0", "t0_walk"}};
inline const char* calibration_method_name(CalibrationMethod m) {
    return kCalibrationMethodNames.name(m);
}

// y over an increasing, positive x, linear in log x between entries and constant beyond the
// ends; `fallback` for an empty table. The calibration's tables are read this way.
double log_interp(const std::vector<double>& x, const std::vector<double>& y, double at,
                  double fallback);

// A range calibration as the detections file carries it (/calibration). Plain value.
struct RangeCalibration {
    CalibrationMethod method = CalibrationMethod::kNone;
    double t0_s = 0.0;              // discriminator time of the emitted pulse after its peak
    double t0_phase_sigma_s = 0.0;  // spread of that time over the digitizer's sampling phase
    std::vector<double>
        walk_amplitude;          // table abscissae: measured amplitude (as Detection), increasing
    std::vector<double> walk_s;  // mean timing error after T0 at that amplitude
    std::vector<double> walk_sigma_s;  // single-shot timing standard deviation there
    std::vector<uint32_t> walk_shots;  // calibration shots behind each entry
    // The entry's time over threshold (Detection::width_s): mean, standard deviation, and the
    // slope of the timing error on it at that amplitude (0 where the shots show none). Empty in
    // tables written before them.
    std::vector<double> walk_width_s, walk_width_sigma_s, walk_width_slope;
    // The noiseless calibration-target return's time over threshold at the entry's amplitude:
    // the reference a noiseless return's width is compared with (the error budget), where the
    // noisy shots' mean width differs near the threshold. Empty in tables written before it.
    std::vector<double> walk_width_noiseless_s;
    uint64_t shots = 0, shots_detected = 0;
    double residual_mean_s = 0.0;  // calibration shots after correction: mean timing error
    double residual_rms_s = 0.0;   // and RMS of the entries' mean errors after correction
    // The same shots by their true (noiseless) peak amplitude, increasing: the fraction detected
    // and the mean and standard deviation of the timing error left after correction (the low-SNR
    // walk of returns that noise lifts over the threshold, which an index by measured amplitude
    // cannot remove). For the error budget; t0_walk only.
    std::vector<double> true_amplitude, detected_fraction, residual_by_true_s, sigma_by_true_s;
    std::string basis;  // how it was made, in words

    // Time to subtract from a detection's time_s to get its time of flight: T0, the walk at
    // its amplitude and, given its time over threshold (width_s, NaN = unknown), the slope
    // times its excess over the entry's mean width, clamped to ±3 of the entry's standard
    // deviations (a longer run holds more than one calibration-like return).
    double correction_s(double amplitude, double width_s = std::nan("")) const;
    // The same for a noiseless return (the error budget's detector): the width term against
    // the noiseless target's width at that amplitude; amplitude only without that column.
    double noiseless_correction_s(double amplitude, double width_s) const;
    // At a true peak amplitude (electrons): the detection probability and the mean timing error
    // left after correction, linear in log amplitude, clamped at the ends (1 and 0 without a
    // table).
    double detection_probability(double true_amplitude_e) const;
    double residual_after_correction_s(double true_amplitude_e) const;
    double timing_sigma_s(double true_amplitude_e) const;  // 0 without a table
    bool empty() const { return method == CalibrationMethod::kNone; }
    // Every field, for `photongate info`, the points sidecar and the run manifest.
    std::string to_json() const;
};

// The emitted pulse's cumulative energy at dt after its peak, from the cube's table (a Gaussian
// of the header's σ for cubes without one).
class EmittedPulse {
  public:
    explicit EmittedPulse(const sim::CubeHeader& h);
    double cdf(double dt_s) const;
    // The same value for a non-decreasing sequence of dt_s: `hint` (0 before the first call)
    // carries the table position from call to call, so a sweep costs O(1) per call.
    double cdf(double dt_s, size_t& hint) const;
    double mean_s() const { return mean_; }
    double lo_s() const { return lo_; }
    double hi_s() const { return hi_; }

  private:
    std::vector<double> t_, f_;
    double sigma_ = 0.0, mean_ = 0.0, lo_ = 0.0, hi_ = 0.0;
};

void write_calibration(h5::Location& file, const RangeCalibration& c);
// Reads /calibration; a file without it (written before calibration existed) is "none".
RangeCalibration read_calibration(const h5::Location& file);

}  // namespace photongate::detect
