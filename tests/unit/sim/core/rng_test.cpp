#include "sim/core/rng.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

namespace photongate {
namespace {

constexpr uint64_t kSeed = 20240611;

std::vector<uint32_t> first_words(Rng r, int n) {
    std::vector<uint32_t> out;
    for (int i = 0; i < n; ++i) out.push_back(r.next_u32());
    return out;
}

// Two independent generators agree on all of 16 words with probability 2^-512: "different" is
// checked as "not identical", and as having no more coincident words than chance allows.
void expect_independent(const Rng& a, const Rng& b) {
    const auto wa = first_words(a, 16), wb = first_words(b, 16);
    EXPECT_NE(wa, wb);
    int same = 0;
    for (size_t i = 0; i < wa.size(); ++i) same += wa[i] == wb[i];
    EXPECT_LE(same, 1);  // P(any of 16 words equal) ≈ 16·2^-32
}

TEST(Rng, SameKeyGivesSameSequence) {
    Rng a(kSeed, 17, RngStream::kScatter, 123456789);
    Rng b(kSeed, 17, RngStream::kScatter, 123456789);
    for (int i = 0; i < 10000; ++i) ASSERT_EQ(a.next_u32(), b.next_u32()) << "draw " << i;
    Rng c(kSeed, 17, RngStream::kScatter, 123456789);
    Rng d(kSeed, 17, RngStream::kScatter, 123456789);
    for (int i = 0; i < 1000; ++i) ASSERT_EQ(c.uniform(), d.uniform()) << "draw " << i;
}

TEST(Rng, CopyContinuesTheSameSequence) {
    Rng a(kSeed, 3, RngStream::kEmitter, 9);
    for (int i = 0; i < 5; ++i) a.next_u32();  // part-way through a block
    Rng b = a;
    for (int i = 0; i < 100; ++i) ASSERT_EQ(a.next_u32(), b.next_u32());
}

TEST(Rng, DifferentPulseGivesDifferentSequence) {
    const Rng base(kSeed, 0, RngStream::kEmitter, 0);
    expect_independent(base, Rng(kSeed, 1, RngStream::kEmitter, 0));
    expect_independent(base,
                       Rng(kSeed, uint64_t{1} << 32, RngStream::kEmitter, 0));  // high bits count
}

TEST(Rng, DifferentStreamGivesDifferentSequence) {
    const Rng base(kSeed, 5, RngStream::kEmitter, 7);
    for (RngStream s : {RngStream::kScatter, RngStream::kPixelJitter, RngStream::kPlatform,
                        RngStream::kDetector, RngStream::kMedium})
        expect_independent(base, Rng(kSeed, 5, s, 7));
}

TEST(Rng, DifferentItemGivesDifferentSequence) {
    const Rng base(kSeed, 5, RngStream::kScatter, 0);
    expect_independent(base, Rng(kSeed, 5, RngStream::kScatter, 1));
    expect_independent(base,
                       Rng(kSeed, 5, RngStream::kScatter, uint64_t{1} << 32));  // high bits count
}

TEST(Rng, DifferentSeedGivesDifferentSequence) {
    const Rng base(kSeed, 5, RngStream::kScatter, 0);
    expect_independent(base, Rng(kSeed + 1, 5, RngStream::kScatter, 0));
    expect_independent(base, Rng(kSeed + (uint64_t{1} << 32), 5, RngStream::kScatter, 0));
}

TEST(Rng, PhiloxMatchesPublishedKnownAnswer) {
    // Random123 tests/kat_vectors, the three "philox4x32 10" lines (ctr, key → output).
    const std::array<uint32_t, 4> out = philox4x32(
        {0xffffffffu, 0xffffffffu, 0xffffffffu, 0xffffffffu}, {0xffffffffu, 0xffffffffu});
    EXPECT_EQ(out, (std::array<uint32_t, 4>{0x408f276du, 0x41c83b0eu, 0xa20bc7c6u, 0x6d5451fdu}));
    const std::array<uint32_t, 4> zero = philox4x32({0, 0, 0, 0}, {0, 0});
    EXPECT_EQ(zero, (std::array<uint32_t, 4>{0x6627e8d5u, 0xe169c58du, 0xbc57ac4cu, 0x9b00dbd8u}));
    const std::array<uint32_t, 4> pi = philox4x32(
        {0x243f6a88u, 0x85a308d3u, 0x13198a2eu, 0x03707344u}, {0xa4093822u, 0x299f31d0u});
    EXPECT_EQ(pi, (std::array<uint32_t, 4>{0xd16cfe09u, 0x94fdccebu, 0x5001e420u, 0x24126ea1u}));
}

TEST(Rng, UniformLiesInHalfOpenUnitInterval) {
    Rng r(kSeed, 1, RngStream::kDetector, 2);
    bool fine_bits = false;
    for (int i = 0; i < 1000000; ++i) {
        const double u = r.uniform();
        ASSERT_GE(u, 0.0);
        ASSERT_LT(u, 1.0);
        // 53-bit resolution: some draws are not multiples of 2^-32.
        if (std::ldexp(u, 32) != std::floor(std::ldexp(u, 32))) fine_bits = true;
    }
    EXPECT_TRUE(fine_bits);
    Rng o(kSeed, 1, RngStream::kDetector, 3);
    for (int i = 0; i < 100000; ++i) {
        const double u = o.uniform_open0();
        ASSERT_GT(u, 0.0);
        ASSERT_LE(u, 1.0);
    }
}

TEST(Rng, UniformMeanAndVarianceMatchTheory) {
    constexpr int kN = 1000000;
    Rng r(kSeed, 42, RngStream::kScatter, 7);
    double sum = 0, sum2 = 0;
    for (int i = 0; i < kN; ++i) {
        const double u = r.uniform();
        sum += u;
        sum2 += u * u;
    }
    const double mean = sum / kN;
    const double var = sum2 / kN - mean * mean;
    // k = 5. Mean: σ = √(Var(U)/N) = √(1/12/N). Sample variance: σ = √((μ4 − σ⁴)/N) with
    // μ4 = 1/80 and σ⁴ = 1/144 for U(0, 1), i.e. √(1/(180 N)).
    constexpr double k = 5.0;
    EXPECT_NEAR(mean, 0.5, k * std::sqrt(1.0 / 12.0 / kN));
    EXPECT_NEAR(var, 1.0 / 12.0, k * std::sqrt(1.0 / 180.0 / kN));
}

TEST(Rng, UniformPassesChiSquareOver64Bins) {
    constexpr int kBins = 64, kN = 1000000;
    std::array<int, kBins> counts{};
    Rng r(kSeed, 9, RngStream::kPixelJitter, 11);
    for (int i = 0; i < kN; ++i) ++counts[size_t(r.uniform() * kBins)];
    const double expected = double(kN) / kBins;
    double chi2 = 0;
    for (int c : counts) chi2 += (c - expected) * (c - expected) / expected;
    // Upper critical value of χ² with 63 degrees of freedom at p = 1e-4 (Q(31.5, x/2) = 1e-4).
    EXPECT_LT(chi2, 113.5);
}

TEST(Rng, NeighbouringItemsAreUncorrelated) {
    constexpr int kN = 200000;
    double sxy = 0, sx = 0, sy = 0, sxx = 0, syy = 0;
    for (int i = 0; i < kN; ++i) {
        const double x = Rng(kSeed, 0, RngStream::kEmitter, uint64_t(i)).uniform();
        const double y = Rng(kSeed, 0, RngStream::kEmitter, uint64_t(i) + 1).uniform();
        sx += x, sy += y, sxy += x * y, sxx += x * x, syy += y * y;
    }
    const double cov = sxy / kN - (sx / kN) * (sy / kN);
    const double corr =
        cov / std::sqrt((sxx / kN - sx * sx / kN / kN) * (syy / kN - sy * sy / kN / kN));
    // Pearson correlation of independent samples: σ ≈ 1/√N; k = 5.
    EXPECT_NEAR(corr, 0.0, 5.0 / std::sqrt(double(kN)));
}

TEST(Rng, UniformFloatNeverReturnsOne) {
    // 2^24 draws: the top float bucket [1 − 2^-24, 1) alone is hit with probability 1 − 1/e, and
    // the largest draw is below 1 − 2^-20 with probability (1 − 2^-20)^(2^24) = e^-16.
    Rng r(kSeed, 2, RngStream::kPlatform, 5);
    float largest = 0.0f;
    for (int i = 0; i < (1 << 24); ++i) {
        const float u = r.uniform_float();
        ASSERT_GE(u, 0.0f);
        ASSERT_LT(u, 1.0f);
        largest = std::max(largest, u);
    }
    EXPECT_GE(largest, 1.0f - 0x1.0p-20f);
}

}  // namespace
}  // namespace photongate
