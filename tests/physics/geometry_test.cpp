// Scan geometry end to end (issue 3): a level platform's nadir return at 2h/c, a scan angle φ
// at 2h/(c·cos φ), roll and scan angle adding, the conical scan's circle of radius h·tan φ, and
// the range-tracking gate keeping the return over hilly terrain. Statistics as in
// range_equation_test.cpp: k = 5 standard errors measured over independent pulses.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>

#include "sim/core/config.h"
#include "sim/core/units.h"
#include "sim/sim_stage.h"
#include "tests/physics/support.h"

namespace photongate::test {
namespace {

// A flat plane at z = 0 and a single-pixel receiver wide enough to hold the whole footprint.
// The gather radius (0.1 pixel) keeps every photon of the footprint (> 4σ) farther than one
// radius from the pixel's edge, where the estimate is unbiased; with the default 0.5 pixel
// the disks of off-centre photons would reach past the pixel and weight the centre
// (a µm-level range bias that the 5·SE checks below do see).
std::string scan_scene(double h, const std::string& platform, const std::string& tasks,
                       int pulses_photons = 50000) {
    const double t0 = 2 * h / kSpeedOfLight_mps * 1e9;
    return fmt::format(R"({{
  "scene": {{
    "origin": {{"lat_deg": 40.0, "lon_deg": -105.0, "h_m": 1600.0}},
    "geometry": [{{"type": "plane", "point_enu_m": [0, 0, 0], "half_size_m": 5000, "material": "m"}}],
    "materials": {{"m": {{"reflectance": 0.4}}}}
  }},
  "instrument": {{
    "source": {{"pulse_energy_uj": 10, "pulse_fwhm_ns": 1.0, "divergence_mrad": 0.3, "prf_hz": 200}},
    "receiver": {{"aperture_diameter_m": 0.1, "focal_plane": {{"rows": 1, "cols": 1, "ifov_urad": 1500}}}},
    "gate": {{"mode": "range_tracking", "window_ns": 400, "delta_ns": 0.1, "start_ns": {}}}
  }},
  "platform": {},
  {}
  "simulation": {{"photons_per_pulse": {}, "seed": 5, "samples_per_pixel_side": 16,
                 "gather": {{"radius_pixels": 0.1}}}}
}})",
                       std::floor(t0 - 200), platform, tasks, pulses_photons);
}

struct PulseReturn {
    double mean_s = 0, total = 0;
    sim::PulseRecord record;
};

std::vector<PulseReturn> run(const std::string& json) {
    ConfigDocument doc = ConfigDocument::from_text(json, "scan.json", PHOTONGATE_SOURCE_DIR);
    const sim::SimConfig cfg = sim::read_sim_config(doc.root());
    doc.finish();
    sim::Simulator simulator(cfg);
    auto ws = simulator.make_workspace();
    sim::PulseOutput out;
    std::vector<PulseReturn> r;
    uint64_t index = 0;
    for (size_t t = 0; t < cfg.tasks.size(); ++t)
        for (uint64_t k = 0; k < cfg.tasks[t].pulses; ++k, ++index) {
            simulator.simulate_pulse(index, uint32_t(t),
                                     cfg.tasks[t].start_s + k / cfg.instrument.source.prf_hz, *ws,
                                     out);
            double sw = 0, swt = 0;
            size_t v = 0;
            for (size_t i = 0; i < out.spans.row.size(); ++i)
                for (uint32_t b = 0; b < out.spans.length[i]; ++b, ++v) {
                    sw += out.spans.values[v];
                    swt += out.spans.values[v] * (out.spans.first_bin[i] + b + 0.5) *
                           cfg.instrument.gate.delta_s;
                }
            r.push_back({out.record.gate_start_s + (sw > 0 ? swt / sw : 0.0), sw, out.record});
        }
    return r;
}

// Mean arrival of a beam at off-nadir angle φ on flat ground from height h: by symmetry the
// same as a nadir beam onto a plane tilted by φ at range h/cos φ (exact radiometric integral).
double expected_arrival(double h, double phi_rad) {
    PlaneScenario s;
    s.range_m = h / std::cos(phi_rad);
    s.tilt_deg = phi_rad / kDegToRad;
    s.divergence_mrad = 0.3;
    s.rows = s.cols = 1;
    s.ifov_urad = 1500;
    return expected_plane_return(s).mean_s;
}

MeanSe arrival_residuals(const std::vector<PulseReturn>& r, const std::vector<double>& expect) {
    std::vector<double> d;
    for (size_t i = 0; i < r.size(); ++i) d.push_back(r[i].mean_s - expect[i]);
    return mean_se(d);
}

TEST(ScanGeometry, NadirReturnFromLevelFlightIsTwoHOverC) {
    for (double h : {350.0, 1200.0}) {
        const auto r =
            run(scan_scene(h,
                           fmt::format(R"({{"flight_lines": [{{"start_enu_m": [-100, 20, {}],
            "heading_deg": 30, "speed_mps": 70, "length_m": 200}}]}})",
                                       h),
                           R"("tasks": [{"start_s": 0.5, "pulses": 10}],)"));
        std::vector<double> e(r.size(), expected_arrival(h, 0.0));
        EXPECT_NEAR(e[0], 2 * h / kSpeedOfLight_mps, 1e-12);
        const MeanSe m = arrival_residuals(r, e);
        EXPECT_NEAR(m.mean, 0.0, kSigmas * m.se) << "h " << h;
        for (const auto& p : r) EXPECT_GT(p.total, 0.0);
    }
}

TEST(ScanGeometry, ScanAngleReturnsAtTwoHOverCCosPhi) {
    const double h = 800.0;
    for (double phi_deg : {7.5, 22.0, 35.0}) {
        const auto r = run(scan_scene(h,
                                      fmt::format(R"({{"static": {{"position_enu_m": [0, 0, {}]}},
            "mount": {{"type": "static", "angle_deg": {}}}}})",
                                                  h, phi_deg),
                                      R"("tasks": [{"pulses": 8}],)"));
        const double phi = phi_deg * kDegToRad;
        const double e = expected_arrival(h, phi);
        EXPECT_NEAR(e, 2 * h / (kSpeedOfLight_mps * std::cos(phi)),
                    1e-12);  // footprint term < 1 ps
        const MeanSe m = arrival_residuals(r, std::vector<double>(r.size(), e));
        EXPECT_NEAR(m.mean, 0.0, kSigmas * m.se) << "phi " << phi_deg;
    }
}

TEST(ScanGeometry, SinusoidalScanFollowsItsAngleEveryPulse) {
    const double h = 600.0, amp = 20.0, rate = 3.0;
    const auto r = run(scan_scene(h,
                                  fmt::format(R"({{"static": {{"position_enu_m": [0, 0, {}]}},
        "mount": {{"type": "sinusoidal", "amplitude_deg": {}, "scan_rate_hz": {}, "phase_deg": 10}}}})",
                                              h, amp, rate),
                                  R"("tasks": [{"start_s": 0.0, "stop_s": 0.3}],)", 20000));
    ASSERT_GT(r.size(), 20u);
    std::vector<double> e;
    for (const auto& p : r) {
        const double theta =
            amp * kDegToRad * std::sin(2 * kPi * rate * p.record.emission_time_s + 10 * kDegToRad);
        EXPECT_NEAR(p.record.mount_angles_rad.x, theta, 1e-12);
        e.push_back(expected_arrival(h, std::abs(theta)));
    }
    const MeanSe m = arrival_residuals(r, e);
    EXPECT_NEAR(m.mean, 0.0, kSigmas * m.se);
}

TEST(ScanGeometry, RollAndScanAngleAdd) {
    const double h = 900.0;
    for (auto [roll, scan] :
         {std::pair{5.0, 12.0}, std::pair{-8.0, 20.0}, std::pair{15.0, -15.0}}) {
        const auto r = run(
            scan_scene(h,
                       fmt::format(R"({{"static": {{"position_enu_m": [0, 0, {}], "roll_deg": {},
            "heading_deg": 45}}, "mount": {{"type": "static", "angle_deg": {}}}}})",
                                   h, roll, scan),
                       R"("tasks": [{"pulses": 6}],)"));
        const double e = expected_arrival(h, std::abs(roll + scan) * kDegToRad);
        const MeanSe m = arrival_residuals(r, std::vector<double>(r.size(), e));
        EXPECT_NEAR(m.mean, 0.0, kSigmas * m.se) << "roll " << roll << " scan " << scan;
    }
}

TEST(ScanGeometry, ConicalScanTracesACircleOfRadiusHTanPhi) {
    const double h = 700.0, phi_deg = 15.0;
    const auto r = run(scan_scene(
        h,
        fmt::format(R"({{"static": {{"position_enu_m": [30, -40, {}], "heading_deg": 120}},
        "mount": {{"type": "conical", "off_nadir_deg": {}, "rotation_rate_hz": 2.5}}}})",
                    h, phi_deg),
        R"("tasks": [{"start_s": 0.0, "stop_s": 0.4}],)", 20000));
    ASSERT_GT(r.size(), 50u);
    const double phi = phi_deg * kDegToRad;
    // Each return placed along the receiver axis at range c·t/2: the measured ground point. Its
    // distance from nadir is R·sin(angle) with R from the measured time; compare R with the
    // exact expectation and the angle with φ.
    const double r_expect = 0.5 * kSpeedOfLight_mps * expected_arrival(h, phi);
    std::vector<double> radius_err, azimuth;
    for (const auto& p : r) {
        const glm::dvec3 axis = p.record.q_enu_from_rx * glm::dvec3(0, 0, 1);
        const glm::dvec3 g =
            p.record.receiver_position_enu + 0.5 * kSpeedOfLight_mps * p.mean_s * axis;
        const glm::dvec3 g_exp = p.record.receiver_position_enu + r_expect * axis;
        EXPECT_NEAR(std::acos(-axis.z), phi, 1e-9);
        const double rad = glm::length(glm::dvec2(g - glm::dvec3(30, -40, 0)));
        radius_err.push_back(rad - glm::length(glm::dvec2(g_exp - glm::dvec3(30, -40, 0))));
        EXPECT_NEAR(g.z, 0.0, 0.01);  // the return lies on the ground (1 cm: 67 ps at this SE)
        azimuth.push_back(std::atan2(g.y + 40, g.x - 30));
    }
    const MeanSe m = mean_se(radius_err);
    EXPECT_NEAR(m.mean, 0.0, kSigmas * m.se);
    EXPECT_NEAR(r_expect * std::sin(phi), h * std::tan(phi), 1e-4);  // closed form, footprint term
    // The azimuth advances by 2π·rate/PRF per pulse (the beam circles the nadir point).
    const double step = 2 * kPi * 2.5 / 200.0;
    for (size_t i = 1; i < azimuth.size(); ++i) {
        double d = azimuth[i] - azimuth[i - 1];
        d -= 2 * kPi * std::round(d / (2 * kPi));
        EXPECT_NEAR(std::abs(d), step, 1e-6);
    }
}

TEST(RangeTrackingGate, KeepsTheSurfaceReturnOverHillyTerrain) {
    const std::string json = fmt::format(R"({{
  "scene": {{
    "origin": {{"lat_deg": 43.0, "lon_deg": -81.0, "h_m": 300.0}},
    "geometry": [{{"type": "dem", "path": "examples/hills/hills_dem.tif", "material": "g"}}],
    "materials": {{"g": {{"reflectance": 0.4}}}}
  }},
  "instrument": {{
    "source": {{"pulse_energy_uj": 5, "pulse_fwhm_ns": 2.0, "divergence_mrad": 0.5, "prf_hz": 50}},
    "receiver": {{"aperture_diameter_m": 0.1, "focal_plane": {{"rows": 4, "cols": 4, "ifov_urad": 200}}}},
    "gate": {{"mode": "range_tracking", "window_ns": 40, "delta_ns": 0.25}}
  }},
  "platform": {{"flight_lines": [{{"start_enu_m": [-150, -20, 400], "heading_deg": 80, "speed_mps": 60, "length_m": 300}}],
               "mount": {{"type": "sinusoidal", "amplitude_deg": 18, "scan_rate_hz": 1.3}}}},
  "simulation": {{"photons_per_pulse": 5000, "seed": 2, "max_bounces": 1}}
}})");
    ConfigDocument doc = ConfigDocument::from_text(json, "hills.json", PHOTONGATE_SOURCE_DIR);
    const sim::SimConfig cfg = sim::read_sim_config(doc.root());
    doc.finish();
    sim::Simulator simulator(cfg);
    auto ws = simulator.make_workspace();
    sim::PulseOutput out;
    const uint32_t n_bins = cfg.instrument.gate.n_bins;
    double min_start = 1e9, max_start = 0;
    ASSERT_GT(cfg.total_pulses(), 200u);
    for (uint64_t k = 0; k < cfg.total_pulses(); ++k) {
        simulator.simulate_pulse(k, 0, cfg.tasks[0].start_s + k / cfg.instrument.source.prf_hz, *ws,
                                 out);
        ASSERT_FALSE(out.spans.row.empty()) << "pulse " << k << " lost its return";
        for (size_t i = 0; i < out.spans.row.size(); ++i) {
            EXPECT_GT(out.spans.first_bin[i], 0u)
                << "pulse " << k << ": return clipped at the window start";
            EXPECT_LT(out.spans.first_bin[i] + out.spans.length[i], n_bins)
                << "pulse " << k << ": clipped at the end";
        }
        min_start = std::min(min_start, out.record.gate_start_s);
        max_start = std::max(max_start, out.record.gate_start_s);
    }
    // The terrain and the scan move the return by far more than the 40 ns window.
    EXPECT_GT(max_start - min_start, 40e-9);
}

}  // namespace
}  // namespace photongate::test
