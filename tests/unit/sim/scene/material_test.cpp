#include "sim/scene/material.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "sim/core/config.h"
#include "sim/core/error.h"
#include "sim/core/rng.h"
#include "sim/core/units.h"
#include "tests/support/test_support.h"

namespace photongate::sim {
namespace {

constexpr const char* kFile = "materials_test.json";

// Normals to sample about: the axes both ways, tilted ones, and nearly −z (where a naive
// orthonormal basis breaks down).
std::vector<glm::dvec3> test_normals() {
    return {{0, 0, 1},
            {0, 0, -1},
            {1, 0, 0},
            {0, -1, 0},
            glm::normalize(glm::dvec3(1, 2, 3)),
            glm::normalize(glm::dvec3(0.3, -0.2, -0.93)),
            glm::normalize(glm::dvec3(1e-9, -1e-9, -1)),
            glm::normalize(glm::dvec3(-0.7, 0.7, 1e-12)),
            {0, 1, -0.0}};  // copysign(1, −0) = −1: the other branch of the basis
}

TEST(LambertianMaterial, SamplesAreUnitAndInTheHemisphereOfTheNormal) {
    const LambertianMaterial m{0.3};
    int which = 0;
    for (const glm::dvec3& n : test_normals()) {
        Rng r(11, 0, RngStream::kScatter, uint64_t(which++));
        for (int i = 0; i < 100000; ++i) {
            const glm::dvec3 d = m.sample_direction(n, r.uniform(), r.uniform());
            ASSERT_NEAR(glm::length(d), 1.0, 1e-12) << "n " << n.x << " " << n.y << " " << n.z;
            ASSERT_GE(glm::dot(d, n), -1e-15) << "n " << n.x << " " << n.y << " " << n.z;
        }
        // The extremes of u1: straight along the normal, and grazing.
        const glm::dvec3 up = m.sample_direction(n, 0.0, 0.3);
        EXPECT_NEAR(glm::dot(up, n), 1.0, 1e-15);
        const glm::dvec3 graze = m.sample_direction(n, std::nextafter(1.0, 0.0), 0.7);
        EXPECT_NEAR(glm::dot(graze, n), 0.0, 1e-7);
        EXPECT_NEAR(glm::length(graze), 1.0, 1e-12);
    }
}

TEST(LambertianMaterial, MeanCosineIsTwoThirds) {
    // Cosine-weighted: p(cos θ) = 2 cos θ on [0, 1], E[cos θ] = 2/3, Var = 1/2 − 4/9 = 1/18.
    constexpr int kN = 200000;
    const LambertianMaterial m{1.0};
    int which = 0;
    for (const glm::dvec3& n : test_normals()) {
        Rng r(12, 0, RngStream::kScatter, uint64_t(which++));
        double sum = 0;
        for (int i = 0; i < kN; ++i)
            sum += glm::dot(m.sample_direction(n, r.uniform(), r.uniform()), n);
        // k = 5.
        EXPECT_NEAR(sum / kN, 2.0 / 3.0, 5.0 * std::sqrt(1.0 / 18.0 / kN))
            << n.x << " " << n.y << " " << n.z;
    }
}

TEST(LambertianMaterial, SquaredCosineIsUniform) {
    // P(cos²θ ≤ x) = P(cos θ ≤ √x) = x: cos²θ is U(0, 1). χ² over 32 bins against the critical
    // value for 31 degrees of freedom at p = 1e-4 (Q(15.5, x/2) = 1e-4).
    constexpr int kBins = 32, kN = 320000;
    const LambertianMaterial m{1.0};
    int which = 0;
    for (const glm::dvec3& n : test_normals()) {
        Rng r(13, 0, RngStream::kScatter, uint64_t(which++));
        std::array<int, kBins> counts{};
        for (int i = 0; i < kN; ++i) {
            const double c = glm::dot(m.sample_direction(n, r.uniform(), r.uniform()), n);
            ++counts[std::min(kBins - 1, int(c * c * kBins))];
        }
        const double expected = double(kN) / kBins;
        double chi2 = 0;
        for (int c : counts) chi2 += (c - expected) * (c - expected) / expected;
        EXPECT_LT(chi2, 69.11) << n.x << " " << n.y << " " << n.z;
    }
}

TEST(LambertianMaterial, MeanDirectionIsTwoThirdsOfTheNormal) {
    // The azimuth is uniform about n, so E[d] = E[cos θ]·n = (2/3)·n. Each tangential component
    // has variance E[sin²θ]·E[cos²φ] = (1/2)(1/2) = 1/4; the normal one 1/18. k = 5.
    constexpr int kN = 200000;
    const LambertianMaterial m{1.0};
    int which = 0;
    for (const glm::dvec3& n : test_normals()) {
        Rng r(14, 0, RngStream::kScatter, uint64_t(which++));
        glm::dvec3 sum(0.0);
        for (int i = 0; i < kN; ++i) sum += m.sample_direction(n, r.uniform(), r.uniform());
        const glm::dvec3 mean = sum / double(kN);
        const glm::dvec3 tangential = mean - glm::dot(mean, n) * n;
        EXPECT_NEAR(glm::dot(mean, n), 2.0 / 3.0, 5.0 * std::sqrt(1.0 / 18.0 / kN));
        // |tangential| combines two components of σ = 0.5/√N each: bound by k·σ·√2.
        EXPECT_LT(glm::length(tangential), 5.0 * 0.5 / std::sqrt(double(kN)) * std::sqrt(2.0))
            << n.x << " " << n.y << " " << n.z;
    }
}

TEST(LambertianMaterial, WhiteFurnaceReflectsEverything) {
    const LambertianMaterial white{1.0};
    const glm::dvec3 n(0, 0, 1), wi = glm::normalize(glm::dvec3(0.2, 0.1, 1)), wo(0, 0.6, 0.8);
    EXPECT_DOUBLE_EQ(white.f(wi, wo, n) * kPi, 1.0);
    EXPECT_DOUBLE_EQ(white.albedo(wi, n), 1.0);
    const Material m = white;
    EXPECT_DOUBLE_EQ(brdf(m, wi, wo, n) * kPi, 1.0);
    EXPECT_DOUBLE_EQ(albedo(m, wi, n), 1.0);
    EXPECT_FALSE(is_delta(m));
    // ∫ f_r cos θ dω over the hemisphere = ρ: midpoint rule in θ, error O(h²) ≈ 1e-7.
    const int steps = 1000;
    const double h = kPi / 2 / steps;
    double integral = 0;
    for (int i = 0; i < steps; ++i) {
        const double t = (i + 0.5) * h;
        integral += white.f(wi, wo, n) * std::cos(t) * std::sin(t) * h * 2 * kPi;
    }
    EXPECT_NEAR(integral, 1.0, 1e-6);
}

TEST(LambertianMaterial, SampleWeightEqualsReflectance) {
    // pdf = cos θ/π, so f_r·cos θ/pdf = ρ for every sample: no sample carries more than ρ.
    const LambertianMaterial m{0.42};
    const glm::dvec3 n = glm::normalize(glm::dvec3(1, -1, 2));
    Rng r(15, 0, RngStream::kScatter, 0);
    for (int i = 0; i < 1000; ++i) {
        const BrdfSample bs = sample_brdf(Material{m}, n, n, r.uniform(), r.uniform());
        EXPECT_EQ(bs.weight, 0.42);
        const glm::dvec3 d = bs.wo;
        const double c = glm::dot(d, n);
        if (c < 1e-6) continue;
        const double pdf = c / kPi;
        EXPECT_NEAR(m.f(n, d, n) * c / pdf, 0.42, 1e-12);
    }
}

// ---- materials from config ----

using photongate::test::config_error_of;

using photongate::test::expect_names_all;

MaterialTable read_text(const std::string& materials_json) {
    ConfigDocument doc = ConfigDocument::from_text(
        R"({"scene": {"materials": )" + materials_json + "}}", kFile, "/");
    MaterialTable t = read_materials(doc.root().child("scene", "").child("materials", ""));
    doc.finish();
    return t;
}

TEST(MaterialConfig, ReadsNamedLambertianMaterials) {
    const MaterialTable t = read_text(R"({"soil": {"brdf": "lambertian", "reflectance": 0.3},
                                          "snow": {"reflectance": 0.9}})");
    ASSERT_EQ(t.size(), 2u);
    const int soil = t.find("soil"), snow = t.find("snow");
    ASSERT_GE(soil, 0);
    ASSERT_GE(snow, 0);
    EXPECT_EQ(t.find("asphalt"), -1);
    EXPECT_EQ(t.name(uint16_t(soil)), "soil");
    EXPECT_DOUBLE_EQ(std::get<LambertianMaterial>(t[uint16_t(soil)]).reflectance, 0.3);
    EXPECT_DOUBLE_EQ(std::get<LambertianMaterial>(t[uint16_t(snow)]).reflectance,
                     0.9);  // brdf defaults
}

TEST(MaterialConfig, ReflectanceAboveOneNamesKeyValueAndRange) {
    const std::string msg = config_error_of(
        [] { read_text(R"({"soil": {"brdf": "lambertian", "reflectance": 1.5}})"); });
    expect_names_all(msg, {kFile, "scene.materials.soil.reflectance = 1.5", "[0, 1]"});
}

TEST(MaterialConfig, NegativeReflectanceNamesKeyValueAndRange) {
    const std::string msg =
        config_error_of([] { read_text(R"({"soil": {"reflectance": -0.1}})"); });
    expect_names_all(msg, {kFile, "scene.materials.soil.reflectance = -0.1", "[0, 1]"});
}

TEST(MaterialConfig, MissingReflectanceNamesKeyAndRange) {
    const std::string msg =
        config_error_of([] { read_text(R"({"soil": {"brdf": "lambertian"}})"); });
    expect_names_all(
        msg, {kFile, "scene.materials.soil.reflectance", "required key is missing", "[0, 1]"});
}

TEST(MaterialConfig, UnknownBrdfSuggestsTheNearest) {
    const std::string msg =
        config_error_of([] { read_text(R"({"soil": {"brdf": "lambert", "reflectance": 0.3}})"); });
    expect_names_all(msg, {kFile, "scene.materials.soil.brdf = \"lambert\"", "\"lambertian\"",
                           "did you mean \"lambertian\"?"});
}

TEST(MaterialConfig, MaterialThatIsNotAnObjectNamesIt) {
    const std::string msg = config_error_of([] { read_text(R"({"soil": 0.3})"); });
    expect_names_all(msg, {kFile, "scene.materials.soil = 0.3", "must be an object"});
}

TEST(MaterialConfig, EmptyTableIsRejected) {
    const std::string msg = config_error_of([] { read_text("{}"); });
    expect_names_all(msg, {kFile, "scene.materials", "at least one material"});
}

TEST(MaterialConfig, UnknownKeyInAMaterialSuggestsTheNearest) {
    const std::string msg =
        config_error_of([] { read_text(R"({"soil": {"reflectance": 0.3, "reflectence": 0.4}})"); });
    expect_names_all(
        msg, {kFile, "scene.materials.soil.reflectence = 0.4", "did you mean 'reflectance'?"});
}

TEST(MaterialConfig, ReadsEveryBrdfWithItsParameters) {
    const MaterialTable t =
        read_text(R"({"sand": {"brdf": "oren_nayar", "reflectance": 0.4, "roughness": 0.6},
        "paint": {"brdf": "glossy", "specular_reflectance": 0.05, "roughness": 0.2, "diffuse_reflectance": 0.3},
        "steel": {"brdf": "glossy", "specular_reflectance": 0.6, "roughness": 0.35},
        "lake": {"brdf": "specular", "ior": 1.33}, "foil": {"brdf": "specular", "reflectance": 0.95}})");
    ASSERT_EQ(t.size(), 5u);
    const auto& sand = std::get<OrenNayarMaterial>(t[uint16_t(t.find("sand"))]);
    EXPECT_EQ(sand.reflectance(), 0.4);
    EXPECT_EQ(sand.roughness(), 0.6);
    const auto& paint = std::get<GlossyMaterial>(t[uint16_t(t.find("paint"))]);
    EXPECT_EQ(paint.specular_reflectance(), 0.05);
    EXPECT_EQ(paint.roughness(), 0.2);
    EXPECT_EQ(paint.diffuse_reflectance(), 0.3);
    EXPECT_EQ(std::get<GlossyMaterial>(t[uint16_t(t.find("steel"))]).diffuse_reflectance(),
              0.0);  // default
    EXPECT_EQ(std::get<SpecularMaterial>(t[uint16_t(t.find("lake"))]).ior, 1.33);
    EXPECT_EQ(std::get<SpecularMaterial>(t[uint16_t(t.find("foil"))]).reflectance, 0.95);
    EXPECT_TRUE(t.any_delta());
    EXPECT_FALSE(read_text(R"({"soil": {"reflectance": 0.3}})").any_delta());
}

TEST(MaterialConfig, SpecularTakesExactlyOneOfReflectanceAndIor) {
    for (const char* json :
         {R"({"lake": {"brdf": "specular"}})",
          R"({"lake": {"brdf": "specular", "ior": 1.33, "reflectance": 0.5}})"}) {
        const std::string msg = config_error_of([&] { read_text(json); });
        expect_names_all(
            msg, {kFile, "scene.materials.lake", "exactly one of \"reflectance\"", "\"ior\""});
    }
    const std::string msg =
        config_error_of([] { read_text(R"({"lake": {"brdf": "specular", "ior": 0.9}})"); });
    expect_names_all(msg, {kFile, "scene.materials.lake.ior = 0.9", "(1, 4]"});
}

TEST(MaterialConfig, GlossyRoughnessAndOrenNayarRoughnessHaveTheirRanges) {
    std::string msg = config_error_of([] {
        read_text(R"({"p": {"brdf": "glossy", "specular_reflectance": 0.04, "roughness": 0}})");
    });
    expect_names_all(msg, {kFile, "scene.materials.p.roughness = 0", "[0.001, 1]"});
    msg = config_error_of([] {
        read_text(R"({"s": {"brdf": "oren_nayar", "reflectance": 0.3, "roughness": 1.5}})");
    });
    expect_names_all(msg, {kFile, "scene.materials.s.roughness = 1.5", "[0, 1]"});
    msg = config_error_of([] { read_text(R"({"p": {"brdf": "glossy", "roughness": 0.3}})"); });
    expect_names_all(msg,
                     {kFile, "scene.materials.p.specular_reflectance", "required key is missing"});
}

}  // namespace
}  // namespace photongate::sim
