// Physics of the simulator against closed forms (DESIGN §8, items 1–4 and 11).
//
// Statistics: each pulse is an independent Monte Carlo replicate (its own RNG streams), so a
// scenario of M pulses gives a mean and a standard error SE = s/√M measured from the run. A
// check passes when |mean − closed form| < k·SE with k = 5 (Student t with 11 degrees of
// freedom: a correct simulator fails one check in ~2500). Exact, noise-free parts of the
// model (pulse width, bin quantisation) enter the closed forms, never the tolerance.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <tuple>

#include "sim/capture/time_binning.h"
#include "sim/core/units.h"
#include "sim/scanner/beam.h"
#include "tests/physics/support.h"

namespace photongate::test {
namespace {

class FlatPlane : public ::testing::TestWithParam<PlaneScenario> {};

TEST_P(FlatPlane, TotalCountMatchesRangeEquation) {
    const PlaneScenario s = GetParam();
    const PlaneSummary m = summarise(run_pulses(plane_scene_json(s)));
    const double expect = range_equation(s);
    EXPECT_NEAR(m.total.mean, expect, kSigmas * m.total.se)
        << "rho " << s.reflectance << " R " << s.range_m << " alpha " << s.extinction_per_m
        << " div " << s.divergence_mrad << " " << s.beam << ": relative error "
        << (m.total.mean / expect - 1) << ", relative SE " << m.total.se / expect;
    // The Monte Carlo error itself must be small enough for the check to mean something.
    EXPECT_LT(m.total.se / expect, 2e-3);
}

TEST_P(FlatPlane, MeanArrivalIsRoundTripAndSpreadIsPulseWidth) {
    const PlaneScenario s = GetParam();
    const PlaneSummary m = summarise(run_pulses(plane_scene_json(s)));
    const Expected e = expected_plane_return(s);  // geometry only (footprint range spread)
    const double sig = pulse_sigma(s);
    // Round trip 2R/c plus the footprint's small extra path (sub-picosecond).
    EXPECT_NEAR(e.mean_s, 2 * s.range_m / kSpeedOfLight_mps, 1e-11);
    const double sd_expect = std::sqrt(sig * sig + e.var_s + binning_variance(s, sig));
    EXPECT_NEAR(m.mean_t.mean, e.mean_s, kSigmas * m.mean_t.se + kTimeFloorS);
    EXPECT_NEAR(m.sd_t.mean, sd_expect, kSigmas * m.sd_t.se + kTimeFloorS);
}

// Both estimators face every closed form: the direct + indirect estimator (the default) and the
// pure photon map; agreeing with the same closed form within each one's Monte Carlo error is the
// agreement of the two.
const char* const kEstimators[] = {"direct_indirect", "photon_map"};

std::vector<PlaneScenario> scenarios() {
    auto scenario = [](double rho, double range, double alpha, double div, const char* beam) {
        PlaneScenario s;
        s.reflectance = rho, s.range_m = range, s.extinction_per_m = alpha, s.divergence_mrad = div,
        s.beam = beam;
        return s;
    };
    std::vector<PlaneScenario> out;
    for (const char* e : kEstimators)
        for (PlaneScenario s :
             {scenario(0.3, 1000, 0.0, 0.5, "gaussian"), scenario(0.8, 2500, 5e-5, 0.3, "top_hat"),
              scenario(0.05, 500, 2e-4, 1.0, "gaussian"), scenario(0.5, 1500, 0.0, 0.4, "top_hat"),
              scenario(1.0, 3000, 1e-5, 0.2, "gaussian")}) {
            s.estimator = e;
            out.push_back(s);
        }
    return out;
}

INSTANTIATE_TEST_SUITE_P(RangeEquation, FlatPlane, ::testing::ValuesIn(scenarios()),
                         [](const ::testing::TestParamInfo<PlaneScenario>& i) {
                             std::string n = fmt::format(
                                 "rho{}_R{}m_alpha{}_div{}mrad_{}_{}", i.param.reflectance,
                                 i.param.range_m, i.param.extinction_per_m, i.param.divergence_mrad,
                                 i.param.beam, i.param.estimator);
                             for (char& c : n)
                                 if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                             return n;
                         });

TEST(FlatPlane, Sech2PulseKeepsItsWidth) {
    for (const char* estimator : kEstimators) {
        PlaneScenario s;
        s.pulse_shape = "sech2";
        s.pulse_fwhm_ns = 2.0;
        s.estimator = estimator;
        const PlaneSummary m = summarise(run_pulses(plane_scene_json(s)));
        const Expected e = expected_plane_return(s);
        const double sig = pulse_sigma(s);
        const double sd_expect = std::sqrt(sig * sig + e.var_s + binning_variance(s, sig));
        EXPECT_NEAR(m.mean_t.mean, e.mean_s, kSigmas * m.mean_t.se + kTimeFloorS) << estimator;
        EXPECT_NEAR(m.sd_t.mean, sd_expect, kSigmas * m.sd_t.se + kTimeFloorS) << estimator;
    }
}

// Per-pixel shares follow the footprint: the Gaussian beam seen through each pixel. The photon
// map blurs it by its gather disk (radius r = 0.5 pixel footprints: per-axis variance r²/4,
// which adds (0.25·IFOV)² to the angular variance; exact to O(r⁴/σ⁴) ≈ 1e-5 here); the direct
// estimator does not blur.
class FootprintProfile : public ::testing::TestWithParam<const char*> {};

TEST_P(FootprintProfile, PixelSharesFollowTheGaussianBeam) {
    PlaneScenario s;
    s.divergence_mrad = 0.6;
    s.pulses = 12;
    s.estimator = GetParam();
    const auto tallies = run_pulses(plane_scene_json(s));
    const double ifov = s.ifov_urad * 1e-6;
    const double blur = s.estimator == "photon_map" ? 0.25 * ifov : 0.0;
    const double sig = std::sqrt(std::pow(0.5 * s.divergence_mrad * 1e-3, 2) + blur * blur);
    const double expect_total = range_equation(s);
    int checked = 0;
    double chi2 = 0;
    for (int r = 0; r < s.rows; ++r)
        for (int c = 0; c < s.cols; ++c) {
            const double frac = sim::beam_fraction_in_rect(
                sim::BeamProfile::kGaussian, 2 * sig, (r - 0.5 * s.rows) * ifov,
                (r + 1 - 0.5 * s.rows) * ifov, (c - 0.5 * s.cols) * ifov,
                (c + 1 - 0.5 * s.cols) * ifov);
            const double total_frac = sim::beam_fraction_in_rect(
                sim::BeamProfile::kGaussian, 2 * sig, -0.5 * s.rows * ifov, 0.5 * s.rows * ifov,
                -0.5 * s.cols * ifov, 0.5 * s.cols * ifov);
            const double expect = expect_total * frac / total_frac;
            if (expect < 0.002 * expect_total) continue;
            std::vector<double> x;
            for (const auto& t : tallies) x.push_back(t.pixel[r * s.cols + c]);
            const MeanSe m = mean_se(x);
            EXPECT_NEAR(m.mean, expect, kSigmas * m.se) << "pixel " << r << "," << c;
            chi2 += std::pow((m.mean - expect) / m.se, 2);
            ++checked;
        }
    EXPECT_GT(checked, 100);
    // Pooled: the normalised residuals of ~150 pixels have mean square ≈ 1 (t-distributed
    // residuals with 11 dof have variance 11/9; allow 2× that).
    EXPECT_LT(chi2 / checked, 2.0 * 11.0 / 9.0);
}

INSTANTIATE_TEST_SUITE_P(Estimators, FootprintProfile, ::testing::ValuesIn(kEstimators),
                         [](const ::testing::TestParamInfo<const char*>& i) {
                             return std::string(i.param);
                         });

// A plane tilted by θ: the count scales by cos θ and the return broadens by the footprint's
// range spread (2·tan θ·σ_x/c for a Gaussian beam); both from the exact radiometric integral.
class TiltedPlane : public ::testing::TestWithParam<std::tuple<double, const char*>> {};

TEST_P(TiltedPlane, CountScalesByCosineAndReturnBroadens) {
    PlaneScenario s;
    s.tilt_deg = std::get<0>(GetParam());
    s.estimator = std::get<1>(GetParam());
    const PlaneSummary m = summarise(run_pulses(plane_scene_json(s)));
    const Expected e = expected_plane_return(s);
    PlaneScenario flat = s;
    flat.tilt_deg = 0;
    const double cos_t = std::cos(s.tilt_deg * kDegToRad);
    EXPECT_NEAR(e.total / range_equation(flat), cos_t, 2e-3 * cos_t);  // quadrature vs closed form
    EXPECT_NEAR(m.total.mean, e.total, kSigmas * m.total.se + total_floor(e.total));
    const double sig = pulse_sigma(s);
    const double geo_sd = 2 * std::tan(s.tilt_deg * kDegToRad) * s.range_m * 0.5 *
                          s.divergence_mrad * 1e-3 / kSpeedOfLight_mps;
    EXPECT_NEAR(std::sqrt(e.var_s), geo_sd, 0.02 * geo_sd + 1e-13);  // first-order formula
    const double sd_expect = std::sqrt(sig * sig + e.var_s + binning_variance(s, sig));
    EXPECT_NEAR(m.sd_t.mean, sd_expect, kSigmas * m.sd_t.se + kTimeFloorS);
    EXPECT_NEAR(m.mean_t.mean, e.mean_s, kSigmas * m.mean_t.se + kTimeFloorS);
}

INSTANTIATE_TEST_SUITE_P(Angles, TiltedPlane,
                         ::testing::Combine(::testing::Values(20.0, 45.0, 60.0),
                                            ::testing::ValuesIn(kEstimators)),
                         [](const ::testing::TestParamInfo<std::tuple<double, const char*>>& i) {
                             return fmt::format("tilt{}deg_{}", int(std::get<0>(i.param)),
                                                std::get<1>(i.param));
                         });

// Bi-static: a source offset b across track moves the image centroid by (b/R)/IFOV pixels and
// the arrival to (|x − s| + |x − rx|)/c.
class BiStatic : public ::testing::TestWithParam<const char*> {};

TEST_P(BiStatic, ImageCentroidMovesByParallax) {
    PlaneScenario s;
    s.estimator = GetParam();
    s.source_offset_instr_m = {0.0, 0.25, 0.0};
    s.divergence_mrad = 0.3;
    const auto tallies = run_pulses(plane_scene_json(s));
    std::vector<double> rows, cols, tot;
    for (const auto& t : tallies) {
        double sw = 0, sr = 0, sc = 0;
        for (int r = 0; r < s.rows; ++r)
            for (int c = 0; c < s.cols; ++c) {
                const double v = t.pixel[r * s.cols + c];
                sw += v, sr += v * (r + 0.5), sc += v * (c + 0.5);
            }
        rows.push_back(sr / sw), cols.push_back(sc / sw), tot.push_back(sw);
    }
    const Expected e = expected_plane_return(s);
    const MeanSe mr = mean_se(rows), mc = mean_se(cols), mt = mean_se(tot);
    const double parallax_px = s.source_offset_instr_m.y / s.range_m / (s.ifov_urad * 1e-6);
    EXPECT_NEAR(e.centroid_col - 0.5 * s.cols, parallax_px,
                0.01 * parallax_px);  // closed form vs quadrature
    EXPECT_NEAR(mc.mean, e.centroid_col,
                kSigmas * mc.se + 0.01);  // 0.01 px: sample-grid quantisation
    EXPECT_NEAR(mr.mean, e.centroid_row, kSigmas * mr.se + 0.01);
    EXPECT_NEAR(mt.mean, e.total, kSigmas * mt.se + total_floor(e.total));
}

INSTANTIATE_TEST_SUITE_P(Estimators, BiStatic, ::testing::ValuesIn(kEstimators),
                         [](const ::testing::TestParamInfo<const char*>& i) {
                             return std::string(i.param);
                         });

}  // namespace
}  // namespace photongate::test
