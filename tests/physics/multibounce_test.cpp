// Multiple scattering: Russian roulette keeps the expected energy at every bounce (white-furnace
// box), and a wall standing on a floor returns later second-bounce light without ever returning
// more than the albedo allows.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>

#include "sim/core/config.h"
#include "sim/photon/scatter.h"
#include "sim/sim_config.h"
#include "sim/sim_stage.h"
#include "sim/trace/embree_scene.h"
#include "tests/physics/support.h"

namespace photongate::test {
namespace {

// Six overlapping planes: a closed box of side 20 m around the source.
std::string box_scene(const std::string& material, int max_bounces) {
    return fmt::format(R"({{
  "scene": {{
    "origin": {{"lat_deg": 10.0, "lon_deg": 20.0, "h_m": 0.0}},
    "geometry": [
      {{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, 0, 1], "half_size_m": 10.5, "material": "w"}},
      {{"type": "plane", "point_enu_m": [0, 0, 20], "normal_enu": [0, 0, -1], "half_size_m": 10.5, "material": "w"}},
      {{"type": "plane", "point_enu_m": [10, 0, 10], "normal_enu": [-1, 0, 0], "half_size_m": 10.5, "material": "w"}},
      {{"type": "plane", "point_enu_m": [-10, 0, 10], "normal_enu": [1, 0, 0], "half_size_m": 10.5, "material": "w"}},
      {{"type": "plane", "point_enu_m": [0, 10, 10], "normal_enu": [0, -1, 0], "half_size_m": 10.5, "material": "w"}},
      {{"type": "plane", "point_enu_m": [0, -10, 10], "normal_enu": [0, 1, 0], "half_size_m": 10.5, "material": "w"}}],
    "materials": {{"w": {}}}
  }},
  "instrument": {{
    "source": {{"pulse_energy_uj": 1, "pulse_fwhm_ns": 1, "divergence_mrad": 1}},
    "receiver": {{"aperture_diameter_m": 0.1, "focal_plane": {{"rows": 1, "cols": 1, "ifov_urad": 100}}}},
    "gate": {{"start_ns": 0, "stop_ns": 100000, "delta_ns": 10}}
  }},
  "platform": {{"static": {{"position_enu_m": [0, 0, 10]}}}},
  "tasks": [{{"pulses": 1}}],
  "simulation": {{"photons_per_pulse": 100000, "max_bounces": {}}}
}})",
                       material, max_bounces);
}

// The forward pass's energy per bounce in the closed box, N0·a^k for materials whose albedo a is
// the same at every incidence (the Lambertian; the Oren–Nayar, whose albedo is its reflectance;
// glossy with F0 = 1 or a white base, whose albedo is 1). Roulette on the albedo, weight
// (f·cos/pdf)/a: the expectation holds whatever the BRDF's shape. SE from 20 batches of photons.
// (Mirrors store no photons; the periscope in brdf_return_test.cpp checks their R.)
void expect_box_energy(const std::string& material, double a, int bounces) {
    ConfigDocument doc = ConfigDocument::from_text(box_scene(material, bounces), "box.json", ".");
    const sim::SimConfig cfg = sim::read_sim_config(doc.root());
    doc.finish();
    const sim::Scene scene = sim::build_scene(cfg.scene, std::nullopt);
    const sim::EmbreeScene tracer(scene);
    sim::ForwardPassParams p;
    p.tracer = &tracer;
    p.scene = &scene;
    p.emitter = sim::Emitter(cfg.instrument.source, {0, 0, 10},
                             glm::angleAxis(3.14159265358979, glm::dvec3(1, 0, 0)));
    p.receiver_enu = {0, 0, 10};
    constexpr int kBatches = 20, kPerBatch = 5000;
    const double n = double(kBatches) * kPerBatch, n0 = cfg.instrument.source.photons_per_pulse();
    p.weight_per_photon = n0 / n;
    p.max_bounces = uint32_t(bounces);
    p.seed = 3;
    p.pulse = 0;
    std::vector<std::vector<double>> w(size_t(bounces), std::vector<double>(kBatches, 0.0));
    for (int b = 0; b < kBatches; ++b) {
        sim::PhotonStore store;
        sim::ForwardStats stats;
        sim::trace_photon_batch(p, uint64_t(b) * kPerBatch, kPerBatch, store, stats);
        EXPECT_EQ(stats.escaped, 0u) << "the box leaks";
        for (size_t i = 0; i < store.size(); ++i) w[store.bounce[i]][size_t(b)] += store.weight[i];
    }
    for (int k = 0; k < bounces; ++k) {
        double s = 0, s2 = 0;
        for (double x : w[size_t(k)]) s += x, s2 += x * x;
        const double mean = s / kBatches,
                     sd = std::sqrt(std::max(0.0, s2 / kBatches - mean * mean) * kBatches /
                                    (kBatches - 1));
        const double total = s,
                     se = sd * std::sqrt(double(kBatches));  // SE of the sum over batches
        // k = 5 with a Student t on 19 degrees of freedom: false failure ~1e-4 per check.
        EXPECT_NEAR(total, n0 * std::pow(a, k), 5 * se + 1e-9 * n0) << material << " bounce " << k;
    }
}

TEST(RussianRoulette, WhiteFurnaceBoxKeepsRhoToTheKEnergyAtEveryBounce) {
    expect_box_energy(R"({"brdf": "lambertian", "reflectance": 0.7})", 0.7, 8);
}

TEST(RussianRoulette, EveryBrdfKeepsItsAlbedoToTheKEnergyInTheBox) {
    expect_box_energy(R"({"brdf": "oren_nayar", "reflectance": 0.75, "roughness": 0.8})", 0.75, 6);
    expect_box_energy(R"({"brdf": "glossy", "specular_reflectance": 1.0, "roughness": 0.3})", 1.0,
                      6);
    expect_box_energy(
        R"({"brdf": "glossy", "specular_reflectance": 0.04, "roughness": 0.5, "diffuse_reflectance": 1.0})",
        1.0, 6);
}

// A 100 m wall standing on a floor, 1 m east of nadir, seen from h above: a 16×16 array whose
// field of view covers both, so second-bounce light (floor → wall → receiver and back) arrives
// after the direct return.
std::string wall_scene(double rho, double h, const char* estimator, int pulses, long photons) {
    return fmt::format(R"({{
  "scene": {{
    "origin": {{"lat_deg": 43.0, "lon_deg": -77.6, "h_m": 150.0}},
    "geometry": [
      {{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, 0, 1], "half_size_m": 50, "material": "m"}},
      {{"type": "plane", "point_enu_m": [1.0, 0, 50], "normal_enu": [-1, 0, 0], "half_size_m": 50, "material": "m"}}],
    "materials": {{"m": {{"brdf": "lambertian", "reflectance": {}}}}}
  }},
  "instrument": {{
    "source": {{"pulse_energy_uj": 10, "pulse_fwhm_ns": 1, "divergence_mrad": 2}},
    "receiver": {{"aperture_diameter_m": 0.1, "focal_plane": {{"rows": 16, "cols": 16, "ifov_urad": 2000}}}},
    "gate": {{"start_ns": 600, "stop_ns": 760, "delta_ns": 0.2}}
  }},
  "platform": {{"static": {{"position_enu_m": [0, 0, {}]}}}},
  "tasks": [{{"pulses": {}}}],
  "simulation": {{"photons_per_pulse": {}, "seed": 11, "max_bounces": 6, "estimator": "{}",
                 "gather": {{"radius_m": 0.1}}}}
}})",
                       rho, h, pulses, photons, estimator);
}

TEST(WallOnFloor, SecondBounceArrivesLaterAndNeverExceedsTheAlbedoBound) {
    const double rho = 0.9, h = 100.0;
    const std::string json = wall_scene(rho, h, "photon_map", 4, 100000);
    ConfigDocument doc = ConfigDocument::from_text(json, "wall.json", ".");
    const sim::SimConfig cfg = sim::read_sim_config(doc.root());
    doc.finish();
    sim::Simulator simulator(cfg);
    auto ws = simulator.make_workspace();
    sim::PulseOutput out;
    const double n0 = cfg.instrument.source.photons_per_pulse();
    const double area = 0.25 * kPi * 0.01;
    const double direct_s = 2 * h / kSpeedOfLight_mps;
    const double sigma = 1e-9 / 2.3548200450309493;
    for (uint64_t pulse = 0; pulse < 4; ++pulse) {
        simulator.simulate_pulse(pulse, 0, 0.0, *ws, out);
        double late = 0, total = 0;
        size_t v = 0;
        for (size_t i = 0; i < out.spans.row.size(); ++i)
            for (uint32_t b = 0; b < out.spans.length[i]; ++b, ++v) {
                const double t = 600e-9 + (out.spans.first_bin[i] + b) * 0.2e-9;
                total += out.spans.values[v];
                // Direct light is over by 8σ of the pulse plus the footprint's 0.2 m of range
                // spread.
                if (t > direct_s + 8 * sigma + 2 * 0.5 / kSpeedOfLight_mps)
                    late += out.spans.values[v];
            }
        EXPECT_GT(late, 1e-4 * total) << "no second-bounce returns";
        // Every interaction sends at most ρ^k of N0 toward the receiver, Lambertian, from no
        // closer than the floor (range h − 50 m at most: the wall top). Sum over k of ρ^k.
        const double bound = n0 * (rho / kPi) * area / ((h - 50) * (h - 50)) * (1.0 / (1.0 - rho));
        EXPECT_LT(total, bound);
    }
}

// The direct + indirect estimator against the pure photon map where light bounces: the total,
// the direct part (before the end of the first-bounce return) and the late (second-bounce and
// later) part agree within 5 standard errors of the difference (each from the pulse-to-pulse
// scatter of its own run; the two runs share their photon paths, which only makes the check
// conservative).
TEST(WallOnFloor, DirectPlusIndirectAgreesWithThePhotonMap) {
    const double rho = 0.9, h = 100.0;
    const int pulses = 10;
    const double direct_end_s =
        2 * h / kSpeedOfLight_mps + 8 * 1e-9 / 2.3548200450309493 + 2 * 0.5 / kSpeedOfLight_mps;
    struct Parts {
        std::vector<double> total, early, late;
    };
    auto run = [&](const char* estimator) {
        ConfigDocument doc = ConfigDocument::from_text(
            wall_scene(rho, h, estimator, pulses, 100000), "wall.json", ".");
        const sim::SimConfig cfg = sim::read_sim_config(doc.root());
        doc.finish();
        sim::Simulator simulator(cfg);
        auto ws = simulator.make_workspace();
        sim::PulseOutput out;
        Parts p;
        for (int pulse = 0; pulse < pulses; ++pulse) {
            simulator.simulate_pulse(uint64_t(pulse), 0, 0.0, *ws, out);
            double early = 0, late = 0;
            size_t v = 0;
            for (size_t i = 0; i < out.spans.row.size(); ++i)
                for (uint32_t b = 0; b < out.spans.length[i]; ++b, ++v) {
                    const double t = 600e-9 + (out.spans.first_bin[i] + b + 0.5) * 0.2e-9;
                    (t > direct_end_s ? late : early) += out.spans.values[v];
                }
            p.total.push_back(early + late), p.early.push_back(early), p.late.push_back(late);
        }
        return p;
    };
    const Parts di = run("direct_indirect"), pm = run("photon_map");
    auto agree = [&](const std::vector<double>& a, const std::vector<double>& b, const char* what) {
        const MeanSe ma = mean_se(a), mb = mean_se(b);
        const double se = std::hypot(ma.se, mb.se);
        EXPECT_NEAR(ma.mean, mb.mean, 5 * se) << what;
        EXPECT_LT(se, 0.05 * mb.mean) << what << ": too noisy to mean anything";
        return se / mb.mean;
    };
    agree(di.total, pm.total, "total");
    agree(di.early, pm.early, "first-bounce window");
    agree(di.late, pm.late, "second-bounce window");
    // The direct estimator removes the density-estimation noise of the first bounce (measured
    // on this scene's first bounce alone: 1.5 % per pulse with its 3×3 beam samples against the
    // photon map's 6.9 % with 10⁵ photons; the early window also holds some second-bounce light,
    // whose photon noise both share).
    EXPECT_LT(mean_se(di.early).se, 0.5 * mean_se(pm.early).se);
}

// Shadows: a bi-static source 20 m east of the receiver, tilted to light the receiver's view,
// and a 10 × 10 m roof 10 m above the floor. The receiver sees a strip of floor west of the
// roof that the roof hides from the source (x from −7.8 to −5.6 m, ~10 % of the view): with a
// shadow ray per sample the direct solver leaves it dark, as the photon map does (photons
// never land there). Single bounce, so both estimators hold the same light; the totals agree
// within 5 SE, and the shadowed strip's share is far outside that.
TEST(Shadows, DirectSolverShadowRaysMatchThePhotonMap) {
    auto scene = [](const char* estimator) {
        return fmt::format(R"({{
  "scene": {{
    "origin": {{"lat_deg": 43.0, "lon_deg": -77.6, "h_m": 150.0}},
    "geometry": [
      {{"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, 0, 1], "half_size_m": 60, "material": "m"}},
      {{"type": "plane", "point_enu_m": [0, 0, 10], "normal_enu": [0, 0, 1], "half_size_m": 5, "material": "m"}}],
    "materials": {{"m": {{"brdf": "lambertian", "reflectance": 0.5}}}}
  }},
  "instrument": {{
    "source": {{"pulse_energy_uj": 10, "pulse_fwhm_ns": 2, "beam_profile": "top_hat", "divergence_mrad": 150,
               "position_instr_m": [0, 20, 0], "pointing_instr_deg": [11.31, 0, 0]}},
    "receiver": {{"aperture_diameter_m": 0.1, "focal_plane": {{"rows": 16, "cols": 16, "ifov_urad": 10000}}}},
    "gate": {{"start_ns": 560, "stop_ns": 760, "delta_ns": 1}}
  }},
  "platform": {{"static": {{"position_enu_m": [0, 0, 100]}}}},
  "tasks": [{{"pulses": 8}}],
  "simulation": {{"photons_per_pulse": 400000, "seed": 5, "max_bounces": 1, "estimator": "{}",
                 "gather": {{"radius_m": 0.1}}}}
}})",
                           estimator);
    };
    const auto di = run_pulses(scene("direct_indirect")), pm = run_pulses(scene("photon_map"));
    std::vector<double> a, b;
    for (const auto& t : di) a.push_back(t.total);
    for (const auto& t : pm) b.push_back(t.total);
    const MeanSe ma = mean_se(a), mb = mean_se(b);
    const double se = std::hypot(ma.se, mb.se);
    EXPECT_NEAR(ma.mean, mb.mean, 5 * se);
    EXPECT_LT(5 * se, 0.03 * mb.mean) << "the check could not see the ~10 % shadowed strip";
}

// The indirect pilot: a shallow valley (two planes 2° off level) bounces almost nothing onto
// itself, so the pilot's upper bound is under the default 1 % and every pulse skips its
// photon pass; the counts it leaves out (the same scene with min_share 0) are within that bound
// plus 5 SE. The wall on its floor bounces plenty: no pulse skips.
TEST(IndirectPilot, SkipsOnlyNegligibleIndirectLightAndLeavesLessThanItsBound) {
    auto valley = [](double min_share) {
        const double t = 2.0 * kDegToRad;
        return fmt::format(R"({{
  "scene": {{
    "origin": {{"lat_deg": 43.0, "lon_deg": -77.6, "h_m": 150.0}},
    "geometry": [
      {{"type": "plane", "point_enu_m": [-25, 0, 0.873], "normal_enu": [{}, 0, {}], "half_size_m": 25, "material": "m"}},
      {{"type": "plane", "point_enu_m": [25, 0, 0.873], "normal_enu": [{}, 0, {}], "half_size_m": 25, "material": "m"}}],
    "materials": {{"m": {{"brdf": "lambertian", "reflectance": 0.9}}}}
  }},
  "instrument": {{
    "source": {{"pulse_energy_uj": 10, "pulse_fwhm_ns": 1, "divergence_mrad": 20}},
    "receiver": {{"aperture_diameter_m": 0.1, "focal_plane": {{"rows": 8, "cols": 8, "ifov_urad": 10000}}}},
    "gate": {{"start_ns": 600, "stop_ns": 760, "delta_ns": 0.5}}
  }},
  "platform": {{"static": {{"position_enu_m": [0, 0, 100]}}}},
  "tasks": [{{"pulses": 8}}],
  "simulation": {{"photons_per_pulse": 200000, "seed": 3, "max_bounces": 3,
                 "indirect": {{"min_share": {}, "pilot_photons": 2048}}}}
}})",
                           std::sin(t), std::cos(t), -std::sin(t), std::cos(t), min_share);
    };
    auto run = [](const std::string& json, std::vector<double>& totals,
                  std::vector<double>& bounds) {
        ConfigDocument doc = ConfigDocument::from_text(json, "pilot.json", ".");
        const sim::SimConfig cfg = sim::read_sim_config(doc.root());
        doc.finish();
        sim::Simulator simulator(cfg);
        auto ws = simulator.make_workspace();
        sim::PulseOutput out;
        int skipped = 0;
        for (uint64_t p = 0; p < cfg.total_pulses(); ++p) {
            simulator.simulate_pulse(p, 0, 0.0, *ws, out);
            totals.push_back(out.spans.total_counts);
            bounds.push_back(out.indirect_share_bound);
            skipped += out.indirect_skipped;
        }
        return skipped;
    };
    std::vector<double> skip_tot, skip_bound, full_tot, full_bound;
    EXPECT_EQ(run(valley(0.01), skip_tot, skip_bound), 8);
    EXPECT_EQ(run(valley(0.0), full_tot, full_bound), 0);
    double worst_bound = 0;
    for (double b : skip_bound) {
        EXPECT_GT(b, 0.0);
        worst_bound = std::max(worst_bound, b);
    }
    // Both runs share every pulse's direct part exactly (same streams), so the per-pulse
    // difference is that pulse's indirect part: paired, its SE is the indirect estimate's own.
    std::vector<double> left;
    for (size_t p = 0; p < skip_tot.size(); ++p) left.push_back(full_tot[p] - skip_tot[p]);
    const MeanSe ml = mean_se(left), ms = mean_se(skip_tot);
    EXPECT_GE(ml.mean, -5 * ml.se);  // the skipped light is light
    EXPECT_LE(ml.mean, worst_bound * ms.mean + 5 * ml.se);
    EXPECT_LT(5 * ml.se, worst_bound * ms.mean)
        << "the check must be able to see a share at the bound";
    std::printf("valley: pilot bound up to %.4f; indirect left out %.5f ± %.5f of the total\n",
                worst_bound, ml.mean / ms.mean, ml.se / ms.mean);
    std::vector<double> wall_tot, wall_bound;
    EXPECT_EQ(run(wall_scene(0.9, 100.0, "direct_indirect", 4, 20000), wall_tot, wall_bound), 0);
    for (double b : wall_bound) EXPECT_GT(b, 0.01);
}

}  // namespace
}  // namespace photongate::test
