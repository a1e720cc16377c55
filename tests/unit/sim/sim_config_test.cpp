#include "sim/sim_config.h"

#include <gtest/gtest.h>

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sim/core/config.h"
#include "sim/core/error.h"
#include "sim/core/units.h"
#include "tests/support/test_support.h"

namespace photongate::sim {
namespace {

constexpr const char* kFile = "flat_plane/scene.json";

// DESIGN §4 example, as in examples/flat_plane/scene.json.
constexpr const char* kScene = R"(// A flat Lambertian plane seen at nadir from 1000 m.
{
  "scene": {
    "origin": {"lat_deg": 43.0, "lon_deg": -77.6, "h_m": 150.0},
    "geometry": [
      {"type": "plane", "point_enu_m": [0, 0, 0], "normal_enu": [0, 0, 1],
       "half_size_m": 200, "material": "soil"}
    ],
    "materials": {"soil": {"brdf": "lambertian", "reflectance": 0.3}},
    "atmosphere": {"extinction_per_m": 0.0, "backscatter_per_m_sr": 0.0}
  },
  "instrument": {
    "source": {"wavelength_nm": 1064, "pulse_energy_uj": 10, "pulse_shape": "gaussian",
               "pulse_fwhm_ns": 1.0, "beam_profile": "gaussian", "divergence_mrad": 0.5,
               "prf_hz": 20000, "position_instr_m": [0, 0, 0]},
    "receiver": {"aperture_diameter_m": 0.1, "optics_transmission": 0.8,
                 "position_instr_m": [0, 0, 0],
                 "focal_plane": {"rows": 32, "cols": 32, "ifov_urad": 50}},
    "gate": {"start_ns": 6600, "stop_ns": 6750, "delta_ns": 0.1}
  },
  "platform": {"static": {"position_enu_m": [0, 0, 1000],
                          "roll_deg": 0, "pitch_deg": 0, "heading_deg": 0}},
  "tasks": [{"start_s": 0.0, "pulses": 4}],
  "simulation": {"photons_per_pulse": 200000, "seed": 1}
})";

ConfigDocument scene_doc(const std::vector<std::string>& sets = {}) {
    ConfigDocument doc = ConfigDocument::from_text(kScene, kFile, "/scenes/flat_plane");
    for (const auto& s : sets) doc.apply_override(s);
    return doc;
}

// read_sim_config then finish(), as `photongate simulate` does.
SimConfig read_all(ConfigDocument& doc) {
    SimConfig c = read_sim_config(doc.root());
    doc.finish();
    return c;
}

using photongate::test::config_error_of;

using photongate::test::expect_names_all;

// The example scene with one key's text replaced.
std::string scene_with(const std::string& from, const std::string& to) {
    std::string s = kScene;
    const size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return s.replace(at, from.size(), to);
}

TEST(SimConfig, ExampleSceneConvertsEveryUnitOnce) {
    ConfigDocument doc = scene_doc();
    const SimConfig c = read_all(doc);
    const SourceConfig& src = c.instrument.source;
    EXPECT_DOUBLE_EQ(src.pulse_energy.value(), 1e-5);  // 10 uJ
    EXPECT_DOUBLE_EQ(src.wavelength.value(), 1.064e-6);
    EXPECT_DOUBLE_EQ(src.divergence.value(), 5e-4);  // 0.5 mrad
    EXPECT_DOUBLE_EQ(src.prf_hz, 20000.0);
    EXPECT_EQ(src.beam, BeamProfile::kGaussian);
    EXPECT_STREQ(src.pulse.name(), "gaussian");
    EXPECT_NEAR(src.pulse.fwhm_s(), 1e-9, 1e-21);
    EXPECT_NEAR(src.pulse.stddev_s(), 1e-9 / (2 * std::sqrt(2 * std::log(2.0))), 1e-21);

    const GateConfig& g = c.instrument.gate;
    EXPECT_DOUBLE_EQ(g.delta_s, 1e-10);  // 0.1 ns
    EXPECT_DOUBLE_EQ(g.start_s, 6.6e-6);
    EXPECT_EQ(g.n_bins, 1500u);  // (6750 − 6600) / 0.1
    EXPECT_NEAR(g.stop_s, 6.75e-6, 1e-18);

    const ReceiverConfig& rx = c.instrument.receiver;
    EXPECT_DOUBLE_EQ(rx.aperture_diameter_m, 0.1);
    EXPECT_DOUBLE_EQ(rx.optics_transmission, 0.8);
    EXPECT_EQ(rx.focal_plane.rows, 32u);
    EXPECT_EQ(rx.focal_plane.cols, 32u);
    EXPECT_DOUBLE_EQ(rx.focal_plane.ifov_x_rad, 5e-5);  // 50 urad
    EXPECT_DOUBLE_EQ(rx.focal_plane.ifov_y_rad, 5e-5);

    EXPECT_DOUBLE_EQ(c.scene.origin.lat_rad, 43.0 * kPi / 180);
    EXPECT_DOUBLE_EQ(c.scene.origin.lon_rad, -77.6 * kPi / 180);
    EXPECT_DOUBLE_EQ(c.scene.origin.h_m, 150.0);
    ASSERT_EQ(c.scene.geometry.size(), 1u);
    const PlaneGeometry& plane = std::get<PlaneGeometry>(c.scene.geometry[0]);
    EXPECT_DOUBLE_EQ(plane.half_size_m, 200.0);
    EXPECT_EQ(c.scene.materials.name(plane.material), "soil");
    EXPECT_DOUBLE_EQ(std::get<LambertianMaterial>(c.scene.materials[plane.material]).reflectance,
                     0.3);

    const StaticPose& pose = std::get<StaticPose>(c.platform.motion);
    EXPECT_EQ(pose.position_enu, glm::dvec3(0, 0, 1000));
    ASSERT_EQ(c.tasks.size(), 1u);
    EXPECT_EQ(c.total_pulses(), 4u);
    EXPECT_EQ(c.simulation.photons_per_pulse, 200000u);
    EXPECT_EQ(c.simulation.seed, 1u);
}

TEST(SimConfig, PhotonsPerPulseIsEnergyTimesWavelengthOverHc) {
    ConfigDocument doc = scene_doc();
    const SimConfig c = read_all(doc);
    // N0 = E·λ/(h·c) = 1e-5 J · 1.064e-6 m / (6.62607015e-34 J s · 299792458 m/s) ≈ 5.356e13.
    const double n0 = 1e-5 * 1.064e-6 / (6.62607015e-34 * 299792458.0);
    EXPECT_NEAR(c.instrument.source.photons_per_pulse(), n0, 1e-14 * n0);
    EXPECT_NEAR(n0, 5.3563e13, 0.0001e13);
}

TEST(SimConfig, ResolvedConfigShowsDefaults) {
    ConfigDocument doc = scene_doc();
    read_all(doc);
    const nlohmann::json j = nlohmann::json::parse(doc.dump());
    EXPECT_EQ(j["simulation"]["max_bounces"], 4);
    EXPECT_EQ(j["simulation"]["jitter_samples"], true);
    EXPECT_DOUBLE_EQ(j["instrument"]["source"]["exit_aperture_radius_m"].get<double>(), 0.0);
    EXPECT_EQ(j["instrument"]["source"]["pulse_energy_uj"], 10);  // as written, in uJ
}

TEST(SimConfig, OverridesReachTheReaders) {
    ConfigDocument doc =
        scene_doc({"instrument.gate.delta_ns=0.2", "tasks[0].pulses=9",
                   "instrument.source.pulse_shape=sech2", "scene.materials.soil.reflectance=0.5"});
    const SimConfig c = read_all(doc);
    EXPECT_EQ(c.instrument.gate.n_bins, 750u);
    EXPECT_EQ(c.total_pulses(), 9u);
    EXPECT_STREQ(c.instrument.source.pulse.name(), "sech2");
    EXPECT_DOUBLE_EQ(std::get<LambertianMaterial>(c.scene.materials[0]).reflectance, 0.5);
}

// The photon map with a beam narrower than the pixel samples' spacing quantises each pulse's
// total (23 % per pulse at 1 µrad on this scene, measured: docs/physics.md); the run warns. The
// scene's beam is 0.5 mrad over 50 µrad pixels (20 pixels): no warning; 1 µrad is 0.04 pixels.
TEST(SimConfig, ABeamNarrowerThanThePixelSamplesWarnsOnlyWithThePhotonMap) {
    auto caveat = [](const std::vector<std::string>& sets) {
        ConfigDocument doc = scene_doc(sets);
        return estimator_caveat(read_all(doc));
    };
    EXPECT_EQ(caveat({"simulation.estimator=photon_map"}), "");
    const std::string narrow = "instrument.source.divergence_mrad=0.001";
    const std::string w = caveat({"simulation.estimator=photon_map", narrow});
    EXPECT_NE(w.find("0.04 pixels"), std::string::npos) << w;
    EXPECT_NE(w.find("~3.1 samples"), std::string::npos) << w;  // π (0.5 · 2)²
    EXPECT_NE(w.find("direct_indirect"), std::string::npos) << w;
    EXPECT_EQ(caveat({narrow}), "");  // the default estimator follows the beam
    // Four samples a side at a radius of 0.5 pixels still leave the spot between samples.
    EXPECT_NE(
        caveat({"simulation.estimator=photon_map", narrow, "simulation.samples_per_pixel_side=4"})
            .find("~12.6 samples"),
        std::string::npos);
    // A fixed gather radius in metres is the user's choice: no rule in pixels applies.
    EXPECT_EQ(caveat({"simulation.estimator=photon_map", narrow, "simulation.gather.radius_m=0.1"}),
              "");
}

TEST(SimConfig, TypoOfAKeyIsRejectedWithTheIntendedKey) {
    // With the required key also given (e.g. through --set), the typo is the unread key.
    ConfigDocument doc = ConfigDocument::from_text(
        scene_with("\"pulse_energy_uj\": 10", "\"pulse_energy_uj\": 10, \"pulse_enrgy_uj\": 12"),
        kFile, "/");
    const std::string msg = config_error_of([&] { read_all(doc); });
    expect_names_all(msg, {kFile, "instrument.source.pulse_enrgy_uj = 12", "unknown key",
                           "did you mean 'pulse_energy_uj'?"});
}

TEST(SimConfig, TypoOfARequiredKeyReportsItMissing) {
    ConfigDocument doc = ConfigDocument::from_text(
        scene_with("\"pulse_energy_uj\": 10", "\"pulse_enrgy_uj\": 10"), kFile, "/");
    const std::string msg = config_error_of([&] { read_all(doc); });
    expect_names_all(
        msg, {kFile, "instrument.source.pulse_energy_uj", "required key is missing", "(0, 1e+09]"});
}

// The "missing" error for a misspelt required key names the misspelling beside it.
TEST(SimConfig, TypoOfARequiredKeyNamesTheTypo) {
    ConfigDocument doc = ConfigDocument::from_text(
        scene_with("\"pulse_energy_uj\": 10", "\"pulse_enrgy_uj\": 10"), kFile, "/");
    const std::string msg = config_error_of([&] { read_all(doc); });
    expect_names_all(msg, {"pulse_enrgy_uj"});
}

TEST(SimConfig, TypoOfAnOptionalKeyIsRejected) {
    ConfigDocument doc =
        ConfigDocument::from_text(scene_with("\"prf_hz\": 20000", "\"prf_khz\": 20"), kFile, "/");
    const std::string msg = config_error_of([&] { read_all(doc); });
    expect_names_all(msg, {kFile, "instrument.source.prf_khz = 20", "did you mean 'prf_hz'?"});
}

TEST(SimConfig, OutOfRangeValuesNameTheirPathAndRange) {
    struct Case {
        std::string from, to, path, range;
    };
    const std::vector<Case> cases = {
        {"\"pulse_energy_uj\": 10", "\"pulse_energy_uj\": 0",
         "instrument.source.pulse_energy_uj = 0", "(0, 1e+09]"},
        {"\"divergence_mrad\": 0.5", "\"divergence_mrad\": 600",
         "instrument.source.divergence_mrad = 600", "(0, 500]"},
        {"\"wavelength_nm\": 1064", "\"wavelength_nm\": 100",
         "instrument.source.wavelength_nm = 100", "[200, 20000]"},
        {"\"delta_ns\": 0.1", "\"delta_ns\": 0", "instrument.gate.delta_ns = 0", "[0.001, 1e+06]"},
        {"\"rows\": 32", "\"rows\": 32.5", "instrument.receiver.focal_plane.rows = 32.5",
         "[1, 4096]"},
        {"\"reflectance\": 0.3", "\"reflectance\": 1.5", "scene.materials.soil.reflectance = 1.5",
         "[0, 1]"},
        {"\"lat_deg\": 43.0", "\"lat_deg\": 91", "scene.origin.lat_deg = 91", "[-90, 90]"},
        {"\"half_size_m\": 200", "\"half_size_m\": 0", "scene.geometry[0].half_size_m = 0",
         "(0, 50000]"},
        {"\"pulses\": 4", "\"pulses\": 0", "tasks[0].pulses = 0", "[1, 1e+09]"},
        {"\"photons_per_pulse\": 200000", "\"photons_per_pulse\": 0.5",
         "simulation.photons_per_pulse = 0.5", "[1, 1e+10]"},
    };
    for (const Case& k : cases) {
        ConfigDocument doc = ConfigDocument::from_text(scene_with(k.from, k.to), kFile, "/");
        const std::string msg = config_error_of([&] { read_all(doc); });
        expect_names_all(msg, {kFile, k.path, k.range});
    }
}

TEST(SimConfig, GateStopBeforeStartIsRejected) {
    ConfigDocument doc =
        ConfigDocument::from_text(scene_with("\"stop_ns\": 6750", "\"stop_ns\": 6500"), kFile, "/");
    const std::string msg = config_error_of([&] { read_all(doc); });
    expect_names_all(msg,
                     {kFile, "instrument.gate.stop_ns = 6500", "greater than start_ns = 6600 ns"});
}

TEST(SimConfig, UnknownMaterialSuggestsTheNearest) {
    ConfigDocument doc = scene_doc({"scene.geometry.0.material=soll"});
    const std::string msg = config_error_of([&] { read_all(doc); });
    expect_names_all(msg, {kFile, "scene.geometry[0].material = \"soll\"", "did you mean 'soil'?"});
}

}  // namespace
}  // namespace photongate::sim
