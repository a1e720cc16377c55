#include "detect/detector.h"

namespace photongate::detect {

DetectorConfig read_detector(ConfigReader r) {
    const std::string mode =
        r.choice("mode", std::nullopt, {"geiger", "linear"}, "detector technology");
    if (mode == "geiger") {
        GeigerConfig c;
        const GeigerConfig d;  // the defaults
        c.pde = r.number("pde", d.pde, Range::closed(0, 1), "photon detection efficiency");
        c.fill_factor = r.number("fill_factor", d.fill_factor, Range::open_closed(0, 1),
                                 "active fraction of the pixel area");
        c.dark_count_rate_hz = r.si("dark_count_rate_hz", d.dark_count_rate_hz,
                                    Range::closed(0, 1e9), "dark count rate per pixel");
        c.dead_time_s = r.seconds("dead_time_ns", GeigerConfig::kDeadTimeNs, Range::closed(0, 1e9),
                                  "dead time after each avalanche")
                            .value();
        c.jitter_s = r.seconds("jitter_ns", GeigerConfig::kJitterNs, Range::closed(0, 1e3),
                               "timing jitter (1 sigma)")
                         .value();
        c.crosstalk_probability =
            r.number("crosstalk_probability", d.crosstalk_probability, Range::closed(0, 0.2),
                     "probability that an avalanche fires each 4-neighbour");
        c.afterpulse_probability =
            r.number("afterpulse_probability", d.afterpulse_probability, Range::closed(0, 0.5),
                     "probability of an afterpulse per avalanche");
        c.afterpulse_delay_s = r.seconds("afterpulse_delay_ns", GeigerConfig::kAfterpulseDelayNs,
                                         Range::open_closed(0, 1e9),
                                         "mean afterpulse delay after re-arming (exponential)")
                                   .value();
        c.arming_delay_s = r.seconds("arming_delay_ns", GeigerConfig::kArmingDelayNs,
                                     Range::closed(0, 1e9), "armed this long after the gate opens")
                               .value();
        c.accumulate_pulses =
            uint32_t(r.integer("accumulate_pulses", d.accumulate_pulses, Range::closed(0, 1e7),
                               "pulses per fire histogram for coincidence processing (0 = none)"));
        c.calibration = *kCalibrationMethodNames.parse(r.choice(
            "calibration", calibration_method_name(d.calibration), {"t0", "none"},
            "range calibration: t0 (times from the emitted pulse's centroid) or none (raw)"));
        c.seed =
            uint64_t(r.integer("seed", int64_t(d.seed), Range::closed(0, 9e18), "random seed"));
        c.expected_value = r.boolean("expected_value", d.expected_value,
                                     "noiseless: write the expected fire probabilities");
        return c;
    }
    LinearConfig c;
    const LinearConfig d;  // the defaults
    c.quantum_efficiency = r.number("quantum_efficiency", d.quantum_efficiency, Range::closed(0, 1),
                                    "quantum efficiency");
    c.dark_count_rate_hz = r.si("dark_count_rate_hz", d.dark_count_rate_hz, Range::closed(0, 1e12),
                                "primary dark electrons per second");
    c.gain = r.number("gain", d.gain, Range::closed(1, 1e5), "mean APD gain M");
    c.excess_noise_k = r.number("excess_noise_k", d.excess_noise_k, Range::closed(0, 1),
                                "McIntyre ionisation ratio k");
    c.impulse_response_fwhm_s =
        r.seconds("impulse_response_fwhm_ns", LinearConfig::kImpulseResponseFwhmNs,
                  Range::closed(0, 1e4), "receiver impulse response FWHM (Gaussian)")
            .value();
    c.thermal_noise_electrons =
        r.number("thermal_noise_electrons", d.thermal_noise_electrons, Range::closed(0, 1e9),
                 "amplifier noise per digitizer sample, electrons");
    c.sample_period_s = r.seconds("sample_period_ns", LinearConfig::kSamplePeriodNs,
                                  Range::closed(1e-3, 1e6), "digitizer sample period")
                            .value();
    c.adc_bits = int(r.integer("adc_bits", d.adc_bits, Range::closed(0, 24),
                               "digitizer bits (0 = no quantisation)"));
    c.adc_lsb_electrons = r.number("adc_lsb_electrons", d.adc_lsb_electrons, Range::closed(0, 1e12),
                                   "digitizer step in electrons (0 = thermal_noise_electrons / 4)");
    c.threshold_sigma = r.number("threshold_sigma", d.threshold_sigma, Range::open_closed(0, 1e3),
                                 "threshold above baseline, in noise sigmas");
    c.discriminator = r.enumeration("discriminator", std::optional(d.discriminator),
                                    kDiscriminatorNames, "timing discriminator");
    c.cfd_fraction =
        r.number("cfd_fraction", d.cfd_fraction, Range::open(0, 1), "constant-fraction level");
    const bool interpolation_given = r.has("peak_interpolation");
    c.peak_gaussian =
        r.choice("peak_interpolation", d.peak_gaussian ? "gaussian" : "parabolic",
                 {"gaussian", "parabolic"},
                 "peak: vertex through the top sample and its neighbours of the parabola "
                 "in log amplitude (gaussian) or in amplitude (parabolic)") == "gaussian";
    if (interpolation_given && c.discriminator != Discriminator::kPeak)
        r.fail("peak_interpolation", "is used only with \"discriminator\": \"peak\"");
    c.max_returns = uint32_t(r.integer("max_returns", d.max_returns, Range::closed(1, 255),
                                       "returns per pixel per pulse"));
    c.min_return_separation_s =
        r.seconds("min_return_separation_ns", LinearConfig::kMinReturnSeparationNs,
                  Range::closed(0, 1e6),
                  "dead zone after each return: no return starts sooner after it")
            .value();
    c.waveform_output =
        r.boolean("waveform_output", d.waveform_output, "write every digitised waveform");
    c.calibration =
        r.enumeration("calibration", std::optional(d.calibration), kCalibrationMethodNames,
                      "range calibration: T0 reference and amplitude walk table, "
                      "T0 only, or none (raw times)");
    // Asked before the key is read (reading it records its default).
    const bool shots_given = r.has("calibration_shots");
    c.calibration_shots =
        uint32_t(r.integer("calibration_shots", d.calibration_shots, Range::closed(1024, 1e7),
                           "calibration-target shots behind the walk table"));
    if (c.calibration != CalibrationMethod::kT0Walk && shots_given)
        r.fail("calibration_shots",
               "is used only with \"calibration\": \"t0_walk\" (the walk table's shots)");
    c.seed = uint64_t(r.integer("seed", int64_t(d.seed), Range::closed(0, 9e18), "random seed"));
    c.expected_value = r.boolean("expected_value", d.expected_value,
                                 "noiseless: no Poisson, gain or amplifier noise");
    return c;
}

const char* mode_name(const DetectorConfig& c) {
    return std::holds_alternative<GeigerConfig>(c) ? "geiger" : "linear";
}

}  // namespace photongate::detect
