#include "sim/scanner/pulse.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "sim/core/config.h"
#include "sim/core/error.h"
#include "sim/core/units.h"
#include "tests/support/test_support.h"

namespace photongate::sim {
namespace {

constexpr const char* kFile = "pulse_test.json";

// The source section of a scene, from its JSON text.
PulseProfile read_source_text(const std::string& source_json) {
    ConfigDocument doc =
        ConfigDocument::from_text(R"({"instrument": {"source": )" + source_json + "}}", kFile, "/");
    ConfigReader src = doc.root().child("instrument", "").child("source", "");
    PulseProfile p = read_pulse_profile(src);
    doc.finish();
    return p;
}

using photongate::test::config_error_of;

using photongate::test::expect_names_all;

// Power density from the CDF by central differences. Truncation error h²/6·|p'''|: with h a
// 1e-4 fraction of the width, about 1e-9 of the peak; round-off ε/h ≈ 1e-12 of the peak.
double density(const PulseProfile& p, double t, double h) {
    return (p.cdf(t + h) - p.cdf(t - h)) / (2 * h);
}

// Full width at half maximum of the CDF-derived density, by bisection on each side of the peak
// at t = 0 (to 1e-12 of the search span). Smooth shapes use h = 1e-4 width; a table has a kink
// at its peak, where the central difference errs by (s₁ + s₂)·h/4 (s the two leg slopes), so
// it uses h = 1e-7 width: 4e-8 of the peak, round-off still ~1e-9.
double numeric_fwhm(const PulseProfile& p, double width, double h_fraction = 1e-4) {
    const double h = h_fraction * width;
    const double half = density(p, 0.0, h) / 2;
    auto crossing = [&](double sign) {
        double in = 0.0, out = sign * 3 * width;
        for (int i = 0; i < 60; ++i) {
            const double mid = 0.5 * (in + out);
            (density(p, mid, h) > half ? in : out) = mid;
        }
        return 0.5 * (in + out);
    };
    return crossing(+1) - crossing(-1);
}

// Moments from CDF differences on a grid of step d: the midpoint rule adds d²/12 to the
// variance (Sheppard), which is subtracted; the rest of its error is O(d⁴).
struct Moments {
    double mean, var;
};
Moments numeric_moments(const PulseProfile& p, double lo, double hi, int n) {
    const double d = (hi - lo) / n;
    double m0 = 0, m1 = 0, m2 = 0;
    for (int i = 0; i < n; ++i) {
        const double a = lo + i * d, w = p.cdf(a + d) - p.cdf(a), t = a + d / 2;
        m0 += w, m1 += w * t, m2 += w * t * t;
    }
    const double mean = m1 / m0;
    return {mean, m2 / m0 - mean * mean - d * d / 12};
}

// ---- Gaussian ----

TEST(GaussianPulse, CdfIsHalfAtThePeak) {
    const PulseProfile p(GaussianPulse{0.4e-9});
    EXPECT_DOUBLE_EQ(p.cdf(0.0), 0.5);
    EXPECT_STREQ(p.name(), "gaussian");
}

TEST(GaussianPulse, CdfIsSymmetricAndMonotone) {
    const PulseProfile p(GaussianPulse{1e-9});
    double prev = 0.0;
    for (double t = -8e-9; t <= 8e-9; t += 1e-11) {
        EXPECT_NEAR(p.cdf(t) + p.cdf(-t), 1.0, 1e-15);
        EXPECT_GE(p.cdf(t), prev);
        prev = p.cdf(t);
    }
    EXPECT_NEAR(p.cdf(1e-9), 0.8413447460685429, 1e-15);  // Φ(1)
}

TEST(GaussianPulse, NumericFwhmMatchesTwoRootTwoLnTwoSigma) {
    const double sigma = 0.5e-9;
    const PulseProfile p(GaussianPulse{sigma});
    const double fwhm = 2 * std::sqrt(2 * std::log(2.0)) * sigma;
    EXPECT_NEAR(p.fwhm_s(), fwhm, 1e-12 * fwhm);
    // Density error ~1e-9 of the peak moves a half-max point by ~1e-9 of the width: tolerance 1e-6.
    EXPECT_NEAR(numeric_fwhm(p, sigma), fwhm, 1e-6 * fwhm);
}

TEST(GaussianPulse, MomentsAreZeroAndSigma) {
    const double sigma = 0.5e-9;
    const PulseProfile p(GaussianPulse{sigma});
    EXPECT_EQ(p.mean_s(), 0.0);
    EXPECT_DOUBLE_EQ(p.stddev_s(), sigma);
    // Grid step 1e-3 σ over ±10 σ: the O(d⁴) residual is ~1e-12 of σ²; tolerance 1e-9 σ².
    const Moments m = numeric_moments(p, -10 * sigma, 10 * sigma, 20000);
    EXPECT_NEAR(m.mean, 0.0, 1e-9 * sigma);
    EXPECT_NEAR(m.var, sigma * sigma, 1e-9 * sigma * sigma);
}

TEST(GaussianPulse, SupportLeavesBelow1e15OnEachSide) {
    const PulseProfile p(GaussianPulse{0.7e-9});
    EXPECT_LT(p.cdf(p.support_lo_s()), 1e-15);
    EXPECT_LT(1.0 - p.cdf(p.support_hi_s()), 1e-15);
    EXPECT_GT(p.cdf(p.support_hi_s()) - p.cdf(p.support_lo_s()), 1.0 - 1e-9);
    EXPECT_LT(p.support_lo_s(), 0.0);
    EXPECT_GT(p.support_hi_s(), 0.0);
}

// ---- sech² ----

TEST(Sech2Pulse, CdfIsHalfAtThePeak) {
    const PulseProfile p(Sech2Pulse{0.3e-9});
    EXPECT_DOUBLE_EQ(p.cdf(0.0), 0.5);
    EXPECT_STREQ(p.name(), "sech2");
}

TEST(Sech2Pulse, NumericFwhmMatchesTwoLnOnePlusRootTwoTau) {
    const double tau = 0.3e-9;
    const PulseProfile p(Sech2Pulse{tau});
    const double fwhm = 2 * std::log(1 + std::sqrt(2.0)) * tau;
    EXPECT_NEAR(p.fwhm_s(), fwhm, 1e-12 * fwhm);
    EXPECT_NEAR(numeric_fwhm(p, tau), fwhm, 1e-6 * fwhm);
}

TEST(Sech2Pulse, StddevIsTauPiOverRootTwelve) {
    const double tau = 0.3e-9;
    const PulseProfile p(Sech2Pulse{tau});
    const double sd = tau * kPi / std::sqrt(12.0);
    EXPECT_NEAR(p.stddev_s(), sd, 1e-12 * sd);
    EXPECT_EQ(p.mean_s(), 0.0);
    // ±40 τ leaves e^-80 in the tails; grid step 2e-3 τ; tolerance 1e-8 of the variance.
    const Moments m = numeric_moments(p, -40 * tau, 40 * tau, 40000);
    EXPECT_NEAR(m.mean, 0.0, 1e-9 * tau);
    EXPECT_NEAR(m.var, sd * sd, 1e-8 * sd * sd);
}

TEST(Sech2Pulse, SupportLeavesBelow1e15OnEachSide) {
    const PulseProfile p(Sech2Pulse{0.3e-9});
    EXPECT_LT(p.cdf(p.support_lo_s()), 1e-15);
    EXPECT_LT(1.0 - p.cdf(p.support_hi_s()), 1e-15);
    EXPECT_GT(p.cdf(p.support_hi_s()) - p.cdf(p.support_lo_s()), 1.0 - 1e-9);
}

// ---- from config ----

TEST(PulseConfig, GaussianFwhmInNanosecondsGivesSigma) {
    const PulseProfile p = read_source_text(R"({"pulse_shape": "gaussian", "pulse_fwhm_ns": 1.0})");
    ASSERT_TRUE(std::holds_alternative<GaussianPulse>(p.shape()));
    EXPECT_NEAR(std::get<GaussianPulse>(p.shape()).sigma_s, 1e-9 / 2.3548200450309493, 1e-24);
    EXPECT_NEAR(p.fwhm_s(), 1e-9, 1e-21);
}

TEST(PulseConfig, ShapeDefaultsToGaussian) {
    const PulseProfile p = read_source_text(R"({"pulse_fwhm_ns": 2.0})");
    EXPECT_STREQ(p.name(), "gaussian");
}

TEST(PulseConfig, Sech2FwhmInNanosecondsGivesTau) {
    const PulseProfile p =
        read_source_text(R"({"pulse_shape": "sech2", "pulse_fwhm_ns": 1.7627471740390861})");
    ASSERT_TRUE(std::holds_alternative<Sech2Pulse>(p.shape()));
    EXPECT_NEAR(std::get<Sech2Pulse>(p.shape()).tau_s, 1e-9, 1e-21);
}

TEST(PulseConfig, FwhmOutOfRangeNamesKeyValueAndRange) {
    const std::string msg = config_error_of([] { read_source_text(R"({"pulse_fwhm_ns": 0})"); });
    expect_names_all(msg, {kFile, "instrument.source.pulse_fwhm_ns = 0", "[0.001, 100000]", "ns"});
}

TEST(PulseConfig, MissingFwhmNamesKeyAndRange) {
    const std::string msg =
        config_error_of([] { read_source_text(R"({"pulse_shape": "sech2"})"); });
    expect_names_all(msg, {kFile, "instrument.source.pulse_fwhm_ns", "required key is missing",
                           "[0.001, 100000]"});
}

TEST(PulseConfig, UnknownShapeSuggestsTheNearest) {
    const std::string msg =
        config_error_of([] { read_source_text(R"({"pulse_shape": "sech", "pulse_fwhm_ns": 1})"); });
    expect_names_all(msg, {kFile, "instrument.source.pulse_shape = \"sech\"",
                           "\"gaussian\", \"sech2\", \"table\"", "did you mean \"sech2\"?"});
}

// ---- table ----

// A triangle rising from 0 at 0 ns to its peak at 1 ns and falling to 0 at 3 ns.
constexpr const char* kTriangle =
    R"({"pulse_shape": "table", "pulse_table": {"time_ns": [0, 1, 3], "power": [0, 5, 0]}})";

TEST(TablePulse, PeakSampleIsShiftedToTimeZero) {
    const PulseProfile p = read_source_text(kTriangle);
    ASSERT_TRUE(std::holds_alternative<TablePulse>(p.shape()));
    const TablePulse& t = std::get<TablePulse>(p.shape());
    ASSERT_EQ(t.t_s.size(), 3u);
    EXPECT_NEAR(t.t_s[0], -1e-9, 1e-24);
    EXPECT_EQ(t.t_s[1], 0.0);
    EXPECT_NEAR(t.t_s[2], 2e-9, 1e-24);
    EXPECT_NEAR(p.support_lo_s(), -1e-9, 1e-24);
    EXPECT_NEAR(p.support_hi_s(), 2e-9, 1e-24);
    // The CDF-derived density is largest at t = 0.
    const double h = 1e-13;
    const double peak = density(p, 0.0, h);
    for (double s = -0.99e-9; s < 1.99e-9; s += 0.01e-9) {
        if (std::abs(s) > 2 * h) {
            EXPECT_LT(density(p, s, h), peak) << s;
        }
    }
    EXPECT_STREQ(p.name(), "table");
}

TEST(TablePulse, CdfRisesMonotonicallyFromZeroToOne) {
    const PulseProfile p = read_source_text(
        R"({"pulse_shape": "table", "pulse_table": {"time_ns": [-2, -1, 0, 0.5, 4], "power": [1, 3, 2, 8, 0.5]}})");
    EXPECT_EQ(p.cdf(p.support_lo_s()), 0.0);
    EXPECT_EQ(p.cdf(p.support_lo_s() - 1e-9), 0.0);
    EXPECT_EQ(p.cdf(p.support_hi_s()), 1.0);
    EXPECT_EQ(p.cdf(p.support_hi_s() + 1e-9), 1.0);
    double prev = 0.0;
    const double lo = p.support_lo_s(), hi = p.support_hi_s();
    for (int i = 0; i <= 100000; ++i) {
        const double c = p.cdf(lo + (hi - lo) * i / 100000.0);
        ASSERT_GE(c, prev) << i;
        prev = c;
    }
    EXPECT_NEAR(prev, 1.0, 1e-15);
    // Continuous across every sample (the interpolant integrates exactly to the stored CDF).
    const TablePulse& t = std::get<TablePulse>(p.shape());
    for (size_t i = 1; i + 1 < t.t_s.size(); ++i) {
        const double e = 1e-9 * 1e-9;  // 1e-18 s
        EXPECT_NEAR(p.cdf(t.t_s[i] - e), t.cdf[i], 1e-8);
        EXPECT_NEAR(p.cdf(t.t_s[i] + e), t.cdf[i], 1e-8);
    }
}

TEST(TablePulse, TriangleHasAnalyticMoments) {
    const PulseProfile p = read_source_text(kTriangle);
    // Triangular distribution with a = −1, c = 0 (mode), b = 2 ns after the shift:
    // mean (a + b + c)/3 = 1/3 ns, variance (a² + b² + c² − ab − ac − bc)/18 = 7/18 ns².
    EXPECT_NEAR(p.mean_s(), 1e-9 / 3, 1e-12 * 1e-9);
    EXPECT_NEAR(p.stddev_s(), std::sqrt(7.0 / 18.0) * 1e-9, 1e-12 * 1e-9);
    // Energy before the peak: the rising leg holds 1/3 of the area.
    EXPECT_NEAR(p.cdf(0.0), 1.0 / 3.0, 1e-15);
    // Half maximum at −0.5 ns and 1 ns.
    EXPECT_NEAR(p.fwhm_s(), 1.5e-9, 1e-12 * 1e-9);
    EXPECT_NEAR(numeric_fwhm(p, 1e-9, 1e-7), 1.5e-9, 1e-6 * 1.5e-9);
    // Moments from the CDF agree with the closed forms.
    const Moments m = numeric_moments(p, -1e-9, 2e-9, 30000);
    EXPECT_NEAR(m.mean, 1e-9 / 3, 1e-9 * 1e-9);
    EXPECT_NEAR(m.var, 7.0 / 18.0 * 1e-18, 1e-8 * 1e-18);
}

TEST(TablePulse, PowerScaleDoesNotMatter) {
    const PulseProfile a = read_source_text(kTriangle);
    const PulseProfile b = read_source_text(
        R"({"pulse_shape": "table", "pulse_table": {"time_ns": [0, 1, 3], "power": [0, 0.001, 0]}})");
    for (double t = -1e-9; t <= 2e-9; t += 0.1e-9) EXPECT_NEAR(a.cdf(t), b.cdf(t), 1e-15);
}

TEST(TablePulse, MismatchedLengthsNameTheKey) {
    const std::string msg = config_error_of([] {
        read_source_text(
            R"({"pulse_shape": "table", "pulse_table": {"time_ns": [0, 1, 2], "power": [0, 1]}})");
    });
    expect_names_all(
        msg, {kFile, "instrument.source.pulse_table.power = [0,1]", "as many entries as time_ns"});
}

TEST(TablePulse, NonIncreasingTimesNameTheKey) {
    const std::string msg = config_error_of([] {
        read_source_text(
            R"({"pulse_shape": "table", "pulse_table": {"time_ns": [0, 1, 1], "power": [0, 1, 0]}})");
    });
    expect_names_all(
        msg, {kFile, "instrument.source.pulse_table.time_ns = [0,1,1]", "strictly increasing"});
}

TEST(TablePulse, AllZeroPowerNamesTheKey) {
    const std::string msg = config_error_of([] {
        read_source_text(
            R"({"pulse_shape": "table", "pulse_table": {"time_ns": [0, 1], "power": [0, 0]}})");
    });
    expect_names_all(msg, {kFile, "instrument.source.pulse_table.power = [0,0]", "positive entry"});
}

TEST(TablePulse, NegativePowerNamesKeyValueAndRange) {
    const std::string msg = config_error_of([] {
        read_source_text(
            R"({"pulse_shape": "table", "pulse_table": {"time_ns": [0, 1], "power": [1, -1]}})");
    });
    expect_names_all(msg, {kFile, "instrument.source.pulse_table.power = [1,-1]", "[0, inf"});
}

TEST(TablePulse, TimeOutOfRangeNamesKeyValueAndRange) {
    const std::string msg = config_error_of([] {
        read_source_text(
            R"({"pulse_shape": "table", "pulse_table": {"time_ns": [0, 2e6], "power": [1, 0]}})");
    });
    expect_names_all(msg, {kFile, "instrument.source.pulse_table.time_ns = [0,2000000",
                           "[-1e+06, 1e+06]", "ns"});
}

TEST(TablePulse, TooFewSamplesNameKeyAndCount) {
    const std::string msg = config_error_of([] {
        read_source_text(
            R"({"pulse_shape": "table", "pulse_table": {"time_ns": [0], "power": [1]}})");
    });
    expect_names_all(msg, {kFile, "instrument.source.pulse_table.time_ns = [0]", "at least 2"});
}

TEST(TablePulse, MissingTableNamesTheSection) {
    const std::string msg =
        config_error_of([] { read_source_text(R"({"pulse_shape": "table"})"); });
    expect_names_all(msg, {kFile, "instrument.source.pulse_table", "required section is missing"});
}

// An end sample above half maximum bounds the FWHM: for power [1, 0] over [0, 1] ns the
// density is above half its peak on [0, 0.5] ns.
TEST(TablePulse, FwhmCountsAnEdgeSampleAboveHalfMaximum) {
    const PulseProfile p = read_source_text(
        R"({"pulse_shape": "table", "pulse_table": {"time_ns": [0, 1], "power": [1, 0]}})");
    EXPECT_NEAR(p.fwhm_s(), 0.5e-9, 1e-12 * 1e-9);
}

}  // namespace
}  // namespace photongate::sim
