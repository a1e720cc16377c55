// Georeferencing: the bi-static range equation, and the round trip simulated pulse → detection
// time → point → the surface the pulse hit, with a perfect and with an erroneous trajectory.
#include "products/georef.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <glm/geometric.hpp>

#include "products/crs_patch.h"
#include "products/raster_io_transform.h"
#include "sim/core/config.h"
#include "sim/core/geodesy.h"
#include "sim/core/rng.h"
#include "sim/core/units.h"
#include "sim/sim_stage.h"

namespace photongate::products {
namespace {

TEST(Georef, BiStaticRangeSolvesThePathEquation) {
    Rng rng(1, 0, RngStream::kDetector, 0);
    for (int i = 0; i < 1000; ++i) {
        const glm::dvec3 rx(rng.uniform() * 100, rng.uniform() * 100, 1000 + rng.uniform() * 100);
        const glm::dvec3 s =
            rx + glm::dvec3(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5) * 4.0;
        const glm::dvec3 u =
            glm::normalize(glm::dvec3(rng.uniform() - 0.5, rng.uniform() - 0.5, -2.0));
        const double r = 200 + 5000 * rng.uniform();
        const glm::dvec3 x = rx + r * u;
        const double t = (glm::length(x - s) + r) / kSpeedOfLight_mps;
        EXPECT_NEAR(range_from_time(t, rx, s, u), r, 1e-9 * r);
    }
    // Co-axial: R = c·t/2.
    EXPECT_DOUBLE_EQ(range_from_time(2e-6, {0, 0, 0}, {0, 0, 0}, {0, 0, -1}),
                     0.5 * kSpeedOfLight_mps * 2e-6);
}

TEST(Georef, BatchCrsTransformGivesThePointByPointValues) {
    // The points stage converts geodetic → CRS in batches; each value must be the one the
    // single-point call gives, bit for bit, in a projected CRS and in a geographic one.
    for (const char* def : {"EPSG:32617", "EPSG:4326"}) {
        const CrsInfo crs = crs_from_definition(def, "test", "crs");
        const GeodeticToCrs to_crs(crs, def);
        Rng rng(3, 0, RngStream::kDetector, 0);
        std::vector<Geodetic> g(1000);
        for (auto& p : g)
            p = Geodetic{(43 + rng.uniform()) * kDegToRad, (-81 + rng.uniform()) * kDegToRad,
                         300 * rng.uniform()};
        std::vector<glm::dvec3> batch(g.size());
        to_crs.transform(g, batch);
        for (size_t i = 0; i < g.size(); ++i) {
            const glm::dvec3 one = to_crs(g[i]);
            ASSERT_EQ(batch[i].x, one.x) << def << " " << i;
            ASSERT_EQ(batch[i].y, one.y) << def << " " << i;
            ASSERT_EQ(batch[i].z, one.z) << def << " " << i;
        }
        to_crs.transform({}, {});
    }
}

// The points stage's second-order ENU → CRS patch (crs_patch.h) against the exact map, at
// random offsets within its radius. The error bound is the header's: rounding of the exact map
// (ε_f ~ 1e-9 m at UTM magnitudes) amplified by the differences, ε_f (1 + 2|d|/h + 6|d|²/h²)
// ≤ 1e-8 m at |d| ≤ h, plus a truncation of ~1e-10 m. Cases: on and 230 km off a UTM
// zone's central meridian, 70° N, a geographic CRS (held to the same metres through the map's
// scale) and US feet.
TEST(CrsPatch, MatchesTheExactMapWithinTenNanometres) {
    struct Case {
        const char* crs;
        double lat_deg, lon_deg;
    };
    for (const Case& c : {Case{"EPSG:32617", 43.0, -81.0}, Case{"EPSG:32617", 43.0, -83.9},
                          Case{"EPSG:32633", 70.0, 19.0}, Case{"EPSG:4326", 43.0, -81.0},
                          Case{"EPSG:2263", 40.7, -74.0}}) {
        const GeodeticToCrs to_crs(crs_from_definition(c.crs, "test", "crs"), c.crs);
        const LocalFrame frame(Geodetic{c.lat_deg * kDegToRad, c.lon_deg * kDegToRad, 200.0});
        Rng rng(7, 0, RngStream::kDetector, 0);
        double worst_m = 0;
        for (int a = 0; a < 20; ++a) {
            const glm::dvec3 anchor((rng.uniform() - 0.5) * 4000, (rng.uniform() - 0.5) * 4000,
                                    rng.uniform() * 300);
            EnuToCrsPatch patch;
            patch.build(anchor, frame, to_crs);
            ASSERT_TRUE(patch.valid()) << c.crs << " " << patch.check_error().x;
            // Metres per CRS unit for each output component, from the exact map's local scale.
            const glm::dvec3 e0 = EnuToCrsPatch::exact(anchor, frame, to_crs);
            const glm::dvec3 ex = EnuToCrsPatch::exact(anchor + glm::dvec3(1, 0, 0), frame, to_crs);
            const glm::dvec3 ey = EnuToCrsPatch::exact(anchor + glm::dvec3(0, 1, 0), frame, to_crs);
            const glm::dvec3 scale(
                glm::length(glm::dvec2(ex.x - e0.x, ey.x - e0.x)),
                glm::length(glm::dvec2(ex.y - e0.y, ey.y - e0.y)),
                std::abs(EnuToCrsPatch::exact(anchor + glm::dvec3(0, 0, 1), frame, to_crs).z -
                         e0.z));
            for (int k = 0; k < 200; ++k) {
                glm::dvec3 d;
                do d = glm::dvec3(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 - 1.0;
                while (glm::dot(d, d) > 1.0);
                const glm::dvec3 p = anchor + d * EnuToCrsPatch::kRadiusM;
                ASSERT_TRUE(patch.near(p));
                const glm::dvec3 err = (patch(p) - EnuToCrsPatch::exact(p, frame, to_crs)) / scale;
                worst_m = std::max({worst_m, std::abs(err.x), std::abs(err.y), std::abs(err.z)});
            }
            EXPECT_FALSE(patch.near(anchor + glm::dvec3(EnuToCrsPatch::kRadiusM * 1.01, 0, 0)));
        }
        std::printf("%s at %.1f, %.1f: worst patch error %.2e m\n", c.crs, c.lat_deg, c.lon_deg,
                    worst_m);
        EXPECT_LE(worst_m, 1e-8) << c.crs;
    }
}

// Across the antimeridian a geographic CRS's longitude jumps by 360°: the check point catches the
// patch that straddles it, and the points stage transforms its points exactly.
TEST(CrsPatch, IsInvalidAcrossTheAntimeridian) {
    const GeodeticToCrs to_crs(crs_from_definition("EPSG:4326", "test", "crs"), "EPSG:4326");
    const LocalFrame frame(Geodetic{10.0 * kDegToRad, 179.9999 * kDegToRad, 0.0});
    EnuToCrsPatch across, beside;
    across.build({0, 0, 0}, frame, to_crs);  // the +x stencil point is 50 m east, past 180°
    EXPECT_FALSE(across.valid());
    beside.build({-200, 0, 0}, frame, to_crs);  // 189 m west of 180° at worst: smooth
    EXPECT_TRUE(beside.valid());
}

// The points stage's patch cache: a scan line sweeping back and forth over 300 m re-uses its
// patches (7 for 4096 points), and points scattered 1 km apart build at most one patch per 64
// points, the rest exact, so they never cost much more than exact transforms.
TEST(CrsPatch, CacheReusesPatchesAndBoundsTheirCost) {
    const GeodeticToCrs to_crs(crs_from_definition("EPSG:32617", "test", "crs"), "EPSG:32617");
    const LocalFrame frame(Geodetic{43.0 * kDegToRad, -81.0 * kDegToRad, 300.0});
    CrsPatchCache sweep;
    size_t served = 0;
    for (int i = 0; i < 4096; ++i) {
        const double phase = std::fmod(i / 512.0, 2.0);  // 4 back-and-forth lines
        const glm::dvec3 p((phase < 1 ? phase : 2 - phase) * 300 - 150, 0.01 * i, 0.0);
        if (const EnuToCrsPatch* patch = sweep.find(p, frame, to_crs)) {
            ++served;
            ASSERT_NEAR(glm::length((*patch)(p)-EnuToCrsPatch::exact(p, frame, to_crs)), 0, 1e-8);
        }
    }
    EXPECT_EQ(served, 4096u);
    EXPECT_EQ(sweep.built(), 7u);  // ceil(300 m / 50 m) anchors, the first at the line's start
    CrsPatchCache scattered;
    served = 0;
    for (int i = 0; i < 4096; ++i)
        served += scattered.find(glm::dvec3(1000.0 * (i % 64), 1000.0 * (i / 64), 0), frame,
                                 to_crs) != nullptr;
    EXPECT_LE(scattered.built(), 4096 / CrsPatchCache::kPointsPerPatch + 1);
    EXPECT_EQ(served, scattered.built());
}

// A flying, scanning, bi-static instrument with a lever arm and boresight over a tilted plane.
// The pixels (6 cm at 1200 m) sit inside a top-hat beam, so each is lit evenly and its
// count-weighted return comes from its centre: a pixel's return is the centroid of its lit
// area, which under a steep Gaussian beam would sit centimetres off the pixel-centre ray. 16×16
// samples per pixel make the estimate cover the pixel evenly (with 2×2 jittered samples the
// gathered area's centroid wanders by ~0.07 pixel: millimetres on sloping ground).
std::string scene(const std::string& nav_error) {
    return fmt::format(R"({{
  "scene": {{
    "origin": {{"lat_deg": 45.0, "lon_deg": 7.0, "h_m": 400.0}},
    "geometry": [{{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0.1, -0.05, 1], "half_size_m": 3000, "material": "m"}}],
    "materials": {{"m": {{"reflectance": 0.5}}}}
  }},
  "instrument": {{
    "source": {{"pulse_energy_uj": 10, "pulse_fwhm_ns": 1.0, "beam_profile": "top_hat", "divergence_mrad": 0.3,
               "prf_hz": 10, "position_instr_m": [0.05, 0.12, 0.0]}},
    "receiver": {{"aperture_diameter_m": 0.1, "focal_plane": {{"rows": 3, "cols": 3, "ifov_urad": 50}}}},
    "gate": {{"mode": "range_tracking", "window_ns": 200, "delta_ns": 0.2}}
  }},
  "platform": {{
    "flight_lines": [{{"start_enu_m": [-100, 30, 1200], "heading_deg": 75, "speed_mps": 60, "length_m": 60}}],
    "mount": {{"type": "conical", "off_nadir_deg": 12, "rotation_rate_hz": 1.7}},
    "lever_arm_body_m": [0.8, -0.3, 0.5], "boresight_deg": [0.3, -0.2, 0.5]{}
  }},
  "simulation": {{"photons_per_pulse": 80000, "seed": 3, "samples_per_pixel_side": 16,
                 "gather": {{"radius_pixels": 0.1}}}}
}})",
                       nav_error);
}

struct Point {
    glm::dvec3 from_reported, truth;  // georeferenced with the reported pose; the surface point
    glm::dvec3 error_free;            // georeferenced with the true pose
    glm::dvec3 body_enu;              // true body origin
};

std::vector<Point> simulate_and_georeference(const std::string& json) {
    ConfigDocument doc = ConfigDocument::from_text(json, "georef.json", ".");
    const sim::SimConfig cfg = sim::read_sim_config(doc.root());
    doc.finish();
    sim::Simulator simulator(cfg);
    const sim::CubeHeader h = simulator.cube_header("{}");
    const auto los = simulator.pixel_los_rx();
    auto ws = simulator.make_workspace();
    sim::PulseOutput out;
    const glm::dvec3 n = glm::normalize(glm::dvec3(0.1, -0.05, 1));
    std::vector<Point> points;
    for (uint64_t k = 0; k < cfg.total_pulses(); ++k) {
        simulator.simulate_pulse(k, 0, cfg.tasks[0].start_s + k / cfg.instrument.source.prf_hz, *ws,
                                 out);
        const PulseGeometry rep = pulse_geometry(h, out.record, PoseSource::kReported);
        const PulseGeometry tru = pulse_geometry(h, out.record, PoseSource::kTrue);
        // The true geometry must be what the simulator used.
        EXPECT_LT(glm::length(tru.receiver_enu - out.record.receiver_position_enu), 1e-9);
        EXPECT_LT(glm::length(tru.source_enu - out.record.source_position_enu), 1e-9);
        size_t v = 0;
        for (size_t i = 0; i < out.spans.row.size(); ++i) {
            double sw = 0, swt = 0;
            for (uint32_t b = 0; b < out.spans.length[i]; ++b, ++v) {
                sw += out.spans.values[v];
                swt += out.spans.values[v] * (out.spans.first_bin[i] + b + 0.5) * h.gate_delta_s;
            }
            const double t =
                out.record.gate_start_s + swt / sw;  // the pixel's count-weighted arrival
            const glm::dvec3& l = los[out.spans.row[i] * h.cols + out.spans.col[i]];
            // Where the pixel-centre line of sight meets the plane.
            const glm::dvec3 u = tru.q_enu_from_rx * l;
            const glm::dvec3 truth =
                tru.receiver_enu - glm::dot(n, tru.receiver_enu) / glm::dot(n, u) * u;
            points.push_back({georeference(rep, l, t), truth, georeference(tru, l, t),
                              out.record.platform_position_enu});
        }
    }
    return points;
}

TEST(Georef, PerfectTrajectoryRoundTripIsBelowOneMillimetre) {
    const auto pts = simulate_and_georeference(scene(""));
    ASSERT_GT(pts.size(), 60u);
    double worst = 0;
    for (const auto& p : pts) worst = std::max(worst, glm::length(p.from_reported - p.truth));
    // Left: the second-order difference between the lit pixel's centroid and its centre ray.
    EXPECT_LT(worst, 1e-3) << "worst " << worst << " m";
}

TEST(Georef, PointErrorFollowsTheNavigationError) {
    const glm::dvec3 bias(0.12, -0.2, 0.3);
    const auto pts = simulate_and_georeference(
        scene(R"(, "navigation_error": {"position_bias_m": [0.12, -0.2, 0.3]})"));
    for (const auto& p : pts) EXPECT_LT(glm::length(p.from_reported - p.error_free - bias), 1e-6);
    // A heading bias δ turns the whole instrument rigidly about the vertical through the body
    // origin (clockwise from above), and the range is unchanged: the point moves to
    // body + Rz(−δ)·(p − body) exactly.
    const double d = 0.05 * kDegToRad;
    const auto rot = simulate_and_georeference(
        scene(R"(, "navigation_error": {"attitude_bias_deg": [0, 0, 0.05]})"));
    double max_err = 0;
    for (const auto& p : rot) {
        const glm::dvec3 r = p.error_free - p.body_enu;
        const glm::dvec3 turned(std::cos(-d) * r.x - std::sin(-d) * r.y,
                                std::sin(-d) * r.x + std::cos(-d) * r.y, r.z);
        EXPECT_LT(glm::length(p.from_reported - (p.body_enu + turned)), 1e-6);
        max_err = std::max(max_err, glm::length(p.from_reported - p.error_free));
    }
    EXPECT_GT(max_err, 1200 * std::tan(11 * kDegToRad) * d);  // ~0.2 m: the error does grow
}

}  // namespace
}  // namespace photongate::products
