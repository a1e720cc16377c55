// Random processes of time that are pure functions of t (no state carried from pulse to pulse),
// so poses, jitter and navigation errors do not depend on thread or pulse order.
//
// Correlated noise is spectral synthesis: x(t) = σ·√(2/K)·Σ_k cos(2π·f_k·t + φ_k), K = 64
// components with random phases and frequencies drawn from the process's spectrum (a
// first-order Gauss–Markov process with correlation time τ: Lorentzian, f = tan(πu/2)/(2πτ);
// band-limited: uniform in [f_lo, f_hi]). Its variance over a long window is σ² (each cosine
// holds σ²/K). White noise (independent per pulse) is keyed by the pulse index instead.
#pragma once

#include <array>
#include <cstdint>

#include "sim/core/rng.h"

namespace photongate::sim {

class SpectralNoise {
  public:
    static constexpr int kComponents = 64;
    enum class Spectrum { kGaussMarkov, kBandLimited };

    SpectralNoise() = default;
    // `channel` separates independent processes with the same seed (axes, sensors).
    SpectralNoise(double sigma, Spectrum spectrum, double param_a, double param_b, uint64_t seed,
                  uint32_t channel);
    double operator()(double t_s) const;
    double sigma() const { return sigma_; }

  private:
    double sigma_ = 0.0;
    std::array<double, kComponents> freq_hz_{}, phase_rad_{};
};

// Zero-mean Gaussian per pulse: N(0, σ²) from (seed, pulse, channel).
double white_noise(double sigma, uint64_t seed, uint64_t pulse, uint32_t channel);

}  // namespace photongate::sim
