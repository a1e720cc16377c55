// Detector models: a closed family chosen by the detector file's "mode". Each model turns one
// pulse's expected counts (the cube's fractional Poisson means per pixel and bin, photons at
// the detector after the optics) plus the pixel's passive background rate into detections.
// Configs are plain values read once; models are read-only after construction (thread-safe).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <variant>

#include "detect/range_calibration.h"
#include "sim/core/config.h"

namespace photongate::detect {

// Geiger-mode APD array (GmAPD).
// The defaults are these initialisers, and read_detector() takes a key's default from a
// default-constructed config: one place. Times are kept in the detector file's unit (ns) as
// constants, so the SI members are exactly what the reader makes of the same number in ns.
struct GeigerConfig {
    static constexpr double kDeadTimeNs = 40.0, kJitterNs = 0.05, kAfterpulseDelayNs = 100.0,
                            kArmingDelayNs = 0.0;
    double pde = 0.3;          // photon detection efficiency (per photon on the pixel)
    double fill_factor = 1.0;  // active fraction of the pixel
    double dark_count_rate_hz = 2000.0;
    double dead_time_s = kDeadTimeNs * 1e-9;  // non-paralyzable; ≥ the gate → one fire per pulse
    double jitter_s = kJitterNs * 1e-9;       // Gaussian timing jitter (1σ)
    double crosstalk_probability = 0.0;       // per fire, per 4-neighbour
    double afterpulse_probability = 0.0;      // per fire
    double afterpulse_delay_s = kAfterpulseDelayNs * 1e-9;  // mean exponential delay, re-armed
    double arming_delay_s = kArmingDelayNs * 1e-9;          // armed this long after the gate opens
    uint32_t accumulate_pulses = 0;  // > 0: per-pixel fire histograms over groups of N pulses
    CalibrationMethod calibration = CalibrationMethod::kT0;  // kT0 or kNone (range_calibration.h)
    uint64_t seed = 1;
    bool expected_value = false;  // noiseless: pass the means through (debugging)
};

// The linear receiver's timing discriminator: leading edge at the threshold, constant fraction
// of the return's peak, or the interpolated peak sample (docs/detector.md).
enum class Discriminator : uint8_t { kThreshold, kConstantFraction, kPeak };
inline constexpr EnumNames<Discriminator, 3> kDiscriminatorNames{
    {"threshold", "constant_fraction", "peak"}};
inline const char* discriminator_name(Discriminator d) {
    return kDiscriminatorNames.name(d);
}

// Linear-mode APD with a waveform digitizer (LmAPD).
// Defaults as for GeigerConfig: these initialisers, times as ns constants.
struct LinearConfig {
    static constexpr double kImpulseResponseFwhmNs = 1.0, kSamplePeriodNs = 0.5,
                            kMinReturnSeparationNs = 0.0;
    double quantum_efficiency = 0.8;
    double dark_count_rate_hz = 0.0;  // primary dark electrons per second
    double gain = 50.0;               // mean APD gain M
    double excess_noise_k = 0.02;     // McIntyre k: F = kM + (1 − k)(2 − 1/M)
    double impulse_response_fwhm_s = kImpulseResponseFwhmNs * 1e-9;  // Gaussian impulse response
    double thermal_noise_electrons = 150.0;  // amplifier noise per digitizer sample, electrons
    double sample_period_s = kSamplePeriodNs * 1e-9;  // digitizer sample period
    int adc_bits = 12;                                // 0: no quantisation
    double adc_lsb_electrons = 0.0;                   // 0: thermal_noise_electrons / 4
    double threshold_sigma = 5.0;                     // threshold = baseline + this × noise σ
    Discriminator discriminator = Discriminator::kConstantFraction;
    double cfd_fraction = 0.5;
    bool peak_gaussian = true;  // peak: three-point Gaussian (log-parabola) vertex, else parabola
    uint32_t max_returns = 4;
    // A discrete-return receiver's dead zone: no new return starts sooner than this after the
    // previous one's time (0: every run above the threshold is a return).
    double min_return_separation_s = kMinReturnSeparationNs * 1e-9;
    bool waveform_output = false;
    CalibrationMethod calibration = CalibrationMethod::kT0Walk;  // range_calibration.h
    uint32_t calibration_shots = 16384;                          // walk-table shots
    uint64_t seed = 1;
    bool expected_value = false;

    double excess_noise_factor() const {
        return excess_noise_k * gain + (1 - excess_noise_k) * (2 - 1 / gain);
    }
};

using DetectorConfig = std::variant<GeigerConfig, LinearConfig>;

// Reads a detector file's root ({"mode": "geiger" | "linear", ...}).
DetectorConfig read_detector(ConfigReader r);
const char* mode_name(const DetectorConfig& c);

}  // namespace photongate::detect
