#include "sim/scene/obj_loader.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>

#include "sim/core/error.h"
#include "tests/support/test_support.h"

namespace photongate::sim {
namespace {

namespace fs = std::filesystem;

using photongate::test::TempDir;

uint16_t material_zero(const std::string&) {
    return 0;
}

TriangleMesh load(const fs::path& p, size_t* degenerate = nullptr) {
    return load_obj(p, glm::dvec3(0.0), 1.0, material_zero, degenerate);
}

std::string error_of(const fs::path& p) {
    try {
        load(p);
    } catch (const InputError& e) {
        return e.what();
    }
    return "no InputError";
}

const char* kSquareVertices =
    "v 0 0 0\n"
    "v 1 0 0\n"
    "v 1 1 0\n"
    "v 0 1 0\n";

TEST(ObjLoader, QuadsAndPolygonsAreFanTriangulated) {
    TempDir dir;
    const fs::path p = dir.write("fan.obj", std::string(kSquareVertices) +
                                                "v 0.5 1.5 0\n"
                                                "f 1 2 3 4\n"
                                                "f 1 2 3 5 4\n");
    const TriangleMesh mesh = load(p);
    ASSERT_EQ(mesh.vertices_enu.size(), 5u);
    ASSERT_EQ(mesh.triangles.size(), 5u);
    EXPECT_EQ(mesh.triangles[0], glm::u32vec3(0, 1, 2));
    EXPECT_EQ(mesh.triangles[1], glm::u32vec3(0, 2, 3));
    EXPECT_EQ(mesh.triangles[2], glm::u32vec3(0, 1, 2));
    EXPECT_EQ(mesh.triangles[3], glm::u32vec3(0, 2, 4));
    EXPECT_EQ(mesh.triangles[4], glm::u32vec3(0, 4, 3));
    EXPECT_EQ(mesh.material.size(), mesh.triangles.size());
    EXPECT_EQ(mesh.name, "fan.obj");
}

TEST(ObjLoader, NegativeIndicesReferToPrecedingVertices) {
    TempDir dir;
    const fs::path p = dir.write("neg.obj", std::string(kSquareVertices) +
                                                "f -4 -3 -2 -1\n"
                                                "v 2 0 0\n"
                                                "f 2 -1 3\n");
    const TriangleMesh mesh = load(p);
    ASSERT_EQ(mesh.triangles.size(), 3u);
    EXPECT_EQ(mesh.triangles[0], glm::u32vec3(0, 1, 2));
    EXPECT_EQ(mesh.triangles[1], glm::u32vec3(0, 2, 3));
    EXPECT_EQ(mesh.triangles[2], glm::u32vec3(1, 4, 2));
}

TEST(ObjLoader, AllCornerFormsCommentsAndCrlfAreAccepted) {
    TempDir dir;
    const fs::path p = dir.write("forms.obj",
                                 "# exported by hand\r\n"
                                 "mtllib forms.mtl\r\n"
                                 "\r\n"
                                 "v 0 0 0 1.0\r\n"
                                 "v +1 0 0\r\n"
                                 "v 1 1e0 0\r\n"
                                 "v\t0\t1\t0   \r\n"
                                 "vt 0 0\r\nvn 0 0 1\r\nvp 0.5\r\ns off\r\nl 1 2\r\np 1\r\n"
                                 "f 1/1 2/2 3/3\r\n"
                                 "f 1//1 3//1 4//1  # trailing comment\r\n"
                                 "f 1/1/1 2/2/1 3/3/1\r\n");
    const TriangleMesh mesh = load(p);
    ASSERT_EQ(mesh.vertices_enu.size(), 4u);
    EXPECT_EQ(mesh.triangles.size(), 3u);
    EXPECT_EQ(mesh.vertices_enu[3], glm::dvec3(0, 1, 0));
}

TEST(ObjLoader, UsemtlOverridesGroupNamesForMaterials) {
    TempDir dir;
    const fs::path p = dir.write("mat.obj", std::string(kSquareVertices) +
                                                "f 1 2 3\n"
                                                "g wall\n"
                                                "f 1 2 3\n"
                                                "o chimney\n"
                                                "f 1 3 4\n"
                                                "usemtl roof\n"
                                                "f 1 2 3\n"
                                                "g door\n"
                                                "f 1 3 4\n"
                                                "usemtl brick\n"
                                                "f 1 2 3 4\n");
    const std::map<std::string, uint16_t> table = {
        {"", 7}, {"wall", 1}, {"chimney", 2}, {"roof", 3}, {"brick", 4}};
    std::map<std::string, int> calls;
    const TriangleMesh mesh = load_obj(p, glm::dvec3(0.0), 1.0, [&](const std::string& name) {
        ++calls[name];
        return table.at(name);
    });
    const std::vector<uint16_t> expected = {7, 1, 2, 3, 3, 4, 4};
    EXPECT_EQ(mesh.material, expected);
    for (const auto& [name, n] : calls) EXPECT_EQ(n, 1) << "material_of called again for " << name;
}

TEST(ObjLoader, MaterialErrorsPropagate) {
    TempDir dir;
    const fs::path p =
        dir.write("bad_mat.obj", std::string(kSquareVertices) + "usemtl glass\nf 1 2 3\n");
    EXPECT_THROW(load_obj(p, glm::dvec3(0.0), 1.0,
                          [](const std::string& name) -> uint16_t {
                              throw ConfigError("unknown material '" + name + "'");
                          }),
                 ConfigError);
}

TEST(ObjLoader, PositionsAreScaledThenOffset) {
    TempDir dir;
    const fs::path p = dir.write("house.obj", "v 1 2 3\nv 4 2 3\nv 1 5 3\nf 1 2 3\n");
    const glm::dvec3 offset(10.0, -20.0, 30.0);
    const TriangleMesh mesh = load_obj(p, offset, 2.0, material_zero);
    ASSERT_EQ(mesh.vertices_enu.size(), 3u);
    EXPECT_EQ(mesh.vertices_enu[0], glm::dvec3(12.0, -16.0, 36.0));
    EXPECT_EQ(mesh.vertices_enu[1], glm::dvec3(18.0, -16.0, 36.0));
    EXPECT_EQ(mesh.vertices_enu[2], glm::dvec3(12.0, -10.0, 36.0));
}

TEST(ObjLoader, NonPositiveScaleIsConfigError) {
    TempDir dir;
    const fs::path p = dir.write("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    EXPECT_THROW(load_obj(p, glm::dvec3(0.0), 0.0, material_zero), ConfigError);
    EXPECT_THROW(load_obj(p, glm::dvec3(0.0), -1.0, material_zero), ConfigError);
}

TEST(ObjLoader, DegenerateTrianglesAreDroppedAndCounted) {
    TempDir dir;
    const fs::path p = dir.write("degen.obj", std::string(kSquareVertices) +
                                                  "v 2 2 0\n"
                                                  "f 1 2 3\n"
                                                  "f 1 1 2\n"  // repeated corner
                                                  "f 1 3 5\n"  // collinear
                                                  "f 1 2 3 4\n");
    size_t dropped = 99;
    const TriangleMesh mesh = load(p, &dropped);
    EXPECT_EQ(dropped, 2u);
    EXPECT_EQ(mesh.triangles.size(), 3u);
    EXPECT_EQ(mesh.material.size(), 3u);
}

TEST(ObjLoader, OutOfRangeIndexNamesFileAndLine) {
    TempDir dir;
    std::string text = "# a house\nmtllib house.mtl\n";
    for (int k = 0; k < 8; ++k)
        text += "v " + std::to_string(k) + " 0 " + std::to_string(k % 2) + "\n";
    text += "g walls\n";
    text += "f 1 2 9\n";  // line 12
    const fs::path p = dir.write("house.obj", text);
    EXPECT_EQ(error_of(p), "input error: " + p.string() +
                               ":12: face index 9 out of range (file has 8 vertices so far)");

    const fs::path q = dir.write("neg_range.obj", std::string(kSquareVertices) + "f -1 -2 -5\n");
    EXPECT_NE(error_of(q).find("neg_range.obj:5: face index -5 out of range (file has 4 "
                               "vertices so far)"),
              std::string::npos);

    const fs::path z = dir.write("zero.obj", std::string(kSquareVertices) + "f 0 1 2\n");
    EXPECT_NE(error_of(z).find("zero.obj:5: face index 0"), std::string::npos);
}

TEST(ObjLoader, MalformedInputIsInputErrorWithLine) {
    TempDir dir;
    struct Case {
        std::string text;
        std::string expected;
    };
    const std::vector<Case> cases = {
        {"v 0 0 0\nv 1 0 zero\n", "bad.obj:2: malformed vertex coordinate 'zero'"},
        {"v 0 0\n", "bad.obj:1: vertex has 2 coordinates"},
        {"v 0 0 nan\n", "bad.obj:1: malformed vertex coordinate 'nan'"},
        {std::string(kSquareVertices) + "f 1 2\n", "bad.obj:5: face has 2 vertices"},
        {std::string(kSquareVertices) + "f 1 2x 3\n", "bad.obj:5: malformed face index '2x'"},
        {std::string(kSquareVertices) + "f 1/a 2 3\n", "bad.obj:5: malformed face corner '1/a'"},
        {std::string(kSquareVertices) + "f 1/1/1/1 2 3\n", "bad.obj:5: malformed face corner"},
        {std::string(kSquareVertices) + "\nfoo 1 2\n", "bad.obj:6: unknown statement 'foo'"},
        {"cstype bspline\n", "bad.obj:1: free-form geometry"},
        {std::string(kSquareVertices), "bad.obj: file has no faces"},
        {"", "bad.obj: file has no faces"},
        {std::string(kSquareVertices) + "f 1 1 1\n", "bad.obj: all 1 triangles are degenerate"},
    };
    for (const Case& c : cases) {
        const fs::path p = dir.write("bad.obj", c.text);
        EXPECT_NE(error_of(p).find(c.expected), std::string::npos)
            << "got: " << error_of(p) << "\nexpected: " << c.expected;
    }
}

TEST(ObjLoader, MissingFileIsInputError) {
    TempDir dir;
    const std::string msg = error_of(dir.path() / "nope.obj");
    EXPECT_NE(msg.find("nope.obj"), std::string::npos) << msg;
    EXPECT_NE(msg.find("not found"), std::string::npos) << msg;
}

TEST(ObjLoader, BinaryGarbageThrowsInsteadOfCrashing) {
    TempDir dir;
    std::mt19937 rng(12345);
    for (int trial = 0; trial < 20; ++trial) {
        std::string bytes(4096, '\0');
        for (char& b : bytes) b = static_cast<char>(rng() & 0xff);
        if (trial % 2) {
            // Mostly valid text with random bytes sprinkled in, to reach deeper into the parser.
            bytes = std::string(kSquareVertices) + "f 1 2 3\n";
            for (int k = 0; k < 6; ++k) bytes[rng() % bytes.size()] = static_cast<char>(rng());
        }
        const fs::path p = dir.write("garbage.obj", bytes);
        try {
            const TriangleMesh mesh = load(p);
            for (const glm::u32vec3& t : mesh.triangles)
                for (int k = 0; k < 3; ++k) EXPECT_LT(t[k], mesh.vertices_enu.size());
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find("garbage.obj"), std::string::npos);
        }
    }
}

}  // namespace
}  // namespace photongate::sim
