// WeightedMoments (sim/core/moments.h) against a two-pass reference in long double, on the case
// that defeats the textbook Σw·x² − W·mean²: a million spaceborne returns 3.3 ms after emission
// whose spread is picoseconds.
#include "sim/core/moments.h"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace photongate {
namespace {

struct Group {
    double w, mean, var;
};

// Pooled mean and variance of the groups, two passes in long double.
std::pair<long double, long double> reference(const std::vector<Group>& g) {
    long double w = 0, wm = 0;
    for (const Group& x : g) w += x.w, wm += (long double)x.w * x.mean;
    const long double mean = wm / w;
    long double m2 = 0;
    for (const Group& x : g) {
        const long double d = x.mean - mean;
        m2 += (long double)x.w * ((long double)x.var + d * d);
    }
    return {mean, m2 / w};
}

TEST(WeightedMoments, MillionPulsesFarFromEmissionKeepTheirPicosecondSpread) {
    std::mt19937_64 gen(5);
    std::normal_distribution<double> jitter(0.0, 8e-12);           // pulse-to-pulse, s
    std::uniform_real_distribution<double> weight(1e-3, 2.0);      // photons a pulse
    std::uniform_real_distribution<double> within(3e-12, 12e-12);  // each return's own spread
    std::vector<Group> g(1000000);
    for (Group& x : g) {
        const double sd = within(gen);
        x = {weight(gen), 3.3356e-3 + jitter(gen), sd * sd};
    }
    WeightedMoments m;
    double naive_w = 0, naive_wt = 0, naive_wtt = 0;
    for (const Group& x : g) {
        m.merge(x.w, x.mean, x.var);
        naive_w += x.w, naive_wt += x.w * x.mean, naive_wtt += x.w * (x.var + x.mean * x.mean);
    }
    const auto [mean, var] = reference(g);
    const double sd = std::sqrt(double(var));
    ASSERT_GT(sd, 8e-12);
    // Each update rounds the mean by at most half an ulp of 3.3 ms (2.2e-19 s): over a million
    // of them a random walk of ~2.2e-16 s, so 1e-15 s is ~8σ. Each difference from the mean
    // then carries ≤ 1 ulp (4.3e-19 s), 4e-8 of a 10 ps spread, in random directions: the
    // pooled spread within 1e-7 of itself.
    EXPECT_NEAR(m.mean(), double(mean), 1e-15);
    EXPECT_NEAR(m.std_dev(), sd, 1e-7 * sd);
    EXPECT_NEAR(m.weight(), double(g.size()) * 1.0005, 2e-3 * double(g.size()));
    // What the textbook formula makes of it: the variance is below its rounding (so the test
    // exercises the case it is meant for).
    const double naive_mean = naive_wt / naive_w;
    const double naive_var = naive_wtt / naive_w - naive_mean * naive_mean;
    EXPECT_GT(std::abs(naive_var - double(var)), 0.1 * double(var));
}

TEST(WeightedMoments, SamplesAndGroupsAgreeAndEmptyIsZero) {
    WeightedMoments empty;
    EXPECT_EQ(empty.weight(), 0.0);
    EXPECT_EQ(empty.variance(), 0.0);
    empty.merge(0.0, 5.0, 1.0);  // no weight: nothing
    EXPECT_EQ(empty.mean(), 0.0);
    // {1, 2, 4} with weights {1, 1, 2}: mean 2.75, variance (3.0625 + 0.5625 + 2·1.5625)/4.
    WeightedMoments a, b, c;
    a.add(1.0), a.add(2.0), a.add(4.0, 2.0);
    b.add(1.0), b.add(2.0);
    c.add(4.0, 2.0);
    b.merge(c);
    for (const WeightedMoments* m : {&a, &b}) {
        EXPECT_DOUBLE_EQ(m->weight(), 4.0);
        EXPECT_DOUBLE_EQ(m->mean(), 2.75);
        EXPECT_DOUBLE_EQ(m->variance(), (3.0625 + 0.5625 + 2 * 1.5625) / 4);
    }
}

}  // namespace
}  // namespace photongate
