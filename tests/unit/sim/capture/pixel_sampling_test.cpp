// The pixel sample densities (sim/capture/pixel_sampling.h) and the beam's angular density
// (sim/scanner/beam.h) the direct solver relies on.
#include "sim/capture/pixel_sampling.h"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>

#include "sim/core/rng.h"
#include "sim/core/units.h"
#include "sim/scanner/beam.h"

namespace photongate::sim {
namespace {

TEST(NormalCdfInverse, RoundTripsToFullPrecisionIncludingTheTails) {
    for (double p : {1e-300, 1e-200, 1e-50, 1e-12, 1e-6, 0.001, 0.02, 0.02425, 0.1, 0.3, 0.5, 0.7,
                     0.9, 0.97575, 0.99, 0.999999, 1 - 1e-12}) {
        const double x = normal_cdf_inverse(p);
        // The relative error on the smaller of p and 1 − p (the one that holds the information).
        if (p < 0.5) {
            EXPECT_NEAR(normal_cdf(x) / p, 1.0, 1e-13) << "p " << p;
        } else {
            EXPECT_NEAR((1.0 - normal_cdf(x)) / (1.0 - p), 1.0, 1e-10) << "p " << p;
        }
    }
    EXPECT_DOUBLE_EQ(normal_cdf_inverse(0.5), 0.0);
    EXPECT_NEAR(normal_cdf_inverse(0.975), 1.959963984540054, 1e-14);
}

// The draw at quantile ξ is the truncated law's ξ-quantile (its CDF there is ξ), and the density
// returned is the derivative of the CDF there (so 1/pdf is dx/dξ), on central, tail and far-tail
// intervals on both sides.
TEST(TruncatedNormal, DrawIsTheQuantileAndPdfIsItsDerivative) {
    struct Case {
        double a, b;
    };
    // CDF of the truncated law at x, from the side where the tail keeps its precision.
    auto cdf = [](double a, double b, double x) {
        if (a > 0) {
            const double qa = 0.5 * std::erfc(a / std::sqrt(2.0)),
                         qb = 0.5 * std::erfc(b / std::sqrt(2.0));
            return (qa - 0.5 * std::erfc(x / std::sqrt(2.0))) / (qa - qb);
        }
        return (normal_cdf(x) - normal_cdf(a)) / (normal_cdf(b) - normal_cdf(a));
    };
    for (Case c : {Case{-1.0, 1.0}, Case{-0.2, 3.0}, Case{2.0, 2.5}, Case{-9.0, -8.0},
                   Case{8.0, 8.7}, Case{30.0, 31.0}, Case{-37.0, -36.0}}) {
        for (double xi : {1e-6, 0.001, 0.1, 0.37, 0.5, 0.8, 0.999, 1 - 1e-6}) {
            const TruncatedSample t = sample_truncated_normal(c.a, c.b, xi);
            ASSERT_GE(t.x, c.a);
            ASSERT_LE(t.x, c.b);
            EXPECT_NEAR(cdf(c.a, c.b, t.x), xi, 1e-9 * std::max(xi, 1e-3))
                << c.a << " " << c.b << " xi " << xi;
            const double h = 1e-3 * std::min(xi, 1 - xi);  // truncation O(1e-6), roundoff far below
            const double dxdxi = (sample_truncated_normal(c.a, c.b, xi + h).x -
                                  sample_truncated_normal(c.a, c.b, xi - h).x) /
                                 (2 * h);
            EXPECT_NEAR(dxdxi * t.pdf, 1.0, 1e-4) << c.a << " " << c.b << " xi " << xi;
        }
    }
    // Beyond ~37σ the mass underflows: uniform, with its density.
    const TruncatedSample u = sample_truncated_normal(-60.0, -59.0, 0.25);
    EXPECT_DOUBLE_EQ(u.x, -59.75);
    EXPECT_DOUBLE_EQ(u.pdf, 1.0);
}

TEST(TruncatedNormal, QuantilesAreMonotoneSoStrataStayDisjoint) {
    double prev = -1e300;
    for (int k = 0; k <= 1000; ++k) {
        const double x = sample_truncated_normal(-0.5, 4.0, std::min(k / 1000.0, 1.0 - 1e-16)).x;
        EXPECT_GE(x, prev);
        prev = x;
    }
}

TEST(AxisDensity, TablesAreValidDensitiesOnEveryPixelIncludingFarTails) {
    // 40 pixels of 50 µrad, a 0.225 mrad density centred off the array's middle: pixels from the
    // core to ~8σ out. Every table's 1/q integrates exactly to the pixel width (the piecewise-
    // constant density is exact), and its coordinates stay inside the pixel, monotone.
    const double lo = -1.0e-3, step = 50e-6;
    const AxisDensity d(40, lo, step, 0.2e-3, 0.225e-3);
    for (uint32_t k = 0; k < 40; ++k) {
        double prev = -1e300, integral = 0;
        const int m = 4096;
        for (int i = 0; i < m; ++i) {
            double c, w;
            d.sample(k, (i + 0.5) / m, c, w);
            EXPECT_GE(c, lo + k * step - 1e-18);
            EXPECT_LE(c, lo + (k + 1) * step + 1e-18);
            EXPECT_GE(c, prev);
            prev = c;
            integral += w / m;
        }
        EXPECT_NEAR(integral, step, 1e-12 * step) << "pixel " << k;
    }
}

TEST(AxisDensity, BeamSamplesAreUnbiasedForAnOffCentreBeam) {
    // The integral of a Gaussian 0.6× the density's width, centred off the density's centre,
    // over one pixel: jittered strata give the exact integral in expectation; check the mean of
    // many independent estimates against the closed form within 5 standard errors.
    const double lo = -0.3e-3, hi = 0.3e-3, s = 0.15e-3, mu = 0.05e-3;
    const AxisDensity d(1, lo, hi - lo, 0.1e-3, 0.225e-3);
    auto g = [&](double x) { return std::exp(-0.5 * (x - mu) * (x - mu) / (s * s)); };
    const double exact =
        s * std::sqrt(2 * kPi) * (normal_cdf((hi - mu) / s) - normal_cdf((lo - mu) / s));
    const int n = 4, reps = 4000;
    double sum = 0, sum2 = 0;
    Rng rng(3, 0, RngStream::kPixelJitter, 0);
    for (int r = 0; r < reps; ++r) {
        double est = 0;
        for (int k = 0; k < n; ++k) {
            double c, w;
            d.sample(0, (k + rng.uniform()) / n, c, w);
            est += g(c) * w / n;
        }
        sum += est, sum2 += est * est;
    }
    const double mean = sum / reps, se = std::sqrt((sum2 / reps - mean * mean) / reps);
    EXPECT_NEAR(mean, exact, 5 * se + 1e-15);
    EXPECT_LT(se / exact, 2e-3);  // the check must have teeth
}

TEST(BeamPdf, IntegratesToTheBeamFractionOverATangentRectangle) {
    for (BeamProfile profile : {BeamProfile::kGaussian, BeamProfile::kTopHat}) {
        const double div = 0.5e-3;
        const double x0 = -0.2e-3, x1 = 0.7e-3, y0 = -1.5e-3, y1 = 0.1e-3;
        const int n = 800;
        double sum = 0;
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) {
                const double x = x0 + (i + 0.5) * (x1 - x0) / n, y = y0 + (j + 0.5) * (y1 - y0) / n;
                const double q = 1 + x * x + y * y;
                const double domega = (x1 - x0) / n * (y1 - y0) / n / (q * std::sqrt(q));
                sum += beam_pdf_solid_angle_src(profile, div, glm::normalize(glm::dvec3(x, y, 1))) *
                       domega;
            }
        const double frac = beam_fraction_in_rect(profile, div, x0, x1, y0, y1);
        // Midpoint rule on a smooth (Gaussian) or edge-cut (top-hat) integrand.
        EXPECT_NEAR(sum, frac, profile == BeamProfile::kGaussian ? 1e-6 : 3e-3) << int(profile);
    }
}

TEST(BeamPdf, MatchesTheSamplerTheShooterUses) {
    // Histogram of sampled directions in one tangent cell against the density there.
    const double div = 0.4e-3, cell = 0.1e-3;
    const int draws = 400000;
    Rng rng(9, 0, RngStream::kEmitter, 0);
    int inside = 0;
    for (int k = 0; k < draws; ++k) {
        const glm::dvec3 d =
            sample_beam_direction_src(BeamProfile::kGaussian, div, rng.uniform(), rng.uniform());
        const double x = d.x / d.z, y = d.y / d.z;
        inside += x > 0.1e-3 && x < 0.1e-3 + cell && y > -0.05e-3 && y < -0.05e-3 + cell;
    }
    const double expect = beam_fraction_in_rect(BeamProfile::kGaussian, div, 0.1e-3, 0.1e-3 + cell,
                                                -0.05e-3, -0.05e-3 + cell);
    const double p = double(inside) / draws;
    EXPECT_NEAR(p, expect, 5 * std::sqrt(expect * (1 - expect) / draws));
    EXPECT_EQ(beam_pdf_solid_angle_src(BeamProfile::kGaussian, div, glm::dvec3(0, 0, -1)), 0.0);
    EXPECT_EQ(beam_pdf_solid_angle_src(BeamProfile::kTopHat, div,
                                       glm::normalize(glm::dvec3(2 * div, 0, 1))),
              0.0);
}

}  // namespace
}  // namespace photongate::sim
