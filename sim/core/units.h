// SI quantities with their unit in the type. Everything inside photongate is SI (m, s, rad, J, W,
// photons as real-valued expected counts); non-SI units appear only in config keys and file
// attributes and are converted once, by the config reader (config.h).
#pragma once

#include <cmath>
#include <compare>

namespace photongate {

inline constexpr double kSpeedOfLight_mps = 299792458.0;
inline constexpr double kPlanck_js = 6.62607015e-34;
inline constexpr double kPi = 3.14159265358979323846;
// FWHM of a Gaussian per standard deviation, 2√(2 ln 2).
inline constexpr double kFwhmPerSigma = 2.3548200450309493;

// A double tagged with its unit. Explicit construction, same-unit arithmetic, scaling by a
// plain number, and .value() to read the SI number back. Thread-safe (a value type).
template <class Tag>
class Quantity {
  public:
    constexpr Quantity() = default;
    constexpr explicit Quantity(double v) : v_(v) {}
    constexpr double value() const { return v_; }

    constexpr Quantity operator+(Quantity o) const { return Quantity{v_ + o.v_}; }
    constexpr Quantity operator-(Quantity o) const { return Quantity{v_ - o.v_}; }
    constexpr Quantity operator-() const { return Quantity{-v_}; }
    constexpr Quantity operator*(double s) const { return Quantity{v_ * s}; }
    constexpr Quantity operator/(double s) const { return Quantity{v_ / s}; }
    constexpr double operator/(Quantity o) const { return v_ / o.v_; }
    constexpr Quantity& operator+=(Quantity o) {
        v_ += o.v_;
        return *this;
    }
    constexpr Quantity& operator-=(Quantity o) {
        v_ -= o.v_;
        return *this;
    }
    constexpr auto operator<=>(const Quantity&) const = default;

  private:
    double v_ = 0.0;
};

template <class Tag>
constexpr Quantity<Tag> operator*(double s, Quantity<Tag> q) {
    return q * s;
}

using Seconds = Quantity<struct SecondsTag>;
using Meters = Quantity<struct MetersTag>;
using Radians = Quantity<struct RadiansTag>;
using Joules = Quantity<struct JoulesTag>;
using Photons = Quantity<struct PhotonsTag>;  // expected count (real); detections are integers

inline constexpr double kDegToRad = kPi / 180.0;
inline constexpr Radians radians_from_deg(double deg) {
    return Radians{deg * kDegToRad};
}
inline constexpr double deg_from_radians(Radians r) {
    return r.value() / kDegToRad;
}

// Co-axial time of flight ↔ range.
inline constexpr Meters range_from_round_trip(Seconds tof) {
    return Meters{0.5 * kSpeedOfLight_mps * tof.value()};
}
inline constexpr Seconds round_trip_from_range(Meters r) {
    return Seconds{2.0 * r.value() / kSpeedOfLight_mps};
}

// Photon energy h·c/λ.
inline constexpr Joules photon_energy(Meters wavelength) {
    return Joules{kPlanck_js * kSpeedOfLight_mps / wavelength.value()};
}

}  // namespace photongate
