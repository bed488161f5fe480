// Hostile scene and mesh files (issue 15): each test is a finding of the hardening audit, and
// each fails on the code before the fix (a hang, quadratic cost, undefined behaviour, or a
// hostile number let through).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "io/input_limits.h"
#include "io/mesh_io.h"
#include "io/scene_parser.h"
#include "tests/scene_text.h"

namespace penumbra {
namespace {

namespace fs = std::filesystem;
const std::string kData = std::string(PENUMBRA_SOURCE_DIR) + "/tests/data";

#define EXPECT_CONTAINS(text, part) \
    EXPECT_NE(std::string(text).find(part), std::string::npos) << "in: " << (text)

std::string scene_error(const std::string& text) {
    try {
        parse_scene_string(text, kData + "/scene.json");
    } catch (const SceneError& e) {
        return e.what();
    }
    ADD_FAILURE() << "expected a SceneError";
    return "";
}

std::string mesh_error(const std::string& file) {
    try {
        load_mesh(kData + "/" + file);
    } catch (const MeshError& e) {
        return e.what();
    }
    ADD_FAILURE() << "expected a MeshError for " << file;
    return "";
}

using testing::scene_text;

// --- The scene file -------------------------------------------------------------------------

TEST(HardeningJson, DeepNestingIsRefusedAtTheLimitWithoutQuadraticCost) {
    // 60,000 levels took 50 s and 6.5 GB before the error: each open container kept its whole
    // key path. Now the path is built only for a message, and depth stops at the limit.
    std::string text = "{\"camera\": " + std::string(60000, '[');
    std::string e = scene_error(text);
    EXPECT_CONTAINS(e, "scene.json:1:75: error: camera[0][0]");
    EXPECT_CONTAINS(e, "nested more than 64 deep (the limit)");
    // Just inside the limit the nesting itself is fine (the scene is then wrong elsewhere).
    std::string ok = std::string(kMaxJsonDepth - 1, '[') + std::string(kMaxJsonDepth - 1, ']');
    EXPECT_CONTAINS(scene_error(ok), "top level: expected an object");
}

TEST(HardeningJson, ManyKeysInOneObjectAreLinear) {
    // Duplicate keys were found by scanning the object's members for every key: quadratic.
    std::string text = "{\"render\": {";
    for (int i = 0; i < 200000; ++i) text += "\"k" + std::to_string(i) + "\": 0, ";
    text += "\"k7\": 1}}";
    EXPECT_CONTAINS(scene_error(text), "duplicate key 'k7'");
}

TEST(HardeningJson, SceneSizeAndValueCountHaveLimits) {
    std::string big(kMaxSceneFileBytes + 1, ' ');
    EXPECT_CONTAINS(scene_error(big), "the limit is 64.0 MiB");
    std::string many = "[";
    for (size_t i = 0; i <= kMaxJsonValues; ++i) many += "0,";
    many += "0]";
    EXPECT_CONTAINS(scene_error(many), "more than 3145728 JSON values (the limit)");
}

TEST(HardeningJson, CoordinatesRadiiAndPowersHaveARange) {
    // A centre of 1e308 aborted inside Embree (ray.valid()).
    std::string e = scene_error(scene_text(
        R"({"type": "sphere", "material": "white", "center": [0, 1e308, 0], "radius": 1})"));
    EXPECT_CONTAINS(
        e, "shapes[1].center[1]: expected a coordinate in [-1000000, 1000000] (the limit)");
    e = scene_error(scene_text(
        R"({"type": "sphere", "material": "white", "center": [0, 1, 0], "radius": 1e-9})"));
    EXPECT_CONTAINS(e, "shapes[1].radius: expected a size in [1e-06, 1000000]");
    e = scene_error(scene_text("", "[0, 3, 2e6]"));
    EXPECT_CONTAINS(e, "luminaires[0].center[2]: expected a coordinate");
    std::string power = scene_text("");
    power.replace(power.find("[500, 480, 440]"), 15, "[500, 1e13, 440]");
    EXPECT_CONTAINS(scene_error(power), "luminaires[0].power[1]: expected a value in [0, 1e+12]");
    // Mesh files get the same check, after their transform.
    e = scene_error(scene_text(
        R"({"type": "mesh", "material": "white", "file": "square.obj", "transform": {"scale": 1e6}})"));
    EXPECT_CONTAINS(e, "vertex 4 (counting from 0) is at (2000000, 0, 0) after the transform");
    e = scene_error(
        scene_text(R"({"type": "mesh", "material": "white", "file": "huge_vertex.obj"})"));
    EXPECT_CONTAINS(e, "vertex 2 (counting from 0) is at (0, 1e+308, 0)");
}

// --- Mesh files -----------------------------------------------------------------------------

TEST(HardeningPly, ElementWithoutPropertiesAndAHugeCountDoesNotHang) {
    // `element junk 18446744073709551615` with no properties looped for ever.
    MeshShape m = load_mesh(kData + "/huge_empty_element.ply");
    EXPECT_EQ(m.vertices.size(), 3u);
    EXPECT_EQ(m.triangles.size(), 1u);
}

TEST(HardeningPly, CountsMustFitTheFileAndBeDigits) {
    EXPECT_CONTAINS(mesh_error("lying_count.ply"),
                    "the header declares 1000000000000 'face' elements of at least 1 bytes "
                    "each, but only 36 bytes follow the header");
    EXPECT_CONTAINS(mesh_error("nul_count.ply"),
                    "nul_count.ply:3: expected a non-negative element count");
}

TEST(HardeningPly, AsciiNumbersOutsideTheirTypeAreErrors) {
    // Cast from 1e300 to an integer: undefined behaviour in the list count and in the message.
    EXPECT_CONTAINS(mesh_error("list_length_1e300.ply"),
                    "value '1e300' for the list length of face 0 vertex_indices is outside the "
                    "range of its type [0, 255]");
    EXPECT_CONTAINS(mesh_error("index_1e300.ply"),
                    "face 0 refers to vertex 1.0000000000000001e+300; the file has 3 vertices");
}

TEST(HardeningObj, OverflowingAndNonFiniteNumbersAreErrorsWithTheirLine) {
    EXPECT_CONTAINS(mesh_error("exponent_overflow.obj"),
                    "exponent_overflow.obj:3: number '1e2147483649' is out of range");
    // tinyobjloader read NaN and inf as 0.
    EXPECT_CONTAINS(mesh_error("nan_vertex.obj"),
                    "nan_vertex.obj:3: expected a finite number, found 'nan'");
    EXPECT_CONTAINS(mesh_error("inf_vertex.obj"),
                    "inf_vertex.obj:3: expected a finite number, found 'inf'");
    // Statements a mesh does not use are skipped without reading their numbers.
    MeshShape m = load_mesh(kData + "/vw_huge.obj");
    EXPECT_EQ(m.triangles.size(), 1u);
    EXPECT_CONTAINS(mesh_error("../data/scene_is_not_here.obj"), "cannot open file");
}

TEST(HardeningObj, StrictStatementsAndIndices) {
    auto error = [](const std::string& text) {
        try {
            parse_obj(text, "m.obj");
        } catch (const MeshError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_CONTAINS(error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nfoo 1\n"),
                    "m.obj:5: unknown OBJ statement 'foo'");
    EXPECT_CONTAINS(error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n"),
                    "m.obj:4: expected a vertex index");
    EXPECT_CONTAINS(error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n"),
                    "m.obj:4: expected a vertex index");
    EXPECT_CONTAINS(error("v 0 0\n"), "m.obj:1: expected 'v x y z'");
    // Relative indices and v/vt/vn corners, and a quad fanned into two triangles.
    MeshShape m = parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4/1/1 -3//2 -2 4/7\n", "q.obj");
    ASSERT_EQ(m.triangles.size(), 2u);
    EXPECT_EQ(m.triangles[1], (std::array<int, 3>{0, 2, 3}));
}

}  // namespace
}  // namespace penumbra
