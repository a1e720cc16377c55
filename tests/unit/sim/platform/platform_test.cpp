#include "sim/platform/platform.h"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <glm/geometric.hpp>
#include <random>
#include <string>
#include <tuple>
#include <variant>
#include <vector>

#include "sim/core/config.h"
#include "sim/core/error.h"
#include "sim/core/frames.h"
#include "sim/core/geodesy.h"
#include "sim/core/units.h"
#include "sim/platform/attitude.h"
#include "sim/platform/noise.h"
#include "tests/support/frame_support.h"

namespace photongate::sim {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

constexpr const char* kFile = "survey/scene.json";
constexpr double kOriginLatDeg = 43.0, kOriginLonDeg = -77.6, kOriginHeightM = 150.0;
constexpr uint64_t kSeed = 7;

LocalFrame test_frame() {
    return test::frame_at_deg(kOriginLatDeg, kOriginLonDeg, kOriginHeightM);
}

double deg(double d) {
    return d * kDegToRad;
}

using test::expect_vec_near;

// Difference of two angles in (−π, π].
double angle_diff(double a, double b) {
    return std::remainder(a - b, 2.0 * kPi);
}

glm::dvec3 rph_diff(const glm::dquat& a, const glm::dquat& b) {
    const glm::dvec3 ra = rph_from_quat_enu_from_body(a), rb = rph_from_quat_enu_from_body(b);
    return {angle_diff(ra.x, rb.x), angle_diff(ra.y, rb.y), angle_diff(ra.z, rb.z)};
}

// Reads {"platform": <json>} as `photongate simulate` does, then checks every key was read.
PlatformConfig platform_from(const std::string& platform_json, uint64_t seed = kSeed) {
    ConfigDocument doc =
        ConfigDocument::from_text("{\"platform\": " + platform_json + "}", kFile, "/scenes/survey");
    PlatformConfig p = read_platform(doc.root().child("platform", "platform"), test_frame(), seed);
    doc.finish();
    return p;
}

struct ConfigFailure {
    std::string message, key_path;
};

ConfigFailure config_error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const ConfigError& e) {
        return {e.what(), e.key_path()};
    } catch (const std::exception& e) {
        return {std::string("wrong exception type: ") + e.what(), ""};
    }
    return {"no exception", ""};
}

// Running mean and sample standard deviation (Welford).
class Moments {
  public:
    void add(double x) {
        ++n_;
        const double d = x - mean_;
        mean_ += d / n_;
        m2_ += d * (x - mean_);
    }
    double mean() const { return mean_; }
    double sd() const { return std::sqrt(m2_ / (n_ - 1)); }

  private:
    double n_ = 0, mean_ = 0, m2_ = 0;
};

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
    Moments ma, mb;
    for (size_t i = 0; i < a.size(); ++i) ma.add(a[i]), mb.add(b[i]);
    double c = 0;
    for (size_t i = 0; i < a.size(); ++i) c += (a[i] - ma.mean()) * (b[i] - mb.mean());
    return c / double(a.size() - 1) / (ma.sd() * mb.sd());
}

constexpr const char* kStatic =
    R"("static": {"position_enu_m": [100, -200, 1000], "roll_deg": 1, "pitch_deg": 2, "heading_deg": 30})";

std::string static_with(const std::string& extra) {
    return std::string("{") + kStatic + ", " + extra + "}";
}

// ---- Attitude ----

TEST(Attitude, RphFromQuatInvertsQuatFromRphForRandomAngles) {
    std::mt19937_64 gen(20240611);
    std::uniform_real_distribution<double> any(-kPi, kPi), pitch(-deg(89), deg(89));
    double worst = 0;
    for (int i = 0; i < 20000; ++i) {
        const double r = any(gen), p = pitch(gen), h = any(gen);
        const glm::dvec3 rph = rph_from_quat_enu_from_body(quat_enu_from_body_rph(r, p, h));
        worst = std::max({worst, std::abs(angle_diff(rph.x, r)), std::abs(rph.y - p),
                          std::abs(angle_diff(rph.z, h))});
    }
    EXPECT_LT(worst, 1e-12);
    RecordProperty("worst_angle_error_rad", fmt::format("{:.3g}", worst));
}

TEST(Attitude, HeadingIsReportedInMinusPiToPi) {
    EXPECT_NEAR(rph_from_quat_enu_from_body(quat_enu_from_body_rph(0, 0, deg(270))).z, -deg(90),
                1e-14);
    EXPECT_NEAR(rph_from_quat_enu_from_body(quat_enu_from_body_rph(0, 0, deg(180))).z, kPi, 1e-14);
    const glm::dvec3 level = rph_from_quat_enu_from_body(quat_enu_from_body_rph(0, 0, 0));
    expect_vec_near(level, glm::dvec3(0.0), 1e-15);
}

// ---- Frame chain ----

// instrument → body → ENU → geodetic and back, for a point 10 km along the boresight with a
// lever arm, boresight and mount rotation; random poses over a ±5 km scene.
TEST(FrameChain, InstrumentToGeodeticRoundTripAt10KmIsBelowAMillimetre) {
    const LocalFrame frame = test_frame();
    std::mt19937_64 gen(7);
    auto uni = [&](double a, double b) {
        return std::uniform_real_distribution<double>(a, b)(gen);
    };
    double worst = 0, worst_compose = 0;
    for (int i = 0; i < 2000; ++i) {
        const RigidTransform enu_from_body{
            quat_enu_from_body_rph(deg(uni(-30, 30)), deg(uni(-30, 30)), deg(uni(-180, 180))),
            {uni(-5000, 5000), uni(-5000, 5000), uni(300, 3000)}};
        const glm::dquat boresight =
            quat_from_xyz_angles(glm::dvec3(deg(uni(-2, 2)), deg(uni(-2, 2)), deg(uni(-2, 2))));
        const glm::dquat mount =
            quat_from_xyz_angles(glm::dvec3(deg(uni(-30, 30)), deg(uni(-5, 5)), deg(uni(-5, 5))));
        const RigidTransform body_from_instr{boresight * mount,
                                             {uni(-2, 2), uni(-2, 2), uni(-2, 2)}};
        const glm::dvec3 p_instr(0.0, 0.0, 10000.0);  // +z is the boresight

        const glm::dvec3 p_body = body_from_instr.apply_point(p_instr);
        const glm::dvec3 p_enu = enu_from_body.apply_point(p_body);
        const Geodetic g = frame.geodetic_from_enu(p_enu);
        const glm::dvec3 back_enu = frame.enu_from_geodetic(g);
        const glm::dvec3 back_body = enu_from_body.inverse().apply_point(back_enu);
        const glm::dvec3 back_instr = body_from_instr.inverse().apply_point(back_body);
        worst = std::max(worst, glm::length(back_instr - p_instr));
        // The composed transform agrees with the step-by-step one.
        const RigidTransform enu_from_instr = enu_from_body * body_from_instr;
        worst_compose =
            std::max(worst_compose, glm::length(enu_from_instr.apply_point(p_instr) - p_enu));
    }
    EXPECT_LT(worst, 1e-3);
    EXPECT_LT(worst_compose, 1e-3);
    RecordProperty("worst_round_trip_m", fmt::format("{:.3g}", worst));
    RecordProperty("worst_compose_m", fmt::format("{:.3g}", worst_compose));
}

TEST(Platform, InstrumentSitsAtLeverArmAndLooksAlongBoresight) {
    const PlatformConfig p = platform_from(
        R"({"static": {"position_enu_m": [10, 20, 500], "heading_deg": 90},
            "lever_arm_body_m": [1, 2, 3], "boresight_deg": [10, 0, 0]})");
    const PlatformState s = platform_state(p, 0.0);
    // Heading east: forward = east, right = south, down = −up.
    expect_vec_near(s.enu_from_instr.translation, glm::dvec3(11.0, 18.0, 497.0), 1e-12);
    // Rx(10°)·z = (0, −sin 10°, cos 10°) in the body: left (north) of straight down.
    expect_vec_near(s.enu_from_instr.apply_dir({0, 0, 1}),
                    glm::dvec3(0.0, std::sin(deg(10)), -std::cos(deg(10))), 1e-14);
    EXPECT_EQ(s.flight_line, -1);
    EXPECT_TRUE(platform_time_spans(p).empty());
}

// ---- Flight lines through read_platform ----

constexpr const char* kTwoLines =
    R"({"flight_lines": [{"start_enu_m": [-150, 60, 500], "heading_deg": 90, "speed_mps": 50,
                          "length_m": 300, "count": 2, "spacing_m": 120, "turn_s": 20}]})";

TEST(FlightPlan, CountGeneratesAlternatingLinesSpacedToTheRight) {
    const PlatformConfig p = platform_from(kTwoLines);
    const auto* plan = std::get_if<FlightPlan>(&p.motion);
    ASSERT_NE(plan, nullptr);
    ASSERT_EQ(plan->lines().size(), 2u);
    const FlightLine &a = plan->lines()[0], &b = plan->lines()[1];
    expect_vec_near(a.start_enu, glm::dvec3(-150, 60, 500), 1e-12);
    EXPECT_EQ(a.start_s, 0.0);
    EXPECT_EQ(a.end_s(), 6.0);
    // 120 m right of an eastward track is south; flown back westward from the far end.
    expect_vec_near(b.start_enu, glm::dvec3(150, -60, 500), 1e-12);
    expect_vec_near(b.direction_enu(), glm::dvec3(-1, 0, 0), 1e-15);
    EXPECT_DOUBLE_EQ(b.start_s, 26.0);
    EXPECT_DOUBLE_EQ(b.end_s(), 32.0);
    EXPECT_EQ(b.id, 1u);

    const PlatformState mid_a = platform_state(p, 3.0), mid_b = platform_state(p, 29.0);
    EXPECT_EQ(mid_a.flight_line, 0);
    EXPECT_EQ(mid_b.flight_line, 1);
    expect_vec_near(mid_a.enu_from_body.translation, glm::dvec3(0, 60, 500), 1e-12);
    expect_vec_near(mid_b.enu_from_body.translation, glm::dvec3(0, -60, 500), 1e-12);
    expect_vec_near(mid_b.enu_from_body.apply_dir({1, 0, 0}), glm::dvec3(-1, 0, 0), 1e-14);
    EXPECT_NEAR(rph_from_quat_enu_from_body(mid_b.enu_from_body.rotation).z, -deg(90), 1e-14);

    const auto spans = platform_time_spans(p);
    ASSERT_EQ(spans.size(), 2u);
    EXPECT_EQ(spans[0], std::make_pair(0.0, 6.0));
    EXPECT_DOUBLE_EQ(spans[1].first, 26.0);
    EXPECT_DOUBLE_EQ(spans[1].second, 32.0);
    EXPECT_THROW(platform_state(p, 16.0), InputError);  // in the turn
}

TEST(FlightPlan, WithoutAlternateAllLinesFlyTheSameWay) {
    const PlatformConfig p = platform_from(
        R"({"flight_lines": [{"start_enu_m": [-150, 60, 500], "heading_deg": 0, "speed_mps": 50,
                              "length_m": 300, "count": 3, "spacing_m": 100, "alternate": false}]})");
    const auto& lines = std::get<FlightPlan>(p.motion).lines();
    ASSERT_EQ(lines.size(), 3u);
    for (size_t k = 0; k < 3; ++k) {
        // Heading north: right is east. Default turn 10 s.
        expect_vec_near(lines[k].start_enu, glm::dvec3(-150 + 100.0 * k, 60, 500), 1e-12);
        expect_vec_near(lines[k].direction_enu(), glm::dvec3(0, 1, 0), 1e-15);
        EXPECT_DOUBLE_EQ(lines[k].start_s, 16.0 * k);
    }
}

TEST(FlightPlan, NextEntryStartsAfterPreviousTurnUnlessGivenStartS) {
    const PlatformConfig p = platform_from(
        R"({"flight_lines": [{"start_enu_m": [0, 0, 500], "heading_deg": 90, "speed_mps": 50, "length_m": 300,
                              "turn_s": 4},
                             {"start_enu_m": [0, 100, 500], "heading_deg": 270, "speed_mps": 25, "length_m": 300},
                             {"start_enu_m": [0, 200, 500], "heading_deg": 90, "speed_mps": 50, "length_m": 300,
                              "start_s": 100}]})");
    const auto spans = platform_time_spans(p);
    ASSERT_EQ(spans.size(), 3u);
    EXPECT_DOUBLE_EQ(spans[0].second, 6.0);
    EXPECT_DOUBLE_EQ(spans[1].first, 10.0);
    EXPECT_DOUBLE_EQ(spans[1].second, 22.0);
    EXPECT_DOUBLE_EQ(spans[2].first, 100.0);
}

TEST(FlightPlan, OverlappingStartSIsConfigErrorNamingKey) {
    const ConfigFailure f = config_error_of([] {
        platform_from(R"({"flight_lines": [
            {"start_enu_m": [0, 0, 500], "heading_deg": 90, "speed_mps": 50, "length_m": 300, "start_s": 0},
            {"start_enu_m": [0, 100, 500], "heading_deg": 90, "speed_mps": 50, "length_m": 300, "start_s": 3}]})");
    });
    EXPECT_EQ(f.key_path, "platform.flight_lines[1].start_s");
    EXPECT_THAT(f.message, HasSubstr(kFile));
    EXPECT_THAT(f.message, HasSubstr("platform.flight_lines[1].start_s"));
    EXPECT_THAT(f.message, HasSubstr("before line 0 ends at 6 s"));
}

TEST(FlightPlan, CountWithoutSpacingIsConfigErrorNamingKey) {
    const ConfigFailure f = config_error_of([] {
        platform_from(
            R"({"flight_lines": [{"start_enu_m": [0, 0, 500], "heading_deg": 90, "speed_mps": 50,
                                             "length_m": 300, "count": 2}]})");
    });
    EXPECT_EQ(f.key_path, "platform.flight_lines[0].spacing_m");
}

TEST(Platform, TrajectoryFileGivesOneTimeSpan) {
    const fs::path dir = fs::temp_directory_path() /
                         ("photongate_platform_test_" + std::to_string(std::random_device{}()));
    fs::create_directories(dir);
    std::ofstream(dir / "nav.csv")
        << "time_s,lat_deg,lon_deg,h_m,roll_deg,pitch_deg,heading_deg\n"
           "5,43.001,-77.6,650,0,0,10\n6,43.001,-77.6,650,0,0,20\n7,43.001,-77.6,650,0,0,30\n";
    const PlatformConfig p = platform_from(
        fmt::format(R"({{"trajectory": {{"path": "{}", "interpolation": "linear"}}}})",
                    (dir / "nav.csv").string()));
    const auto spans = platform_time_spans(p);
    ASSERT_EQ(spans.size(), 1u);
    EXPECT_EQ(spans[0], std::make_pair(5.0, 7.0));
    EXPECT_NEAR(rph_from_quat_enu_from_body(platform_state(p, 6.5).enu_from_body.rotation).z,
                deg(25), 1e-12);
    EXPECT_THROW(platform_state(p, 7.5), InputError);
    fs::remove_all(dir);
}

// ---- Navigation errors ----

TEST(NavigationError, AbsentMeansReportedEqualsTrue) {
    const PlatformConfig p = platform_from(std::string("{") + kStatic + "}");
    const PlatformState s = platform_state(p, 1.0, 3);
    EXPECT_EQ(s.reported_enu_from_body.translation, s.enu_from_body.translation);
    EXPECT_EQ(s.reported_enu_from_body.rotation, s.enu_from_body.rotation);
}

// White noise per pulse: over N pulses the sample mean has sd σ/√N and the sample sd has sd
// σ/√(2N) (Gaussian). Tolerances are 5 of those; the correlation between two independent
// series has sd 1/√N, tolerance 5/√N.
TEST(NavigationError, WhiteNoisePerPulseHasZeroMeanAndConfiguredSigma) {
    const PlatformConfig p = platform_from(static_with(
        R"("navigation_error": {"position_sigma_m": [0.1, 0.2, 0.3], "attitude_sigma_deg": [0.01, 0.02, 0.03]})"));
    const int n = 20000;
    const glm::dvec3 pos_sigma(0.1, 0.2, 0.3), att_sigma(deg(0.01), deg(0.02), deg(0.03));
    std::vector<double> pos[3], att[3];
    for (int i = 0; i < n; ++i) {
        const PlatformState s = platform_state(p, 1e-4 * i, uint64_t(i));
        const glm::dvec3 dp = s.reported_enu_from_body.translation - s.enu_from_body.translation;
        const glm::dvec3 da = rph_diff(s.reported_enu_from_body.rotation, s.enu_from_body.rotation);
        for (int k = 0; k < 3; ++k) pos[k].push_back(dp[k]), att[k].push_back(da[k]);
    }
    const char* axes[] = {"east/roll", "north/pitch", "up/heading"};
    std::string measured;
    for (int k = 0; k < 3; ++k) {
        for (auto [series, sigma] :
             {std::pair{&pos[k], pos_sigma[k]}, std::pair{&att[k], att_sigma[k]}}) {
            Moments m;
            for (double x : *series) m.add(x);
            EXPECT_NEAR(m.mean(), 0.0, 5.0 * sigma / std::sqrt(n)) << axes[k];
            EXPECT_NEAR(m.sd(), sigma, 5.0 * sigma / std::sqrt(2.0 * n)) << axes[k];
            measured += fmt::format("{} {:.4f}; ", axes[k], m.sd() / sigma);
        }
    }
    RecordProperty("sd_over_sigma", measured);
    const double rho_tol = 5.0 / std::sqrt(n);
    EXPECT_NEAR(correlation(pos[0], pos[1]), 0.0, rho_tol);
    EXPECT_NEAR(correlation(pos[1], pos[2]), 0.0, rho_tol);
    EXPECT_NEAR(correlation(att[0], att[2]), 0.0, rho_tol);
    EXPECT_NEAR(correlation(pos[2], att[2]), 0.0, rho_tol);
    // Independent from pulse to pulse: lag-1 correlation.
    const std::vector<double> head(pos[0].begin(), pos[0].end() - 1),
        tail(pos[0].begin() + 1, pos[0].end());
    EXPECT_NEAR(correlation(head, tail), 0.0, 5.0 / std::sqrt(n - 1));
}

TEST(NavigationError, BiasesAddExactly) {
    const std::string noise =
        R"("position_sigma_m": [0.1, 0.2, 0.3], "attitude_sigma_deg": [0.01, 0.02, 0.03])";
    const PlatformConfig noisy =
        platform_from(static_with(R"("navigation_error": {)" + noise + "}"));
    const PlatformConfig biased = platform_from(static_with(
        R"("navigation_error": {"position_bias_m": [1.5, -2, 0.25], "attitude_bias_deg": [0.1, -0.2, 0.3], )" +
        noise + "}"));
    const PlatformConfig bias_only = platform_from(static_with(
        R"("navigation_error": {"position_bias_m": [1.5, -2, 0.25], "attitude_bias_deg": [0.1, -0.2, 0.3]})"));
    const glm::dvec3 pos_bias(1.5, -2, 0.25), att_bias(deg(0.1), deg(-0.2), deg(0.3));
    for (uint64_t pulse : {0ull, 1ull, 17ull, 123456ull}) {
        const double t = 0.01 * double(pulse);
        const PlatformState a = platform_state(noisy, t, pulse),
                            b = platform_state(biased, t, pulse),
                            c = platform_state(bias_only, t, pulse);
        // Same seed and pulse: the same noise, shifted by the bias.
        expect_vec_near(b.reported_enu_from_body.translation - a.reported_enu_from_body.translation,
                        pos_bias, 1e-12);
        expect_vec_near(
            rph_diff(b.reported_enu_from_body.rotation, a.reported_enu_from_body.rotation),
            att_bias, 1e-12);
        expect_vec_near(c.reported_enu_from_body.translation - c.enu_from_body.translation,
                        pos_bias, 1e-12);
        expect_vec_near(rph_diff(c.reported_enu_from_body.rotation, c.enu_from_body.rotation),
                        att_bias, 1e-12);
    }
}

// Drift: Gauss–Markov with τ = 2 s by spectral synthesis, sampled every Δt = 1 s for
// N = 40000 samples (T = 40000 s = 20000 τ). Over the ensemble of frequencies and phases the
// autocorrelation is ρ(s) = e^{−|s|/τ}, so (as for a Gaussian process; the K = 64 synthesis has
// the same second-order statistics and its fourth-order excess is O(1/K) smaller):
//   var(sample variance) ≈ 2σ⁴/N · Σ_k ρ(kΔt)² = 2σ⁴/N · coth(Δt/τ)   → sd(s)/σ ≈ 0.0052
//   var(sample mean)     ≈ σ²/N · Σ_k ρ(kΔt)  = σ²/N · coth(Δt/(2τ)) → sd(mean)/σ ≈ 0.0101
// Components slower than 1/T look like an offset and are lost from the sample variance; their
// expected share is (2/π)·atan(2πτ/T) ≈ 4τ/T = 2e-4, added to the sd tolerance as a bias bound.
// Tolerances: 5 sd (+ the bias bound).
TEST(NavigationError, DriftHasConfiguredSigmaOverLongWindow) {
    const PlatformConfig p = platform_from(static_with(
        R"("navigation_error": {"drift": {"position_sigma_m": [0.1, 0.2, 0.3],
                                          "attitude_sigma_deg": [0.01, 0.02, 0.03], "correlation_s": 2}})"));
    const int n = 40000;
    const double dt = 1.0, tau = 2.0, window = n * dt;
    const glm::dvec3 pos_sigma(0.1, 0.2, 0.3), att_sigma(deg(0.01), deg(0.02), deg(0.03));
    Moments pos[3], att[3];
    for (int i = 0; i < n; ++i) {
        const PlatformState s = platform_state(p, i * dt, uint64_t(i));
        const glm::dvec3 dp = s.reported_enu_from_body.translation - s.enu_from_body.translation;
        const glm::dvec3 da = rph_diff(s.reported_enu_from_body.rotation, s.enu_from_body.rotation);
        for (int k = 0; k < 3; ++k) pos[k].add(dp[k]), att[k].add(da[k]);
    }
    const double sd_rel = 0.5 * std::sqrt(2.0 / n / std::tanh(dt / tau));
    const double mean_rel = std::sqrt(1.0 / n / std::tanh(dt / (2 * tau)));
    const double low_share = 2.0 / kPi * std::atan(2 * kPi * tau / window);
    std::string measured;
    for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(pos[k].sd() / pos_sigma[k], 1.0, 5 * sd_rel + low_share)
            << "position axis " << k;
        EXPECT_NEAR(att[k].sd() / att_sigma[k], 1.0, 5 * sd_rel + low_share)
            << "attitude axis " << k;
        EXPECT_NEAR(pos[k].mean() / pos_sigma[k], 0.0, 5 * mean_rel) << "position axis " << k;
        EXPECT_NEAR(att[k].mean() / att_sigma[k], 0.0, 5 * mean_rel) << "attitude axis " << k;
        measured += fmt::format("pos{} {:.4f} att{} {:.4f}; ", k, pos[k].sd() / pos_sigma[k], k,
                                att[k].sd() / att_sigma[k]);
    }
    RecordProperty("drift_sd_over_sigma", measured);
}

TEST(NavigationError, AddingItLeavesTheTruePoseUnchanged) {
    const std::string jitter =
        R"("jitter": {"attitude_sigma_deg": [0.05, 0.02, 0.01], "position_sigma_m": [0.01, 0, 0.02]})";
    const PlatformConfig plain = platform_from(static_with(jitter));
    const PlatformConfig with_nav = platform_from(static_with(
        jitter +
        R"(, "navigation_error": {"position_bias_m": [1, 2, 3], "position_sigma_m": [0.1, 0.2, 0.3],
                   "attitude_sigma_deg": [0.01, 0.02, 0.03], "drift": {"position_sigma_m": [0.5, 0.5, 0.5]}})"));
    for (uint64_t pulse = 0; pulse < 50; ++pulse) {
        const double t = 0.37 * double(pulse);
        const PlatformState a = platform_state(plain, t, pulse),
                            b = platform_state(with_nav, t, pulse);
        EXPECT_EQ(a.enu_from_body.translation, b.enu_from_body.translation);
        EXPECT_EQ(a.enu_from_body.rotation, b.enu_from_body.rotation);
        EXPECT_EQ(a.enu_from_instr.translation, b.enu_from_instr.translation);
        EXPECT_EQ(a.enu_from_instr.rotation, b.enu_from_instr.rotation);
        EXPECT_NE(a.reported_enu_from_body.translation, b.reported_enu_from_body.translation);
    }
}

// ---- Jitter ----

// Band-limited roll jitter, uniform spectrum on [1, 5] Hz (B = 4 Hz), sampled every
// Δt = 0.05 s (above the Nyquist rate of ρ², 2·2·5 Hz) for N = 40000 samples (T = 2000 s).
// ∫ρ(s)² ds = 1/(2B), so Σ_k ρ(kΔt)² = 1/(2BΔt) = 2.5 exactly and
// sd(s)/σ ≈ ½·√(2·2.5/N) = 0.0056; tolerance 5 sd. No spectrum below 1 Hz ≫ 1/T, so no bias
// from slow components; the sample mean is bounded deterministically by
// σ·√(2/K)·K / (N·sin(π·f_lo·Δt)) (each cosine's discrete mean ≤ 1/(N·|sin(πfΔt)|)).
TEST(PlatformJitter, BandLimitedRollHasConfiguredSigmaAndLeavesPitchHeadingAlone) {
    const std::string base =
        R"("static": {"position_enu_m": [100, -200, 1000], "pitch_deg": 2, "heading_deg": 30})";
    const PlatformConfig p = platform_from(
        "{" + base +
        R"(, "jitter": {"attitude_sigma_deg": [0.05, 0, 0], "model": "band_limited", "band_hz": [1, 5]}})");
    const PlatformConfig still = platform_from("{" + base + "}");
    const glm::dvec3 still_rph =
        rph_from_quat_enu_from_body(platform_state(still, 0.0).enu_from_body.rotation);
    const int n = 40000;
    const double dt = 0.05, sigma = deg(0.05), band = 4.0, f_lo = 1.0;
    Moments roll;
    double worst_pitch = 0, worst_heading = 0;
    for (int i = 0; i < n; ++i) {
        const PlatformState s = platform_state(p, i * dt, uint64_t(i));
        const glm::dvec3 rph = rph_from_quat_enu_from_body(s.enu_from_body.rotation);
        roll.add(angle_diff(rph.x, still_rph.x));
        worst_pitch = std::max(worst_pitch, std::abs(rph.y - still_rph.y));
        worst_heading = std::max(worst_heading, std::abs(angle_diff(rph.z, still_rph.z)));
        if (i % 1000 == 0) {
            EXPECT_EQ(s.enu_from_body.translation, glm::dvec3(100, -200, 1000));
            EXPECT_EQ(s.reported_enu_from_body.rotation, s.enu_from_body.rotation);
        }
    }
    const int k = SpectralNoise::kComponents;
    const double sd_rel = 0.5 * std::sqrt(2.0 / (2.0 * band * dt) / n);
    EXPECT_NEAR(roll.sd() / sigma, 1.0, 5 * sd_rel);
    EXPECT_NEAR(roll.mean(), 0.0, sigma * std::sqrt(2.0 * k) / (n * std::sin(kPi * f_lo * dt)));
    EXPECT_LT(worst_pitch, 1e-12);
    EXPECT_LT(worst_heading, 1e-12);
    RecordProperty("roll_sd_over_sigma", fmt::format("{:.4f}", roll.sd() / sigma));
}

// ---- Noise primitives ----

TEST(SpectralNoise, IsDeterministicAndDiffersBetweenChannelsAndSeeds) {
    using S = SpectralNoise::Spectrum;
    for (auto [spectrum, a, b] :
         {std::tuple{S::kGaussMarkov, 2.0, 0.0}, std::tuple{S::kBandLimited, 1.0, 5.0}}) {
        const SpectralNoise x(0.3, spectrum, a, b, 42, 3), same(0.3, spectrum, a, b, 42, 3);
        const SpectralNoise other_channel(0.3, spectrum, a, b, 42, 4),
            other_seed(0.3, spectrum, a, b, 43, 3);
        EXPECT_EQ(x.sigma(), 0.3);
        for (double t : {0.0, 0.013, 1.7, 250.0, 1e5}) {
            EXPECT_EQ(x(t), same(t)) << "t = " << t;
            EXPECT_NE(x(t), other_channel(t)) << "t = " << t;
            EXPECT_NE(x(t), other_seed(t)) << "t = " << t;
        }
    }
    EXPECT_EQ(SpectralNoise()(12.0), 0.0);
    EXPECT_EQ(SpectralNoise(0.0, SpectralNoise::Spectrum::kGaussMarkov, 1.0, 0.0, 42, 3)(12.0),
              0.0);
}

TEST(WhiteNoise, IsDeterministicAndDiffersBetweenChannelsPulsesAndSeeds) {
    for (uint64_t pulse : {0ull, 1ull, 99ull, 1ull << 40}) {
        const double x = white_noise(0.5, 42, pulse, 7);
        EXPECT_EQ(x, white_noise(0.5, 42, pulse, 7));
        EXPECT_NE(x, white_noise(0.5, 42, pulse, 8));
        EXPECT_NE(x, white_noise(0.5, 42, pulse + 1, 7));
        EXPECT_NE(x, white_noise(0.5, 43, pulse, 7));
        // σ scales the same draw.
        EXPECT_DOUBLE_EQ(white_noise(1.5, 42, pulse, 7), 3.0 * x);
    }
    EXPECT_EQ(white_noise(0.0, 42, 5, 7), 0.0);
}

}  // namespace
}  // namespace photongate::sim
