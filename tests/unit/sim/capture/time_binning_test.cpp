#include "sim/capture/time_binning.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <vector>

#include "sim/core/units.h"

namespace photongate::sim {
namespace {

// The example scene's gate: 150 ns of 0.1 ns bins.
constexpr double kDelta = 1e-10;
constexpr uint32_t kBins = 1500;
const GateConfig kGate{GateConfig::Mode::kFixed, 0.0, kBins* kDelta, kDelta, kBins};

// Bins come out as float: each is rounded to within 2^-24 of itself, so any count-weighted sum
// is within 2^-24 (relative) of the exact one. The pulse support drops < 1e-15 on each side
// (pulse.h), and the quadratic split's negative outer weights can leave far-tail bins ~1e-12 of
// the peak below zero, which are stored as 0 (time_binning.h): 1e-11 covers both.
constexpr double kFloatRel = 0x1.0p-24;
constexpr double kTails = 1e-11;

struct Binned {
    bool any = false;
    uint32_t first = 0;
    std::vector<float> values;

    double sum() const {
        double s = 0;
        for (float v : values) s += v;
        return s;
    }
    // Count-weighted mean and variance of the bin-centre times (k + 1/2)·Δ.
    double mean() const {
        double s = 0, st = 0;
        for (size_t i = 0; i < values.size(); ++i) s += values[i], st += values[i] * centre(i);
        return st / s;
    }
    double variance() const {
        const double m = mean();
        double s = 0, s2 = 0;
        for (size_t i = 0; i < values.size(); ++i)
            s += values[i], s2 += values[i] * (centre(i) - m) * (centre(i) - m);
        return s2 / s;
    }
    double centre(size_t i) const { return (double(first + i) + 0.5) * kDelta; }
    double at(uint32_t k) const {
        return k >= first && k < first + values.size() ? values[k - first] : 0.0;
    }
};

struct Binner {
    explicit Binner(double sigma_s, const GateConfig& gate = kGate)
        : pulse(GaussianPulse{sigma_s}), kernel(pulse, gate), hist(&kernel) {}
    Binned bin() {
        Binned b;
        b.values.assign(3, -1.0f);  // stale content must be cleared
        b.any = hist.bin_and_clear(b.first, b.values);
        return b;
    }
    PulseProfile pulse;
    BinKernel kernel;
    ImpulseHistogram hist;
};

// Mean of a Gaussian binned at Δ: no polynomial (Sheppard) correction; the periodic aliasing
// term has amplitude ≤ (Δ/π)·exp(−2π²σ²/Δ²). Float bins add ≤ 2^-24 of the farthest bin-centre
// offset (the support, 8.1 σ, plus two bins), the tails and clipped bins ≤ 1e-11 of it.
double far_offset(double sigma) {
    return 8.1 * sigma + 2 * kDelta;
}
double mean_tol(double sigma) {
    return kDelta / kPi * std::exp(-2 * kPi * kPi * sigma * sigma / (kDelta * kDelta)) +
           (kFloatRel + kTails) * far_offset(sigma);
}
// Same for the variance: aliasing ≤ (Δ²/π²)·exp(−2π²σ²/Δ²)·(1 + 2·2π²σ²/Δ²), float ≤ 2·2^-24 of
// the largest squared offset (the weights and the normalisation).
double var_tol(double sigma) {
    const double a = 2 * kPi * kPi * sigma * sigma / (kDelta * kDelta);
    const double far = far_offset(sigma);
    return kDelta * kDelta / (kPi * kPi) * std::exp(-a) * (1 + 2 * a) +
           2 * (kFloatRel + kTails) * far * far;
}

TEST(BinKernel, NodeSpacingIsAtMostAQuarterOfBinAndSigma) {
    for (double sigma : {0.01e-10, 0.1e-10, 0.3e-10, 1e-10, 5e-10}) {
        const Binner b(sigma);
        const int s = b.kernel.oversample();
        EXPECT_GE(s, 4);
        EXPECT_LE(s, 64);
        EXPECT_DOUBLE_EQ(b.kernel.node_spacing_s(), kDelta / s);
        EXPECT_LE(b.kernel.node_spacing_s(), kDelta / 4 * (1 + 1e-15));
        if (s < 64) {
            EXPECT_LE(b.kernel.node_spacing_s(), sigma / 4 * (1 + 1e-12)) << sigma;
        }
        EXPECT_EQ(b.kernel.n_bins(), kBins);
    }
}

TEST(BinKernel, EachNodeResidueTelescopesToTheWholePulse) {
    // Σ_k K[k·S − j] = F(upper) − F(lower) over a node's reachable bins: all of the pulse but
    // its two tails (each < 1e-15), in double; summing ~100 terms adds ~1e-14. Tolerance 1e-12.
    for (double sigma : {0.3e-10, 1e-10, 2.5e-10}) {
        const Binner b(sigma);
        const BinKernel& k = b.kernel;
        const int s = k.oversample();
        for (int r = 0; r < s; ++r) {
            double sum = 0;
            for (int m = k.m_lo(); m <= k.m_hi(); ++m)
                if (((m % s) + s) % s == r) sum += k(m);
            EXPECT_NEAR(sum, 1.0, 1e-12) << "sigma " << sigma << " residue " << r;
        }
    }
}

TEST(ImpulseHistogram, SingleDepositSumsToItsCount) {
    for (double sigma : {0.3e-10, 1e-10, 2.5e-10}) {
        for (double tau : {20e-9, 50.0123e-9, 99.99e-9}) {
            Binner b(sigma);
            b.hist.deposit(tau, 3.0);
            const Binned out = b.bin();
            ASSERT_TRUE(out.any);
            EXPECT_NEAR(out.sum(), 3.0, 3.0 * (kFloatRel + kTails)) << sigma << " " << tau;
        }
    }
}

TEST(ImpulseHistogram, MeanBinCentreTimeIsTheArrivalTime) {
    for (double sigma : {1e-10, 1.7e-10, 2.5e-10}) {
        Binner b(sigma);
        const double node = b.kernel.node_spacing_s();
        // On a node, and a quarter, half and 0.9 of the way to the next one.
        for (double frac : {0.0, 0.25, 0.5, 0.9}) {
            const double tau = (4000 + frac) * node;
            b.hist.deposit(tau, 1.0);
            const Binned out = b.bin();
            EXPECT_NEAR(out.mean(), tau, mean_tol(sigma)) << sigma << " " << frac;
        }
    }
}

TEST(ImpulseHistogram, VarianceIsSigmaSquaredPlusSheppard) {
    for (double sigma : {1e-10, 2.5e-10}) {
        Binner b(sigma);
        const double tau = 4000 * b.kernel.node_spacing_s();  // on a node: no split
        b.hist.deposit(tau, 1.0);
        const double expected = sigma * sigma + kDelta * kDelta / 12;
        const double var = b.bin().variance();
        EXPECT_NEAR(var, expected, 0.01 * expected);
        EXPECT_NEAR(var, expected, var_tol(sigma));
    }
}

TEST(ImpulseHistogram, QuadraticSplitKeepsTheVarianceAtAnyPhase) {
    // The three-node weights f(f−1)/2, 1 − f², f(f+1)/2 have mean f and second moment f²: the
    // split adds no variance (a linear split would add f(1 − f)·δ², 1.7% of σ² at σ = Δ, f = ½).
    for (double sigma : {1e-10, 2.5e-10}) {
        Binner b(sigma);
        const double node = b.kernel.node_spacing_s();
        for (double f : {0.25, 0.5, 0.75, 0.1}) {
            b.hist.deposit((4000 + f) * node, 1.0);
            const double expected = sigma * sigma + kDelta * kDelta / 12;
            EXPECT_NEAR(b.bin().variance(), expected, var_tol(sigma)) << sigma << " " << f;
        }
    }
}

TEST(ImpulseHistogram, NarrowPulseFallsInItsBin) {
    // σ = Δ/20: a deposit at the centre of bin 700 leaves erfc(10/√2)/1 ≈ 1.5e-23 outside it.
    Binner b(kDelta / 20);
    b.hist.deposit(700.5 * kDelta, 2.0);
    const Binned out = b.bin();
    EXPECT_NEAR(out.at(700), 2.0, 2.0 * (kFloatRel + kTails));
    EXPECT_NEAR(out.at(699) + out.at(701), 0.0, 1e-9);
}

TEST(ImpulseHistogram, PulseCentredOnABinIsSymmetric) {
    Binner b(1.3e-10);
    b.hist.deposit(600.5 * kDelta, 1.0);
    const Binned out = b.bin();
    for (uint32_t d = 1; d < 8; ++d) {
        EXPECT_NEAR(out.at(600 - d), out.at(600 + d), 2 * kFloatRel * out.at(600 + d) + 1e-15) << d;
        EXPECT_LT(out.at(600 + d), out.at(600 + d - 1));
    }
}

TEST(ImpulseHistogram, DepositAtGateEdgeLosesThePartOutside) {
    const double sigma = 1e-10;
    Binner b(sigma);
    const double n = 5.0;
    // Arrival at the gate start: the half of the pulse before it is lost.
    b.hist.deposit(0.0, n);
    Binned out = b.bin();
    EXPECT_EQ(out.first, 0u);
    EXPECT_NEAR(out.sum(), 0.5 * n, n * (kFloatRel + kTails));
    // Arrival one σ before the gate start: 1 − Φ(1) = 0.158655... remains.
    b.hist.deposit(-4 * b.kernel.node_spacing_s(), n);  // = −σ, on a node
    out = b.bin();
    EXPECT_NEAR(out.sum(), n * (1 - b.pulse.cdf(sigma)), n * (kFloatRel + kTails));
    // Arrival at the gate end: the later half is lost.
    b.hist.deposit(kBins * kDelta, n);
    out = b.bin();
    EXPECT_EQ(out.first + out.values.size(), size_t(kBins));
    EXPECT_NEAR(out.sum(), 0.5 * n, n * (kFloatRel + kTails));
}

TEST(ImpulseHistogram, OffNodeEdgeDepositLosesEachNodesOutsidePart) {
    // Between nodes, the deposit is the quadratic mix of the pulses of the nearest node j and its
    // neighbours, f = τ/δ − j: weights f(f−1)/2, 1 − f², f(f+1)/2 at j − 1, j, j + 1.
    const double sigma = 1e-10;
    Binner b(sigma);
    const double node = b.kernel.node_spacing_s(), f = 0.3;
    const double tau = (2 + f) * node;
    b.hist.deposit(tau, 1.0);
    auto inside = [&](double t) { return b.pulse.cdf(kBins * kDelta - t) - b.pulse.cdf(-t); };
    const double expected = 0.5 * f * (f - 1) * inside(1 * node) + (1 - f * f) * inside(2 * node) +
                            0.5 * f * (f + 1) * inside(3 * node);
    EXPECT_NEAR(b.bin().sum(), expected, kFloatRel + kTails);
}

TEST(ImpulseHistogram, TinyAndHugeCountsArePreserved) {
    Binner b(1e-10);
    b.hist.deposit(30e-9, 1e-6);
    EXPECT_NEAR(b.bin().sum(), 1e-6, 1e-6 * (kFloatRel + kTails));
    b.hist.deposit(30e-9, 1e6);
    EXPECT_NEAR(b.bin().sum(), 1e6, 1e6 * (kFloatRel + kTails));
    // Together, far apart in time: the small one is not swamped.
    b.hist.deposit(30e-9, 1e6);
    b.hist.deposit(120e-9, 1e-6);
    const Binned both = b.bin();
    double near_small = 0;
    for (uint32_t k = 1100; k < 1300; ++k) near_small += both.at(k);
    EXPECT_NEAR(near_small, 1e-6, 1e-6 * (kFloatRel + kTails));
    EXPECT_NEAR(both.sum(), 1e6 + 1e-6, 1e6 * (kFloatRel + kTails));
}

TEST(ImpulseHistogram, DepositsAddLinearly) {
    Binner b(1.5e-10);
    const std::vector<std::pair<double, double>> a = {{10e-9, 1.0}, {10.03e-9, 0.5}};
    const std::vector<std::pair<double, double>> c = {{10.11e-9, 2.0}};
    for (auto [t, n] : a) b.hist.deposit(t, n);
    const Binned ba = b.bin();
    for (auto [t, n] : c) b.hist.deposit(t, n);
    const Binned bc = b.bin();
    for (auto [t, n] : a) b.hist.deposit(t, n);
    for (auto [t, n] : c) b.hist.deposit(t, n);
    const Binned both = b.bin();
    for (uint32_t k = 80; k < 130; ++k) {
        const double sum = ba.at(k) + bc.at(k);
        EXPECT_NEAR(both.at(k), sum, 2 * kFloatRel * sum + 1e-30) << k;
    }
}

TEST(ImpulseHistogram, UnreachableDepositsAreIgnored) {
    Binner b(1e-10);
    const double hi = b.pulse.support_hi_s(), lo = b.pulse.support_lo_s();
    const double node = b.kernel.node_spacing_s();
    for (double tau :
         {-1.0, -hi - 5 * node, kBins * kDelta - lo + 5 * node, 1.0,
          std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
          -std::numeric_limits<double>::infinity()}) {
        b.hist.deposit(tau, 1.0);
        EXPECT_TRUE(b.hist.empty()) << tau;
        const Binned out = b.bin();
        EXPECT_FALSE(out.any) << tau;
        EXPECT_TRUE(out.values.empty()) << tau;
    }
}

TEST(ImpulseHistogram, BinAndClearReturnsFalseWhenEmpty) {
    Binner b(1e-10);
    EXPECT_TRUE(b.hist.empty());
    const Binned out = b.bin();
    EXPECT_FALSE(out.any);
    EXPECT_TRUE(out.values.empty());
}

TEST(ImpulseHistogram, ClearedHistogramGivesIdenticalOutputOnReuse) {
    Binner b(1.2e-10);
    auto deposit_a = [&] {
        b.hist.deposit(12.345e-9, 1.5);
        b.hist.deposit(12.4e-9, 0.25);
        b.hist.deposit(140e-9, 3.0);
    };
    deposit_a();
    EXPECT_FALSE(b.hist.empty());
    const Binned first = b.bin();
    ASSERT_TRUE(first.any);
    EXPECT_TRUE(b.hist.empty());
    EXPECT_FALSE(b.bin().any);  // nothing left behind
    // Something else in between, touching other bins and nodes.
    b.hist.deposit(60e-9, 7.0);
    b.hist.deposit(0.0, 1.0);
    b.bin();
    deposit_a();
    const Binned again = b.bin();
    EXPECT_EQ(again.first, first.first);
    EXPECT_EQ(again.values, first.values);  // bit for bit
}

TEST(ImpulseHistogram, ResetToAnotherKernelStartsClean) {
    Binner b(1e-10);
    b.hist.deposit(50e-9, 1.0);
    const PulseProfile wide(GaussianPulse{3e-10});
    const BinKernel k2(wide, kGate);
    b.hist.reset(&k2);
    EXPECT_TRUE(b.hist.empty());
    b.hist.deposit(50e-9, 1.0);
    const Binned out = b.bin();
    EXPECT_NEAR(out.variance(), 9e-20 + kDelta * kDelta / 12, var_tol(3e-10));
}

}  // namespace
}  // namespace photongate::sim

namespace photongate::sim {
namespace {

// The tail trim (simulation.span_trim_photons): each end drops bins while they sum to at most
// the trim and 1e-6 of the span's sum; the kept bins are the untrimmed ones, bit for bit.
void check_trim(double count, double trim) {
    Binner full(0.425e-9), cut(0.425e-9);
    full.hist.deposit(40e-9, count);
    cut.hist.deposit(40e-9, count);
    Binned a, b;
    a.any = full.hist.bin_and_clear(a.first, a.values);
    b.any = cut.hist.bin_and_clear(b.first, b.values, trim);
    ASSERT_TRUE(a.any && b.any);
    ASSERT_GE(b.first, a.first);
    ASSERT_LE(b.first + b.values.size(), a.first + a.values.size());
    double head = 0, tail = 0;
    for (uint32_t k = a.first; k < b.first; ++k) head += a.at(k);
    for (uint32_t k = b.first + uint32_t(b.values.size()); k < a.first + a.values.size(); ++k)
        tail += a.at(k);
    const double bound = std::min(trim, 1e-6 * a.sum());
    EXPECT_LE(head, bound);
    EXPECT_LE(tail, bound);
    for (uint32_t k = b.first; k < b.first + b.values.size(); ++k) EXPECT_EQ(b.at(k), a.at(k)) << k;
    // The trim is not idle: a bright span loses bins at both ends (the next bin in would
    // exceed the bound, so the ends are as short as the bound allows).
    EXPECT_GT(b.first, a.first);
    EXPECT_LT(b.first + b.values.size(), a.first + a.values.size());
    EXPECT_GT(head + b.values.front(), bound);
    EXPECT_GT(tail + b.values.back(), bound);
}

TEST(TimeBinning, TailTrimDropsAtMostTheTrimAtEachEnd) {
    check_trim(30.0, 1e-9);
}

TEST(TimeBinning, TailTrimOfADimSpanIsRelative) {
    check_trim(1e-5, 1e-9);
}

// Bins wider than 16 pulse standard deviations are binned exactly (no node grid): each bin
// holds the deposit times the pulse's energy inside it, the closed form Φ((b − τ)/σ)
// differences, to float rounding; a deposit that straddles a bin edge splits across it.
TEST(ImpulseHistogram, BinsMuchWiderThanThePulseAreTheExactIntegral) {
    const double sigma = 0.05e-9;  // bins of 0.1 ns are 2 σ: nodes; the gate below is 20 σ
    const GateConfig wide{GateConfig::Mode::kFixed, 0.0, 200 * 1e-9, 1e-9, 200};
    Binner b(sigma, wide);
    ASSERT_TRUE(b.kernel.exact());
    EXPECT_FALSE(Binner(sigma).kernel.exact());
    auto phi = [&](double x) { return 0.5 * std::erfc(-x / (sigma * std::sqrt(2.0))); };
    const double taus[] = {37.3e-9, 80.0e-9 - 0.02e-9, 120.0e-9 + 0.5e-9};
    const double counts[] = {2.5, 1e-3, 7.0};
    for (int i = 0; i < 3; ++i) b.hist.deposit(taus[i], counts[i]);
    const Binned out = b.bin();
    ASSERT_TRUE(out.any);
    for (uint32_t k = 0; k < 200; ++k) {
        double expect = 0.0;
        for (int i = 0; i < 3; ++i)
            expect += counts[i] * (phi((k + 1) * 1e-9 - taus[i]) - phi(k * 1e-9 - taus[i]));
        EXPECT_NEAR(out.at(k), expect, kFloatRel * expect + 1e-15) << "bin " << k;
    }
    // The straddling deposit really is split: 66 % below the edge at 80 ns (0.02 ns = 0.4 σ).
    EXPECT_NEAR(out.at(79) / 1e-3, phi(0.02e-9), 1e-6);
    // Cleared for the next pixel.
    EXPECT_FALSE(b.bin().any);
}

}  // namespace
}  // namespace photongate::sim

namespace photongate::sim {
namespace {

// Resident memory of this process, from /proc/self/statm (pages).
size_t resident_bytes() {
    FILE* f = std::fopen("/proc/self/statm", "r");
    long size = 0, resident = 0;
    if (f) {
        if (std::fscanf(f, "%ld %ld", &size, &resident) != 2) resident = 0;
        std::fclose(f);
    }
    return size_t(resident) * size_t(sysconf(_SC_PAGESIZE));
}

// A 10⁷-bin gate (10 ms of 1 ns bins, the configuration's cap) at 4 nodes a bin holds 4·10⁷
// nodes and 10⁷ bins: 400 MB a worker if committed. Pixels whose returns fall anywhere in the
// gate cost only the pages they reach (ZeroPagedArray): the histogram stays below its two
// 16 MiB budgets plus one pixel's span, and each pixel's counts are still all there.
TEST(ImpulseHistogram, LongGateCostsTheSpanItsArrivalsReachNotTheGate) {
    const GateConfig gate{GateConfig::Mode::kFixed, 0.0, 1e7 * 1e-9, 1e-9, uint32_t(1e7)};
    const size_t before = resident_bytes();
    Binner b(1e-9, gate);
    ASSERT_FALSE(b.kernel.exact());
    ASSERT_EQ(b.kernel.oversample(), 4);
    size_t peak = 0;
    for (int pixel = 0; pixel < 300; ++pixel) {
        // Returns spread over the whole gate, pixel after pixel (a scene far from the sensor).
        const double tau = (0.01 + 0.98 * ((pixel * 7919) % 300) / 300.0) * 1e-2;
        b.hist.deposit(tau, 2.0);
        b.hist.deposit(tau + 3e-9, 1.0);
        const Binned out = b.bin();
        ASSERT_TRUE(out.any) << pixel;
        ASSERT_NEAR(out.sum(), 3.0, 3.0 * (kFloatRel + kTails)) << pixel;
        peak = std::max(peak, resident_bytes());
    }
    EXPECT_LT(peak - before, size_t(48) << 20)
        << "resident growth " << (peak - before) / 1e6 << " MB";
}

}  // namespace
}  // namespace photongate::sim
