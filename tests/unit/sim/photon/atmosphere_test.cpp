// The atmosphere's profiles and optical depth (sim/photon/atmosphere.h): interpolation, the
// exact optical depth of straight segments through a piecewise-linear α(z) against fine
// numerical quadrature (any direction, level segments, across nodes, beyond the table), and
// the config's errors.
#include "sim/photon/atmosphere.h"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>

#include "sim/core/config.h"
#include "sim/core/rng.h"
#include "tests/support/test_support.h"

namespace photongate::sim {
namespace {

using photongate::test::config_error_of;
using photongate::test::expect_names_all;

constexpr const char* kFile = "atmosphere_test.json";

Atmosphere read_text(const std::string& json) {
    ConfigDocument doc =
        ConfigDocument::from_text(R"({"scene": {"atmosphere": )" + json + "}}", kFile, "/");
    Atmosphere a = read_atmosphere(doc.root().child("scene", "").optional_child("atmosphere", ""));
    doc.finish();
    return a;
}

Atmosphere haze() {
    return Atmosphere::from_layers(
        {{-50, 3e-4, 1e-6}, {200, 1e-4, 2e-6}, {1200, 2e-5, 0}, {3000, 0, 0}});
}

// ∫ α along a → b by the midpoint rule on 200 000 steps (α is piecewise linear: the error is
// the few steps straddling a node, ~1e-6 of τ at worst).
double numerical_depth(const Atmosphere& atm, const glm::dvec3& a, const glm::dvec3& b) {
    const int n = 200000;
    const double d = glm::length(b - a);
    double s = 0.0;
    for (int i = 0; i < n; ++i) s += atm.extinction_at(a.z + (b.z - a.z) * (i + 0.5) / n);
    return s * d / n;
}

TEST(Atmosphere, InterpolatesLinearlyAndHoldsTheEndValues) {
    const Atmosphere a = haze();
    EXPECT_TRUE(a.layered());
    EXPECT_TRUE(a.attenuates());
    EXPECT_TRUE(a.backscatters());
    EXPECT_DOUBLE_EQ(a.extinction_at(-1000), 3e-4);
    EXPECT_DOUBLE_EQ(a.extinction_at(75), 2e-4);
    EXPECT_DOUBLE_EQ(a.extinction_at(700), 0.5 * (1e-4 + 2e-5));
    EXPECT_DOUBLE_EQ(a.extinction_at(1e5), 0.0);
    EXPECT_DOUBLE_EQ(a.backscatter_at(200), 2e-6);
    EXPECT_DOUBLE_EQ(a.backscatter_at(2000), 0.0);
}

TEST(Atmosphere, OpticalDepthOfAnySegmentIsTheIntegralOfAlpha) {
    const Atmosphere a = haze();
    Rng rng(5, 0, RngStream::kScatter, 0);
    for (int i = 0; i < 60; ++i) {
        const glm::dvec3 p(rng.uniform() * 2000 - 1000, rng.uniform() * 2000 - 1000,
                           rng.uniform() * 4000 - 500);
        glm::dvec3 q(rng.uniform() * 2000 - 1000, rng.uniform() * 2000 - 1000,
                     rng.uniform() * 4000 - 500);
        if (i % 5 == 0) q.z = p.z;            // level
        if (i % 5 == 1) q.z = p.z + 1e-4;     // nearly level
        if (i % 5 == 2) q = {p.x, p.y, q.z};  // vertical
        const double d = glm::length(q - p);
        const double ref = numerical_depth(a, p, q);
        EXPECT_NEAR(a.optical_depth(p, q, d), ref, 2e-6 * ref + 1e-15) << i;
        EXPECT_DOUBLE_EQ(a.optical_depth(p, q, d), a.optical_depth(q, p, d));
        EXPECT_NEAR(a.transmission(p, q, d), std::exp(-ref), 2e-6 * ref);
        // The stepping form (one lookup per height) agrees with the direct one.
        const Atmosphere::Column cp = a.column(p.z), cq = a.column(q.z);
        EXPECT_NEAR(Atmosphere::depth(cp, cq, d), a.optical_depth(p, q, d), 1e-12 * ref + 1e-18)
            << i;
        EXPECT_DOUBLE_EQ(cp.extinction_per_m, a.extinction_at(p.z));
        EXPECT_DOUBLE_EQ(cp.backscatter_per_m_sr, a.backscatter_at(p.z));
    }
}

TEST(Atmosphere, HomogeneousIsAlphaTimesLengthAndVacuumIsClear) {
    const Atmosphere h = Atmosphere::homogeneous(2e-4, 1e-6);
    EXPECT_FALSE(h.layered());
    EXPECT_DOUBLE_EQ(h.optical_depth({0, 0, 0}, {0, 0, 500}, 500), 0.1);
    EXPECT_DOUBLE_EQ(h.backscatter_at(1e4), 1e-6);
    const Atmosphere v;
    EXPECT_FALSE(v.attenuates());
    EXPECT_FALSE(v.backscatters());
    EXPECT_EQ(v.transmission({0, 0, 0}, {0, 0, 1e4}, 1e4), 1.0);
}

TEST(AtmosphereConfig, ReadsBothForms) {
    const Atmosphere h = read_text(R"({"extinction_per_m": 1e-4, "backscatter_per_m_sr": 3e-6})");
    EXPECT_DOUBLE_EQ(h.extinction_per_m(), 1e-4);
    EXPECT_DOUBLE_EQ(h.backscatter_at(0), 3e-6);
    const Atmosphere l = read_text(R"({"layers": [{"height_m": 0, "extinction_per_m": 2e-4},
                                                  {"height_m": 1500, "backscatter_per_m_sr": 1e-6}]})");
    ASSERT_EQ(l.nodes().size(), 2u);
    EXPECT_DOUBLE_EQ(l.extinction_at(750), 1e-4);
    EXPECT_DOUBLE_EQ(l.backscatter_at(750), 5e-7);
}

TEST(AtmosphereConfig, BothFormsAtOnceAreAnError) {
    const std::string msg = config_error_of(
        [] { read_text(R"({"extinction_per_m": 1e-4, "layers": [{"height_m": 0}]})"); });
    expect_names_all(msg, {kFile, "scene.atmosphere.extinction_per_m", "layers", "not both"});
}

TEST(AtmosphereConfig, HeightsMustIncrease) {
    const std::string msg =
        config_error_of([] { read_text(R"({"layers": [{"height_m": 100}, {"height_m": 100}]})"); });
    expect_names_all(msg, {kFile, "scene.atmosphere.layers[1].height_m", "strictly increasing"});
}

TEST(AtmosphereConfig, NegativeBackscatterNamesKeyValueAndRange) {
    const std::string msg = config_error_of(
        [] { read_text(R"({"layers": [{"height_m": 0, "backscatter_per_m_sr": -1e-6}]})"); });
    expect_names_all(msg, {kFile, "scene.atmosphere.layers[0].backscatter_per_m_sr", "[0, 1]"});
}

}  // namespace
}  // namespace photongate::sim
