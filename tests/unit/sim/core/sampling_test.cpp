#include "sim/core/sampling.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "tests/support/test_support.h"

namespace photongate {
namespace {

using test::Moments;

double poisson_pmf(int64_t k, double lambda) {
    return std::exp(-lambda + double(k) * std::log(lambda) - std::lgamma(double(k) + 1));
}

// Pearson's χ² of counts[k] (k = k0 ..) against the Poisson pmf, cells merged from both ends
// until each expects ≥ 20; returns {χ², degrees of freedom}.
std::pair<double, int> poisson_chi_square(const std::vector<double>& counts, int64_t k0,
                                          double lambda, double n) {
    std::vector<double> obs, expct;
    double o = 0, e = 0;
    for (size_t i = 0; i < counts.size(); ++i) {
        o += counts[i];
        e += n * poisson_pmf(k0 + int64_t(i), lambda);
        if (e >= 20) obs.push_back(o), expct.push_back(e), o = e = 0;
    }
    // The rest (and everything outside the tabulated range) joins the last cell.
    double e_total = 0;
    for (double x : expct) e_total += x;
    if (obs.empty()) return {0, 0};
    obs.back() += o;
    expct.back() += n - e_total;
    double chi2 = 0;
    for (size_t i = 0; i < obs.size(); ++i)
        chi2 += (obs[i] - expct[i]) * (obs[i] - expct[i]) / expct[i];
    return {chi2, int(obs.size()) - 1};
}

TEST(Sampling, PoissonMatchesThePmfMeanAndVarianceAtEveryScale) {
    // Both methods (inversion below 10, PTRS from 10) and both sides of the switch; 5 SE on
    // mean and variance (SE(s²) = √((μ₄ − σ⁴)/N), μ₄ = λ(1 + 3λ)); χ² against the exact pmf with
    // df + 5√(2 df) (a 5σ bound of the χ² distribution: false failures ≲ 1e-5 per case).
    const double means[] = {0.02, 0.7, 3.0, 9.99, 10.0, 37.5, 1e3, 1e4, 1e8};
    const int n = 200000;
    for (double lambda : means) {
        Rng rng(7, 11, RngStream::kDetector, uint64_t(lambda * 1000));
        Moments m;
        const int64_t k0 = std::max<int64_t>(0, int64_t(lambda - 8 * std::sqrt(lambda)) - 1);
        const int64_t k1 = int64_t(lambda + 8 * std::sqrt(lambda)) + 10;
        std::vector<double> counts(size_t(k1 - k0), 0.0);
        for (int i = 0; i < n; ++i) {
            const int64_t k = poisson(rng, lambda);
            ASSERT_GE(k, 0);
            m.add(double(k));
            if (k >= k0 && k < k1) counts[size_t(k - k0)] += 1;
        }
        const double se_mean = std::sqrt(lambda / n);
        const double se_var = std::sqrt((lambda * (1 + 3 * lambda) - lambda * lambda) / n);
        EXPECT_NEAR(m.mean, lambda, 5 * se_mean) << lambda;
        EXPECT_NEAR(m.var(), lambda, 5 * se_var) << lambda;
        if (lambda <= 1e4) {  // the pmf is evaluated cell by cell; 1e8 would need 1e5 cells
            const auto [chi2, df] = poisson_chi_square(counts, k0, lambda, n);
            EXPECT_LT(chi2, df + 5 * std::sqrt(2.0 * df)) << lambda << " df " << df;
            std::printf("λ = %g: mean %.6g, var %.6g, χ² %.1f on %d df\n", lambda, m.mean, m.var(),
                        chi2, df);
        }
    }
    Rng rng(7, 11, RngStream::kDetector, 0);
    EXPECT_EQ(poisson(rng, 0.0), 0);
}

TEST(Sampling, ZeroTruncatedPoissonMatchesItsMeanAndVariance) {
    // E[N | N ≥ 1] = λ/(1 − e^−λ), E[N² | N ≥ 1] = λ(1 + λ)/(1 − e^−λ); 5 SE, SE(s²) from the
    // sample's fourth central moment.
    const double means[] = {1e-4, 0.1, 0.49, 0.99, 1.0, 4.0};
    const int n = 200000;
    for (double lambda : means) {
        Rng rng(3, 5, RngStream::kDetector, uint64_t(lambda * 1e4));
        std::vector<double> x(n);
        Moments m;
        for (int i = 0; i < n; ++i) {
            const int64_t k = zero_truncated_poisson(rng, lambda);
            ASSERT_GE(k, 1);
            x[size_t(i)] = double(k);
            m.add(double(k));
        }
        double m4 = 0;
        for (double v : x) m4 += std::pow(v - m.mean, 4) / n;
        const double p = -std::expm1(-lambda);
        const double mean = lambda / p;
        const double var = lambda * (1 + lambda) / p - mean * mean;
        EXPECT_NEAR(m.mean, mean, 5 * std::sqrt(var / n) + 1e-12) << lambda;
        EXPECT_NEAR(m.var(), var, 5 * std::sqrt(std::max(0.0, m4 - m.var() * m.var()) / n) + 1e-9)
            << lambda;
    }
}

TEST(Sampling, GammaMatchesItsMeanVarianceAndSkewnessAtEveryShape) {
    // Gamma(a, 1): mean a, variance a, third central moment 2a; μ₄ = 3a² + 6a. 5 SE each
    // (SE of the sample third moment ≈ √((μ₆ − μ₃²)/N), μ₆ = 15a³ + 130a² + 120a).
    const double shapes[] = {1.0 / 2.95, 0.9, 1.0, 2.5, 339.0, 1e6};
    const int n = 200000;
    for (double a : shapes) {
        Rng rng(9, 2, RngStream::kDetector, uint64_t(a * 100));
        std::vector<double> x(n);
        Moments m;
        for (int i = 0; i < n; ++i) {
            x[size_t(i)] = gamma(rng, a);
            ASSERT_GE(x[size_t(i)], 0.0);
            m.add(x[size_t(i)]);
        }
        double m3 = 0;
        for (double v : x) m3 += std::pow(v - a, 3) / n;
        EXPECT_NEAR(m.mean, a, 5 * std::sqrt(a / n)) << a;
        EXPECT_NEAR(m.var(), a, 5 * std::sqrt((3 * a * a + 6 * a - a * a) / n)) << a;
        const double mu6 = 15 * a * a * a + 130 * a * a + 120 * a;
        EXPECT_NEAR(m3, 2 * a, 5 * std::sqrt((mu6 - 4 * a * a) / n)) << a;
        std::printf("shape %g: mean %.6g, var %.6g, third moment %.6g\n", a, m.mean, m.var(), m3);
    }
}

TEST(Sampling, NormalMatchesMomentsAndTheZigguratTail) {
    // N(0, 1): mean 0, variance 1 (5 SE); P(|Z| > r) at the ziggurat's base-layer edge
    // r = 3.4426 (the tail algorithm) against 2Φ(−r), binomial 5 SE.
    const int n = 1000000;
    Rng rng(1, 2, RngStream::kDetector, 3);
    Moments m;
    const double r = 3.442619855899;
    int beyond = 0;
    for (int i = 0; i < n; ++i) {
        const double z = std_normal(rng);
        m.add(z);
        beyond += std::abs(z) > r;
    }
    EXPECT_NEAR(m.mean, 0, 5 / std::sqrt(double(n)));
    EXPECT_NEAR(m.var(), 1, 5 * std::sqrt(2.0 / n));
    const double p = std::erfc(r / std::sqrt(2.0));
    EXPECT_NEAR(double(beyond) / n, p, 5 * std::sqrt(p * (1 - p) / n));
}

TEST(Sampling, DrawsArePureFunctionsOfTheRngKey) {
    std::vector<double> a(64, 0.0), b(64, 0.0);
    Rng r1(5, 6, RngStream::kDetector, 7), r2(5, 6, RngStream::kDetector, 7);
    add_normal_noise(r1, 2.0, a);
    for (double& v : b) v += 2.0 * std_normal(r2);
    EXPECT_EQ(a, b);
    EXPECT_EQ(poisson(r1, 1234.5), poisson(r2, 1234.5));
    EXPECT_EQ(gamma(r1, 0.4), gamma(r2, 0.4));
}

}  // namespace
}  // namespace photongate
