#include "detect/detector.h"

namespace photongate::detect {

const char* discriminator_name(Discriminator d) {
    switch (d) {
        case Discriminator::kThreshold:
            return "threshold";
        case Discriminator::kConstantFraction:
            return "constant_fraction";
        case Discriminator::kPeak:
            return "peak";
    }
    return "?";
}

bool parse_discriminator(std::string_view name, Discriminator& out) {
    for (Discriminator d : kDiscriminators)
        if (name == discriminator_name(d)) {
            out = d;
            return true;
        }
    return false;
}

DetectorConfig read_detector(ConfigReader r) {
    const std::string mode =
        r.choice("mode", std::nullopt, {"geiger", "linear"}, "detector technology");
    if (mode == "geiger") {
        GeigerConfig c;
        c.pde = r.number("pde", 0.3, Range::closed(0, 1), "photon detection efficiency");
        c.fill_factor = r.number("fill_factor", 1.0, Range::open_closed(0, 1),
                                 "active fraction of the pixel area");
        c.dark_count_rate_hz =
            r.si("dark_count_rate_hz", 2000.0, Range::closed(0, 1e9), "dark count rate per pixel");
        c.dead_time_s =
            r.seconds("dead_time_ns", 40.0, Range::closed(0, 1e9), "dead time after each avalanche")
                .value();
        c.jitter_s =
            r.seconds("jitter_ns", 0.05, Range::closed(0, 1e3), "timing jitter (1 sigma)").value();
        c.crosstalk_probability = r.number("crosstalk_probability", 0.0, Range::closed(0, 0.2),
                                           "probability that an avalanche fires each 4-neighbour");
        c.afterpulse_probability = r.number("afterpulse_probability", 0.0, Range::closed(0, 0.5),
                                            "probability of an afterpulse per avalanche");
        c.afterpulse_delay_s = r.seconds("afterpulse_delay_ns", 100.0, Range::open_closed(0, 1e9),
                                         "mean afterpulse delay after re-arming (exponential)")
                                   .value();
        c.arming_delay_s = r.seconds("arming_delay_ns", 0.0, Range::closed(0, 1e9),
                                     "armed this long after the gate opens")
                               .value();
        c.accumulate_pulses =
            uint32_t(r.integer("accumulate_pulses", 0, Range::closed(0, 1e7),
                               "pulses per fire histogram for coincidence processing (0 = none)"));
        parse_calibration_method(
            r.choice(
                "calibration", "t0", {"t0", "none"},
                "range calibration: t0 (times from the emitted pulse's centroid) or none (raw)"),
            c.calibration);
        c.seed = uint64_t(r.integer("seed", 1, Range::closed(0, 9e18), "random seed"));
        c.expected_value =
            r.boolean("expected_value", false, "noiseless: write the expected fire probabilities");
        return c;
    }
    LinearConfig c;
    c.quantum_efficiency =
        r.number("quantum_efficiency", 0.8, Range::closed(0, 1), "quantum efficiency");
    c.dark_count_rate_hz = r.si("dark_count_rate_hz", 0.0, Range::closed(0, 1e12),
                                "primary dark electrons per second");
    c.gain = r.number("gain", 50.0, Range::closed(1, 1e5), "mean APD gain M");
    c.excess_noise_k =
        r.number("excess_noise_k", 0.02, Range::closed(0, 1), "McIntyre ionisation ratio k");
    c.impulse_response_fwhm_s = r.seconds("impulse_response_fwhm_ns", 1.0, Range::closed(0, 1e4),
                                          "receiver impulse response FWHM (Gaussian)")
                                    .value();
    c.thermal_noise_electrons = r.number("thermal_noise_electrons", 150.0, Range::closed(0, 1e9),
                                         "amplifier noise per digitizer sample, electrons");
    c.sample_period_s =
        r.seconds("sample_period_ns", 0.5, Range::closed(1e-3, 1e6), "digitizer sample period")
            .value();
    c.adc_bits = int(
        r.integer("adc_bits", 12, Range::closed(0, 24), "digitizer bits (0 = no quantisation)"));
    c.adc_lsb_electrons = r.number("adc_lsb_electrons", 0.0, Range::closed(0, 1e12),
                                   "digitizer step in electrons (0 = thermal_noise_electrons / 4)");
    c.threshold_sigma = r.number("threshold_sigma", 5.0, Range::open_closed(0, 1e3),
                                 "threshold above baseline, in noise sigmas");
    std::vector<std::string> names;
    for (Discriminator d : kDiscriminators) names.push_back(discriminator_name(d));
    parse_discriminator(
        r.choice("discriminator", "constant_fraction", names, "timing discriminator"),
        c.discriminator);
    c.cfd_fraction = r.number("cfd_fraction", 0.5, Range::open(0, 1), "constant-fraction level");
    const bool interpolation_given = r.has("peak_interpolation");
    c.peak_gaussian =
        r.choice("peak_interpolation", "gaussian", {"gaussian", "parabolic"},
                 "peak: vertex through the top sample and its neighbours of the parabola "
                 "in log amplitude (gaussian) or in amplitude (parabolic)") == "gaussian";
    if (interpolation_given && c.discriminator != Discriminator::kPeak)
        r.fail("peak_interpolation", "is used only with \"discriminator\": \"peak\"");
    c.max_returns =
        uint32_t(r.integer("max_returns", 4, Range::closed(1, 255), "returns per pixel per pulse"));
    c.min_return_separation_s =
        r.seconds("min_return_separation_ns", 0.0, Range::closed(0, 1e6),
                  "dead zone after each return: no return starts sooner after it")
            .value();
    c.waveform_output = r.boolean("waveform_output", false, "write every digitised waveform");
    parse_calibration_method(r.choice("calibration", "t0_walk", {"t0_walk", "t0", "none"},
                                      "range calibration: T0 reference and amplitude walk table, "
                                      "T0 only, or none (raw times)"),
                             c.calibration);
    // Asked before the key is read (reading it records its default).
    const bool shots_given = r.has("calibration_shots");
    c.calibration_shots = uint32_t(r.integer("calibration_shots", 16384, Range::closed(1024, 1e7),
                                             "calibration-target shots behind the walk table"));
    if (c.calibration != CalibrationMethod::kT0Walk && shots_given)
        r.fail("calibration_shots",
               "is used only with \"calibration\": \"t0_walk\" (the walk table's shots)");
    c.seed = uint64_t(r.integer("seed", 1, Range::closed(0, 9e18), "random seed"));
    c.expected_value =
        r.boolean("expected_value", false, "noiseless: no Poisson, gain or amplifier noise");
    return c;
}

const char* mode_name(const DetectorConfig& c) {
    return std::holds_alternative<GeigerConfig>(c) ? "geiger" : "linear";
}

}  // namespace photongate::detect
