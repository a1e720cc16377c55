// The Geiger noise model (products/noise_model.h) against closed forms on one static pulse
// geometry: a 32×32 co-axial array looking straight down from 1000 m, 12 identical pulses.
#include "products/noise_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <vector>

#include "sim/core/units.h"

namespace photongate::products {
namespace {

constexpr double kC = kSpeedOfLight_mps;

struct StaticArray {
    uint32_t rows = 32, cols = 32;
    double ifov = 50e-6, height_m = 1000.0;
    double gate_lo_m = 990.0, gate_hi_m = 1010.0, bin_s = 0.1e-9;
    int pulses = 12;
    GeigerNoiseParams params;
    sim::CubeHeader header;
    std::vector<sim::PulseRecord> records;
    std::vector<glm::dvec3> los;
    std::vector<detect::Detection> detections;
    std::vector<float> background;

    StaticArray() {
        params.dark_count_rate_hz = 1e5;
        params.pde = 0.3;
        params.dead_time_s = 1e-3;  // framed: one fire per pixel and pulse
        header.rows = rows, header.cols = cols;
        header.gate_delta_s = bin_s;
        header.n_bins = uint32_t(std::lround(2 * (gate_hi_m - gate_lo_m) / kC / bin_s));
        header.ifov_x_rad = header.ifov_y_rad = ifov;
        for (uint32_t r = 0; r < rows; ++r)
            for (uint32_t c = 0; c < cols; ++c)
                los.push_back(glm::normalize(
                    glm::dvec3((r + 0.5 - 0.5 * rows) * ifov, (c + 0.5 - 0.5 * cols) * ifov, 1.0)));
        for (int p = 0; p < pulses; ++p) {
            sim::PulseRecord rec;
            rec.index = uint64_t(p);
            rec.gate_start_s = 2 * gate_lo_m / kC;
            rec.reported_position_enu = {0, 0, height_m};
            rec.reported_q_enu_from_body = glm::angleAxis(kPi, glm::dvec3(1, 0, 0));  // body z down
            records.push_back(rec);
        }
    }
    double gate_end_s() const { return records[0].gate_start_s + header.n_bins * bin_s; }
    NoiseModelInputs inputs(double max_radius) const {
        return {header,    records, los, detections, background, params, PoseSource::kReported,
                max_radius};
    }
    // The receiver (at the platform, body z down) sees ENU direction (x, −y, −z) for rx (x, y, z).
    glm::dvec3 los_enu(uint32_t pixel) const {
        return glm::dvec3(los[pixel].x, -los[pixel].y, -los[pixel].z);
    }
    glm::dvec3 on_ray(uint32_t pixel, double range_m) const {
        return glm::dvec3(0, 0, height_m) + range_m * los_enu(pixel);
    }
};

TEST(GeigerNoiseModel, RepeatedRayBelowThePixelSpacingGivesTheLineDensity) {
    // r = 1 cm < the 5 cm pixel spacing at 1000 m: only pixel j's own ray, once per pulse.
    // μ = N · ν · (t(R + r) − t(R − r)) = N · ν · 4r/c exactly (co-axial: t = 2R/c). The model
    // takes 67 ps differences of times near 6.7 µs: double precision leaves ~1e-11 relative.
    StaticArray a;
    const GeigerNoiseModel m(a.inputs(0.01));
    const uint32_t j = 10 * 32 + 7;
    const double r = 0.01, nu = a.params.dark_count_rate_hz;
    const glm::dvec3 x = a.on_ray(j, 1000.0);
    EXPECT_NEAR(m.expected_in_sphere(x, r, nullptr), a.pulses * nu * 4 * r / kC,
                1e-10 * a.pulses * nu * 4 * r / kC);
    // A point of that pixel-pulse: the framed pixel is dead after it, so its own ray adds nothing.
    const NoiseOrigin own{3, 10, 7, 2 * 1000.0 / kC};
    EXPECT_NEAR(m.expected_in_sphere(x, r, &own), (a.pulses - 1) * nu * 4 * r / kC,
                1e-10 * a.pulses * nu * 4 * r / kC);
    // Total: every pixel-pulse armed over the whole gate.
    const double gate = a.gate_end_s() - a.records[0].gate_start_s;
    EXPECT_NEAR(m.expected_total(), a.pulses * 1024.0 * nu * gate,
                1e-9 * a.pulses * 1024.0 * nu * gate);
}

TEST(GeigerNoiseModel, SphereInsideTheBundleSumsTheChordsAndApproachesTheConeDensity) {
    // r = 0.4 m (8 pixel spacings) about the array's axis at R = 1000 m.
    StaticArray a;
    const double r = 0.4, R = 1000.0, nu = a.params.dark_count_rate_hz;
    const GeigerNoiseModel m(a.inputs(r));
    const glm::dvec3 x(0, 0, a.height_m - R);
    const double mu = m.expected_in_sphere(x, r, nullptr);
    // Independent lattice sum: ν · (2/c) · Σ_j 2·sqrt(r² − d_j²) per pulse.
    double chords = 0;
    for (uint32_t j = 0; j < a.los.size(); ++j) {
        const glm::dvec3 u = a.los_enu(j), w = x - glm::dvec3(0, 0, a.height_m);
        const double s = glm::dot(w, u), d2 = glm::dot(w, w) - s * s;
        if (d2 < r * r) chords += 2 * std::sqrt(r * r - d2);
    }
    EXPECT_NEAR(mu, a.pulses * nu * (2 / kC) * chords, 1e-9 * mu);
    // Cone-spread closed form λ·V, λ = N·ν·(2/c)/(IFOV²R²): the lattice of rays samples the
    // sphere's cross-section with spacing s = IFOV·R; the midpoint-rule error of the chord
    // integral is second order, bounded by (s/r)² relative.
    const double lambda = a.pulses * nu * (2 / kC) / (a.ifov * a.ifov * R * R);
    const double s = a.ifov * R;
    EXPECT_NEAR(mu, lambda * 4.0 / 3.0 * kPi * r * r * r, (s / r) * (s / r) * mu);
}

TEST(GeigerNoiseModel, DeadTimeAfterADetectionRemovesTheRestOfThatRay) {
    // Pulse 0, pixel j fired at 1000 m. Framed readout: its ray is dead beyond, so a sphere at
    // 1005 m gets 11 rays, one at 995 m all 12. With a 20 ns dead time the pixel re-arms 3 m
    // later: a sphere at 1005 m gets 12 rays again.
    StaticArray a;
    const uint32_t j = 16 * 32 + 16;
    detect::Detection d;
    d.pulse = 0, d.row = 16, d.col = 16, d.time_s = 2 * 1000.0 / kC, d.label = detect::Label::kDark;
    a.detections.push_back(d);
    const double r = 0.01, nu = a.params.dark_count_rate_hz, one = nu * 4 * r / kC;
    {
        const GeigerNoiseModel m(a.inputs(r));
        EXPECT_NEAR(m.expected_in_sphere(a.on_ray(j, 995.0), r, nullptr), 12 * one, 1e-9 * one);
        EXPECT_NEAR(m.expected_in_sphere(a.on_ray(j, 1005.0), r, nullptr), 11 * one, 1e-9 * one);
        const double gate = a.gate_end_s() - a.records[0].gate_start_s;
        EXPECT_NEAR(m.expected_total(),
                    nu * (a.pulses * 1024.0 * gate - (a.gate_end_s() - d.time_s)),
                    1e-9 * m.expected_total());
    }
    a.params.dead_time_s = 20e-9;
    const GeigerNoiseModel m(a.inputs(r));
    EXPECT_NEAR(m.expected_in_sphere(a.on_ray(j, 1005.0), r, nullptr), 12 * one, 1e-9 * one);
    EXPECT_NEAR(m.expected_in_sphere(a.on_ray(j, 1001.0), r, nullptr), 11 * one, 1e-9 * one);
}

TEST(GeigerNoiseModel, BackgroundAddsPdeTimesFillTimesItsRate) {
    StaticArray a;
    a.params.fill_factor = 0.5;
    a.background.assign(a.records.size() * 1024, 2e5f);
    const GeigerNoiseModel m(a.inputs(0.01));
    const double nu = a.params.dark_count_rate_hz + 0.3 * 0.5 * 2e5, r = 0.01;
    EXPECT_NEAR(m.expected_in_sphere(a.on_ray(5, 1000.0), r, nullptr), a.pulses * nu * 4 * r / kC,
                1e-9 * nu * r);
}

TEST(GeigerNoiseModel, CrosstalkPartnersFollowTheBranchingProcess) {
    StaticArray a;
    const double p = 0.01;
    a.params.crosstalk_probability = p;
    const GeigerNoiseModel small(a.inputs(0.01)), large(a.inputs(0.2));
    const NoiseOrigin corner{0, 0, 0, 2 * 1000.0 / kC}, inner{0, 5, 5, 2 * 1000.0 / kC};
    const glm::dvec3 x_inner = a.on_ray(5 * 32 + 5, 1000.0), x_corner = a.on_ray(0, 1000.0);
    // r = 1 cm < 5 cm to the neighbouring rays: no partner can be inside.
    EXPECT_EQ(small.partners(inner, x_inner, 0.01).own[0], 1.0);
    // r = 9 cm: the 4 (corner: 2) neighbours, Binomial(n, p); grandchildren (10 cm away) not.
    const auto d1 = large.partners(inner, x_inner, 0.09).own;
    EXPECT_NEAR(d1[0], std::pow(1 - p, 4), 1e-15);
    EXPECT_NEAR(d1[1], 4 * p * std::pow(1 - p, 3), 1e-15);
    EXPECT_NEAR(d1[2], 6 * p * p * std::pow(1 - p, 2), 1e-15);
    EXPECT_NEAR(large.partners(corner, x_corner, 0.09).own[1], 2 * p * (1 - p), 1e-15);
    // r = 20 cm: each child may fire its 3 further neighbours: P(C = 1) = 4p(1 − p)³ · (1 − p)³,
    // P(C = 2) = 6p²(1 − p)²·(1 − p)⁶ + 4p(1 − p)³ · 3p(1 − p)²·(1 − p)³.
    const auto d2 = large.partners(inner, x_inner, 0.2).own;
    EXPECT_NEAR(d2[1], 4 * p * std::pow(1 - p, 6), 1e-15);
    EXPECT_NEAR(
        d2[2],
        6 * p * p * std::pow(1 - p, 8) + 4 * p * std::pow(1 - p, 3) * 3 * p * std::pow(1 - p, 5),
        1e-15);
    double sum = 0;
    for (double v : d2) sum += v;
    EXPECT_NEAR(sum, 1.0, 1e-15);
}

TEST(GeigerNoiseModel, SamplesFollowTheArmedIntensity) {
    // Pixel 0 of every pulse fired at the gate's middle (framed): samples on that pixel fall
    // only in the first half; the other pixels are uniform over the gate.
    StaticArray a;
    for (int p = 0; p < a.pulses; ++p) {
        detect::Detection d;
        d.pulse = uint32_t(p), d.time_s = 0.5 * (a.records[0].gate_start_s + a.gate_end_s());
        a.detections.push_back(d);
    }
    const GeigerNoiseModel m(a.inputs(0.1));
    const auto s = m.sample(20000, 3);
    ASSERT_EQ(s.size(), 20000u);
    size_t first_half = 0, pixel0 = 0;
    for (const auto& x : s) {
        const bool early = x.origin.t_s < a.detections[0].time_s;
        first_half += early;
        if (x.origin.row == 0 && x.origin.col == 0) {
            ++pixel0;
            EXPECT_TRUE(early);
        }
        EXPECT_NEAR(glm::length(x.p_enu - glm::dvec3(0, 0, a.height_m)), kC * x.origin.t_s / 2,
                    1e-6);
    }
    // P(first half) = (1023 + 1)/(1023 + 0.5) · 1/2; σ = sqrt(p(1 − p)/n).
    const double p = 0.5 * 1024 / 1023.5;
    EXPECT_NEAR(double(first_half) / s.size(), p, 5 * std::sqrt(p * (1 - p) / s.size()));
    const double p0 = 0.5 / 1023.5;
    EXPECT_NEAR(double(pixel0), p0 * s.size(), 5 * std::sqrt(p0 * s.size()));
}

}  // namespace
}  // namespace photongate::products
