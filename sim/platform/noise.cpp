#include "sim/platform/noise.h"

#include <cmath>

#include "sim/core/sampling.h"
#include "sim/core/units.h"

namespace photongate::sim {

SpectralNoise::SpectralNoise(double sigma, Spectrum spectrum, double a, double b, uint64_t seed,
                             uint32_t channel)
    : sigma_(sigma) {
    Rng rng(seed, 0, RngStream::kPlatform, 0x100000000ull + channel);
    for (int k = 0; k < kComponents; ++k) {
        const double u = rng.uniform();
        freq_hz_[k] = spectrum == Spectrum::kGaussMarkov ? std::tan(0.5 * kPi * u) / (2.0 * kPi * a)
                                                         : a + (b - a) * u;
        phase_rad_[k] = 2.0 * kPi * rng.uniform();
    }
}

double SpectralNoise::operator()(double t) const {
    if (sigma_ == 0.0) return 0.0;
    double s = 0.0;
    for (int k = 0; k < kComponents; ++k)
        s += std::cos(2.0 * kPi * freq_hz_[k] * t + phase_rad_[k]);
    return sigma_ * std::sqrt(2.0 / kComponents) * s;
}

double white_noise(double sigma, uint64_t seed, uint64_t pulse, uint32_t channel) {
    if (sigma == 0.0) return 0.0;
    Rng rng(seed, pulse, RngStream::kPlatform, channel);
    // Box–Muller, one of the pair (draws in a fixed order: the same value on every compiler).
    const double u1 = rng.uniform_open0();
    const double u2 = rng.uniform();
    const NormalPolar n = box_muller(u1, u2);
    return sigma * n.radius * std::cos(n.angle);
}

}  // namespace photongate::sim
