// The automatic density filter's decision rule (products/denoise_auto.h): the Poisson tail, the
// minimum neighbour count for a target survival, and measured survival of synthetic uniform
// noise against the prediction.
#include "products/denoise_auto.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "products/point_cloud.h"
#include "sim/core/rng.h"
#include "sim/core/units.h"

namespace photongate::products {
namespace {

// P(Poisson(m) ≥ k) by the complement of the direct sum (fine away from the far tail).
double tail_direct(double m, int k) {
    double term = std::exp(-m), below = 0;
    for (int i = 0; i < k; ++i) below += term, term *= m / (i + 1);
    return 1 - below;
}

TEST(PoissonTail, MatchesTheDirectSumAndStaysAccurateInTheFarTail) {
    for (double m : {0.01, 0.3, 1.0, 4.5, 20.0})
        for (int k : {0, 1, 2, 5, 12})
            EXPECT_NEAR(poisson_tail(m, k), tail_direct(m, k), 1e-12) << m << " " << k;
    // Far tail: P(Poisson(0.01) ≥ 10) ≈ 0.01^10 e^-0.01 / 10! (next term 0.1 % of it).
    const double lead = std::pow(0.01, 10) * std::exp(-0.01) / 3628800.0;
    EXPECT_NEAR(poisson_tail(0.01, 10), lead * (1 + 0.01 / 11 + 1e-4 / 132), 1e-6 * lead);
}

TEST(MinNeighbors, IsTheSmallestCountMeetingTheTarget) {
    for (double mu : {0.0, 0.05, 0.7, 3.0, 25.0})
        for (double q : {0.0, 0.04})
            for (double target : {0.5, 0.05, 0.01, 1e-4}) {
                const int k = min_neighbors_for(mu, q, target);
                EXPECT_GE(k, 1);
                EXPECT_LE(noise_survival(mu, q, k), target);
                if (k > 1)
                    EXPECT_GT(noise_survival(mu, q, k - 1), target)
                        << mu << " " << q << " " << target;
            }
    // Every fire with exactly one partner (q = 1): the point's partner and each noise
    // neighbour's make N = 2·Poisson(μ) + 1, so P(N ≥ K) = P(Poisson(μ) ≥ ⌈(K − 1)/2⌉).
    for (int k = 1; k <= 10; ++k)
        EXPECT_NEAR(noise_survival(2.0, 1.0, k), poisson_tail(2.0, k / 2), 1e-13) << k;
}

TEST(MinNeighbors, UniformNoiseSurvivesWithThePredictedProbability) {
    // Poisson noise of density λ in a 40 m cube; r = 1.2 m gives λV = 3.6 expected neighbours,
    // the rule picks K for a 5 % target and interior points (a full sphere) survive with
    // P(Poisson(λV) ≥ K). Survivors share neighbours, so survival events come in groups of up
    // to K + 1: the tolerance is 5σ with σ² = (K + 1)·n·p(1 − p)/n².
    const double L = 40, lambda = 0.5, r = 1.2, target = 0.05;
    Rng rng(11, 0, RngStream::kDetector, 7);
    std::vector<glm::dvec3> pts;
    const size_t n = size_t(lambda * L * L * L);
    for (size_t i = 0; i < n; ++i)
        pts.push_back({L * rng.uniform(), L * rng.uniform(), L * rng.uniform()});
    const double mu = lambda * 4.0 / 3.0 * kPi * r * r * r;
    const int k = min_neighbors_for(mu, 0.0, target);
    const auto count = count_within(pts, pts, r);
    uint64_t interior = 0, kept = 0;
    for (size_t i = 0; i < n; ++i) {
        const glm::dvec3 q = pts[i];
        if (q.x < r || q.y < r || q.z < r || q.x > L - r || q.y > L - r || q.z > L - r) continue;
        ++interior, kept += count[i] >= uint32_t(k) + 1;
    }
    const double p = noise_survival(mu, 0.0, k);
    EXPECT_LE(p, target);
    const double se = std::sqrt((k + 1) * p * (1 - p) / interior);
    EXPECT_NEAR(double(kept) / interior, p, 5 * se) << "K " << k << " interior " << interior;
}

TEST(KthNearestDistance, CountsTheQueryItselfAndMatchesBruteForce) {
    Rng rng(11, 0, RngStream::kDetector, 8);
    std::vector<glm::dvec3> pts;
    for (int i = 0; i < 500; ++i)
        pts.push_back({10 * rng.uniform(), 10 * rng.uniform(), rng.uniform()});
    const auto d = kth_nearest_distance(pts, pts, 4);
    const auto c = count_within(pts, pts, 0.8);
    for (size_t i = 0; i < pts.size(); i += 37) {
        std::vector<double> all;
        size_t within = 0;
        for (const auto& q : pts)
            all.push_back(glm::length(q - pts[i])), within += glm::length(q - pts[i]) <= 0.8;
        std::sort(all.begin(), all.end());
        EXPECT_NEAR(d[i], all[3], 1e-5);  // float kd-tree
        EXPECT_EQ(c[i], within);
    }
}

}  // namespace
}  // namespace photongate::products
