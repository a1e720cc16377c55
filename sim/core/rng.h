// Counter-based random numbers: Philox4x32-10 (Salmon et al., "Parallel random numbers: as easy
// as 1, 2, 3", SC 2011). A generator is a pure function of (seed, pulse index, stream, item), so
// a photon's path, a pixel's sub-sample jitter or a detector's draws do not depend on which
// thread runs them or in which order: cubes are byte-identical for any thread or rank count.
#pragma once

#include <array>
#include <cstdint>

namespace photongate {

// Stream ids: one per independent consumer of randomness. Never reuse a value for two purposes.
enum class RngStream : uint32_t {
    kEmitter = 1,       // photon launch position and direction
    kScatter = 2,       // BRDF sampling and Russian roulette
    kPixelJitter = 3,   // stratified sub-pixel sample offsets
    kPlatform = 4,      // platform jitter, navigation errors
    kDetector = 5,      // detector noise
    kMedium = 6,        // free-path sampling in media
    kCalibration = 7,   // receiver calibration shots (detect/range_calibration.h)
    kDirectSource = 8,  // emission points on the exit aperture for direct-return samples
};

// Philox4x32-10 block function.
inline std::array<uint32_t, 4> philox4x32(std::array<uint32_t, 4> ctr,
                                          std::array<uint32_t, 2> key) {
    constexpr uint32_t kM0 = 0xD2511F53u, kM1 = 0xCD9E8D57u;
    constexpr uint32_t kW0 = 0x9E3779B9u, kW1 = 0xBB67AE85u;
    for (int round = 0; round < 10; ++round) {
        const uint64_t p0 = uint64_t{kM0} * ctr[0];
        const uint64_t p1 = uint64_t{kM1} * ctr[2];
        ctr = {uint32_t(p1 >> 32) ^ ctr[1] ^ key[0], uint32_t(p1),
               uint32_t(p0 >> 32) ^ ctr[3] ^ key[1], uint32_t(p0)};
        key[0] += kW0;
        key[1] += kW1;
    }
    return ctr;
}

// A sequence of uniform draws for one item (photon, pixel, ...) of one stream of one pulse.
// Not thread-safe (each thread makes its own; they are cheap: a few words of state).
class Rng {
  public:
    Rng(uint64_t seed, uint64_t pulse, RngStream stream, uint64_t item)
        : key_{uint32_t(seed), uint32_t(seed >> 32) ^ (uint32_t(stream) * 0x85EBCA6Bu)},
          item_lo_(uint32_t(item)),
          item_hi_(uint32_t(item >> 32) ^ (uint32_t(pulse >> 32) * 0xC2B2AE35u)),
          pulse_lo_(uint32_t(pulse)) {}

    uint32_t next_u32() {
        if (used_ == 4) refill();
        return block_[used_++];
    }
    // Uniform in [0, 1) with 24 random bits: exactly representable as float.
    float uniform_float() { return float(next_u32() >> 8) * 0x1.0p-24f; }
    // Uniform in [0, 1) with 53 random bits.
    double uniform() {
        const uint64_t hi = next_u32() >> 5, lo = next_u32() >> 6;
        return double(hi * 67108864ull + lo) * 0x1.0p-53;
    }
    // Uniform in (0, 1]: safe for log().
    double uniform_open0() { return 1.0 - uniform(); }

  private:
    void refill() {
        block_ = philox4x32({counter_++, item_lo_, item_hi_, pulse_lo_}, key_);
        used_ = 0;
    }
    std::array<uint32_t, 2> key_;
    uint32_t item_lo_, item_hi_, pulse_lo_;
    uint32_t counter_ = 0;
    std::array<uint32_t, 4> block_{};
    int used_ = 4;
};

}  // namespace photongate
