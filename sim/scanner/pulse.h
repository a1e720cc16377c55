// Temporal shape of the laser pulse, relative to the pulse's emission time (the peak of the
// profile, t = 0). The shape is never sampled per photon: the capture integrates it over each
// gate bin (CDF differences), so returns are exact fractional counts. A closed family.
#pragma once

#include <variant>
#include <vector>

#include "sim/core/config.h"

namespace photongate::sim {

// Gaussian power profile with standard deviation sigma (FWHM = 2√(2 ln 2)·σ).
struct GaussianPulse {
    double sigma_s = 0.0;
};
// sech²(t/τ) power profile (FWHM = 2·ln(1+√2)·τ ≈ 1.7627·τ), mode-locked and Q-switched lasers.
struct Sech2Pulse {
    double tau_s = 0.0;
};
// A user table of power samples, linear between samples, zero outside; t = 0 at the maximum.
struct TablePulse {
    std::vector<double> t_s;    // increasing, shifted so the peak sample is at 0
    std::vector<double> cdf;    // normalised cumulative energy at each t_s
    std::vector<double> power;  // normalised so the total energy is 1
};

using PulseShape = std::variant<GaussianPulse, Sech2Pulse, TablePulse>;

class PulseProfile {
  public:
    PulseProfile() = default;
    explicit PulseProfile(PulseShape shape);
    // Fraction of the pulse energy emitted before dt (relative to the peak).
    double cdf(double dt_s) const;
    // An interval outside which the profile holds less than 1e-15 of its energy on each side.
    double support_lo_s() const { return lo_; }
    double support_hi_s() const { return hi_; }
    double mean_s() const { return mean_; }
    double stddev_s() const { return stddev_; }
    double fwhm_s() const { return fwhm_; }
    const char* name() const;
    const PulseShape& shape() const { return shape_; }

  private:
    PulseShape shape_;
    double lo_ = 0, hi_ = 0, mean_ = 0, stddev_ = 0, fwhm_ = 0;
};

// The profile's cumulative energy at kPulseCdfSamples equally spaced times spanning the part
// where it rises from 1e-12 to 1 − 1e-12 (for the cube's @pulse_cdf_t_s, @pulse_cdf).
inline constexpr int kPulseCdfSamples = 2049;
void tabulate_pulse_cdf(const PulseProfile& pulse, std::vector<double>& t_s,
                        std::vector<double>& cdf);

// Reads pulse_shape, pulse_fwhm_ns and pulse_table from the source section.
PulseProfile read_pulse_profile(ConfigReader& source);

}  // namespace photongate::sim
