#include "io/scene_parser.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/mesh_io.h"

namespace penumbra {
namespace {

const std::string kSourceDir = PENUMBRA_SOURCE_DIR;
const std::string kDataDir = kSourceDir + "/tests/data";

std::string error_of(const std::string& text, const std::string& path = "scene.json") {
    try {
        parse_scene_string(text, path);
    } catch (const SceneError& e) {
        return e.what();
    }
    ADD_FAILURE() << "expected a SceneError for:\n" << text;
    return "";
}

// The shape text starts at line 6, column 5, so a token at index i of a one-line shape is at
// column 5 + i.
std::string scene_with_shape(const std::string& shape) {
    return R"({
  "camera": {"position": [0, 1, 5], "look_at": [0, 1, 0], "up": [0, 1, 0], "fov": 40, "width": 64, "height": 48},
  "materials": [{"name": "white", "type": "diffuse", "reflectance": [0.8, 0.8, 0.8]}, {"name": "glass", "type": "dielectric", "ior": 1.5}],
  "luminaires": [{"type": "sphere", "center": [0, 3, 0], "radius": 0.2, "power": [100, 100, 100]}],
  "shapes": [
    )" + shape +
           R"(
  ]
})";
}

// Replaces the camera (line 2 starts with it at column 3).
std::string scene_with_camera(const std::string& camera) {
    return R"({
  "camera": )" +
           camera + R"(,
  "materials": [],
  "luminaires": [],
  "shapes": []
})";
}

// Material text at line 3, column 17.
std::string scene_with_material(const std::string& material) {
    return R"({
  "camera": {"position": [0, 1, 5], "look_at": [0, 1, 0], "up": [0, 1, 0], "fov": 40, "width": 64, "height": 48},
  "materials": [)" +
           material + R"(],
  "luminaires": [],
  "shapes": []
})";
}

#define EXPECT_CONTAINS(haystack, needle) \
    EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << "in: " << (haystack)

// ---------------------------------------------------------------------------------------------
// Accepted scenes

TEST(SceneParser, MapsEveryFieldOfAFullScene) {
    Scene s = parse_scene_string(R"({
  "camera": {"position": [1, 2, 3], "look_at": [0, 1, 0], "up": [0, 0, 1], "fov": 35.5,
             "width": 320, "height": 200},
  "materials": [
    {"name": "red", "type": "diffuse", "reflectance": [0.7, 0.1, 0.1]},
    {"name": "chrome", "type": "mirror", "reflectance": [0.9, 0.9, 0.9]},
    {"name": "glass", "type": "dielectric", "ior": 1.33, "tint": [0.9, 1, 0.95]}
  ],
  "luminaires": [{"type": "sphere", "center": [0, 4, 0], "radius": 0.5, "power": [10, 20, 30]}],
  "shapes": [
    {"type": "sphere", "material": "glass", "center": [0, 1, 0], "radius": 1},
    {"type": "disc", "name": "floor", "material": "red", "center": [0, 0, 0],
     "normal": [0, 2, 0], "radius": 5},
    {"type": "cylinder", "material": "chrome", "base": [0, 0, 0], "top": [0, 2, 0],
     "radius": 0.25, "caps": true},
    {"type": "quad", "material": "red",
     "corners": [[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]]},
    {"type": "triangle", "material": "chrome", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]]}
  ],
  "render": {"method": "twopass", "spp": 16, "time_limit": 2.5, "threads": 3,
             "seed": 1152921504606846977, "max_depth": 5, "exposure": -1.5}
})",
                                 "dir/full.json");
    EXPECT_EQ(s.source_path, "dir/full.json");
    EXPECT_EQ(s.camera.position, Vec3(1, 2, 3));
    EXPECT_EQ(s.camera.up, Vec3(0, 0, 1));
    EXPECT_DOUBLE_EQ(s.camera.fov_degrees, 35.5);
    EXPECT_EQ(s.camera.width, 320);
    EXPECT_EQ(s.camera.height, 200);

    ASSERT_EQ(s.materials.size(), 3u);
    EXPECT_EQ(s.materials[0].type, MaterialType::Diffuse);
    EXPECT_EQ(s.materials[0].reflectance, Vec3(0.7, 0.1, 0.1));
    EXPECT_EQ(s.materials[1].type, MaterialType::Mirror);
    EXPECT_EQ(s.materials[2].type, MaterialType::Dielectric);
    EXPECT_DOUBLE_EQ(s.materials[2].ior, 1.33);
    EXPECT_EQ(s.materials[2].tint, Vec3(0.9, 1, 0.95));

    ASSERT_EQ(s.luminaires.size(), 1u);
    const auto& lum = std::get<SphereLuminaire>(s.luminaires[0]);
    EXPECT_EQ(lum.center, Vec3(0, 4, 0));
    EXPECT_DOUBLE_EQ(lum.radius, 0.5);
    EXPECT_EQ(lum.power, Vec3(10, 20, 30));

    ASSERT_EQ(s.shapes.size(), 5u);
    EXPECT_EQ(s.shapes[0].name, "shapes[0]");
    EXPECT_EQ(s.shapes[0].material, 2);
    EXPECT_DOUBLE_EQ(std::get<SphereShape>(s.shapes[0].geometry).radius, 1);
    EXPECT_EQ(s.shapes[1].name, "floor");
    EXPECT_EQ(s.shapes[1].material, 0);
    EXPECT_EQ(std::get<DiscShape>(s.shapes[1].geometry).normal, Vec3(0, 1, 0));  // normalised
    const auto& cyl = std::get<CylinderShape>(s.shapes[2].geometry);
    EXPECT_TRUE(cyl.caps);
    EXPECT_EQ(cyl.top, Vec3(0, 2, 0));
    EXPECT_EQ(std::get<QuadShape>(s.shapes[3].geometry).corners[2], Vec3(1, 0, 1));
    EXPECT_EQ(std::get<TriangleShape>(s.shapes[4].geometry).vertices[2], Vec3(0, 1, 0));
    EXPECT_EQ(s.shapes[4].material, 1);

    EXPECT_EQ(s.render.method, Method::TwoPass);
    EXPECT_EQ(s.render.spp, 16);
    EXPECT_DOUBLE_EQ(s.render.time_limit, 2.5);
    EXPECT_EQ(s.render.threads, 3);
    EXPECT_EQ(s.render.seed, 1152921504606846977ull);  // 2^60 + 1: not representable as double
    EXPECT_EQ(s.render.max_depth, 5);
    EXPECT_DOUBLE_EQ(s.render.exposure, -1.5);
}

TEST(SceneParser, OptionalKeysTakeTheirDefaults) {
    Scene s = parse_scene_string(
        scene_with_shape(
            R"({"type": "cylinder", "material": "glass", "base": [0, 0, 0], "top": [0, 1, 0], "radius": 1})"),
        "scene.json");
    EXPECT_FALSE(std::get<CylinderShape>(s.shapes[0].geometry).caps);
    EXPECT_EQ(s.materials[1].tint, Vec3(1.0));
    RenderSettings defaults;
    EXPECT_EQ(s.render.spp, defaults.spp);
    EXPECT_EQ(s.render.method, defaults.method);
    EXPECT_EQ(s.render.seed, defaults.seed);
}

TEST(SceneParser, LoadsFromDiskAndReportsMissingFile) {
    auto path = std::filesystem::path(testing::TempDir()) /
                ("penumbra_parser_load_" + std::to_string(getpid()) + ".json");
    {
        std::ofstream out(path);
        out << scene_with_shape(
            R"({"type": "sphere", "material": "white", "center": [0, 0, 0], "radius": 2})");
    }
    Scene s = load_scene(path.string());
    EXPECT_EQ(s.source_path, path.string());
    EXPECT_DOUBLE_EQ(std::get<SphereShape>(s.shapes[0].geometry).radius, 2);
    std::filesystem::remove(path);
    try {
        load_scene(path.string());
        ADD_FAILURE() << "expected a SceneError";
    } catch (const SceneError& e) {
        EXPECT_CONTAINS(e.what(), "penumbra_parser_load_" + std::to_string(getpid()) + ".json");
        EXPECT_CONTAINS(e.what(), "cannot open");
    }
}

// Every ```json block in the user documentation must be a scene that loads.
TEST(SceneParser, EveryDocumentedExampleLoads) {
    std::ifstream in(kSourceDir + "/docs/scene-format.md");
    ASSERT_TRUE(in) << "cannot read docs/scene-format.md";
    std::string line, block;
    bool inside = false;
    int count = 0, start_line = 0, line_number = 0;
    while (std::getline(in, line)) {
        ++line_number;
        if (!inside && line == "```json") {
            inside = true;
            block.clear();
            start_line = line_number + 1;
        } else if (inside && line == "```") {
            inside = false;
            ++count;
            SCOPED_TRACE("docs/scene-format.md block starting at line " +
                         std::to_string(start_line));
            // Relative mesh paths in the examples resolve against scenes/.
            try {
                Scene s = parse_scene_string(block, kSourceDir + "/scenes/doc-example.json");
                EXPECT_FALSE(s.shapes.empty());
            } catch (const SceneError& e) {
                ADD_FAILURE() << e.what();
            }
        } else if (inside) {
            block += line + "\n";
        }
    }
    EXPECT_FALSE(inside) << "unterminated ```json block";
    // One per shape (6), material (3) and luminaire (1) type at least.
    EXPECT_GE(count, 10);
}

// ---------------------------------------------------------------------------------------------
// JSON syntax

TEST(SceneParserErrors, SyntaxErrorHasFileLineColumnAndPath) {
    std::string e = error_of("{\n  \"camera\": {\n    \"fov\": 4x0\n  }\n}");
    EXPECT_CONTAINS(e, "scene.json:3:13: error: camera: invalid JSON");
    EXPECT_CONTAINS(e, "'4x'");
}

TEST(SceneParserErrors, TrailingCommaPointsAtTheBrace) {
    std::string e = error_of("{\n  \"render\": {\"spp\": 4,\n  }\n}");
    EXPECT_CONTAINS(e, "scene.json:3:3: error: render: invalid JSON");
    EXPECT_CONTAINS(e, "expected string literal");
}

TEST(SceneParserErrors, UnexpectedEndOfInput) {
    std::string e = error_of("{\n  \"shapes\": [\n");
    EXPECT_CONTAINS(e, "scene.json:3:1: error: shapes[0]: invalid JSON");
    EXPECT_CONTAINS(e, "end of input");
}

TEST(SceneParserErrors, ColumnsCountCharactersNotBytesAndSkipTheBom) {
    std::string e = error_of("\xEF\xBB\xBF{\"camera\": 1}");
    EXPECT_CONTAINS(e, "scene.json:1:12: error: camera: expected an object, found a number");
    // "\u00fc" (two bytes in UTF-8) before the value counts as one column.
    e = error_of("{\"camera\": {\"\xC3\xBC\": 1}}");
    EXPECT_CONTAINS(e, "scene.json:1:13: error: camera.\xC3\xBC: unknown key");
}

TEST(SceneParserErrors, OverflowingNumberIsRejectedAtItsStart) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "sphere", "material": "white", "center": [0, 0, 0], "radius": 1e999})"));
    EXPECT_CONTAINS(e, "scene.json:6:76: error: shapes[0].radius: number 1e999 is out of range");
    EXPECT_CONTAINS(e, "finite");
}

TEST(SceneParserErrors, OverflowInsideAnArrayNamesTheElement) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "sphere", "material": "white", "center": [0, -2e400, 0], "radius": 1})"));
    EXPECT_CONTAINS(e, "scene.json:6:59: error: shapes[0].center[1]: number -2e400");
}

TEST(SceneParserErrors, DuplicateJsonKey) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "sphere", "material": "white", "center": [0, 0, 0], "radius": 1, "radius": 2})"));
    EXPECT_CONTAINS(e, "scene.json:6:79: error: shapes[0].radius: duplicate key 'radius'");
}

// ---------------------------------------------------------------------------------------------
// Structure: required, unknown and mistyped keys

TEST(SceneParserErrors, MissingRequiredKeyPointsAtTheObject) {
    std::string e = error_of(
        scene_with_shape(R"({"type": "sphere", "material": "white", "center": [0, 0, 0]})"));
    EXPECT_CONTAINS(e, "scene.json:6:5: error: shapes[0].radius: missing required key 'radius'");
}

TEST(SceneParserErrors, UnknownKeyPointsAtTheKeyAndListsTheKnownOnes) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "sphere", "material": "white", "center": [0, 0, 0], "radus": 1})"));
    EXPECT_CONTAINS(
        e, "scene.json:6:66: error: shapes[0].radus: unknown key 'radus'; expected one of: ");
    EXPECT_CONTAINS(e, "center, radius");
}

TEST(SceneParserErrors, UnknownTopLevelKey) {
    std::string e = error_of(R"({
  "camera": {"position": [0, 1, 5], "look_at": [0, 1, 0], "up": [0, 1, 0], "fov": 40, "width": 64, "height": 48},
  "materials": [], "luminaires": [], "shapes": [],
  "lights": []
})");
    EXPECT_CONTAINS(e,
                    "scene.json:4:3: error: lights: unknown key 'lights'; expected one of: camera, "
                    "materials, luminaires, shapes, render");
}

TEST(SceneParserErrors, MissingTopLevelKey) {
    std::string e = error_of("{\"materials\": [], \"luminaires\": [], \"shapes\": []}");
    EXPECT_CONTAINS(e, "scene.json:1:1: error: camera: missing required key 'camera'");
}

TEST(SceneParserErrors, TopLevelMustBeAnObject) {
    std::string e = error_of("\n  [1, 2]");
    EXPECT_CONTAINS(
        e, "scene.json:2:3: error: top level: expected an object, found an array of 2 elements");
}

TEST(SceneParserErrors, WrongTypeNamesTheExpectedType) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "sphere", "material": "white", "center": [0, 0, 0], "radius": "big"})"));
    EXPECT_CONTAINS(e,
                    "scene.json:6:76: error: shapes[0].radius: expected a number, found a string");
}

TEST(SceneParserErrors, ShortVectorNamesTheExpectedShape) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "sphere", "material": "white", "center": [0, 0], "radius": 1})"));
    EXPECT_CONTAINS(e,
                    "scene.json:6:55: error: shapes[0].center: expected an array of 3 numbers, "
                    "found an array of 2 elements");
}

TEST(SceneParserErrors, BadVectorElementNamesItsIndex) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "sphere", "material": "white", "center": [0, null, 0], "radius": 1})"));
    EXPECT_CONTAINS(e,
                    "scene.json:6:59: error: shapes[0].center[1]: expected a number, found null");
}

TEST(SceneParserErrors, ShapesMustBeAnArray) {
    std::string e = error_of(R"({
  "camera": {"position": [0, 1, 5], "look_at": [0, 1, 0], "up": [0, 1, 0], "fov": 40, "width": 64, "height": 48},
  "materials": [], "luminaires": [],
  "shapes": {"type": "sphere"}
})");
    EXPECT_CONTAINS(e,
                    "scene.json:4:13: error: shapes: expected an array of shapes, found an object");
}

// ---------------------------------------------------------------------------------------------
// Values

TEST(SceneParserErrors, NonPositiveRadius) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "sphere", "material": "white", "center": [0, 0, 0], "radius": -1})"));
    EXPECT_CONTAINS(
        e, "scene.json:6:76: error: shapes[0].radius: expected a positive number, found -1");
    e = error_of(scene_with_shape(
        R"({"type": "disc", "material": "white", "center": [0, 0, 0], "normal": [0, 1, 0], "radius": 0})"));
    EXPECT_CONTAINS(
        e, "scene.json:6:95: error: shapes[0].radius: expected a positive number, found 0");
}

TEST(SceneParserErrors, UnknownShapeTypeListsTheKnownOnes) {
    std::string e = error_of(scene_with_shape(R"({"type": "box", "material": "white"})"));
    EXPECT_CONTAINS(e,
                    "scene.json:6:14: error: shapes[0].type: unknown shape type 'box'; expected "
                    "one of: sphere, quad, triangle, disc, cylinder, mesh");
}

TEST(SceneParserErrors, MisspelledTypeKeyIsReportedAsUnknown) {
    std::string e = error_of(scene_with_shape(R"({"tpye": "sphere", "material": "white"})"));
    EXPECT_CONTAINS(e, "scene.json:6:6: error: shapes[0].tpye: unknown key 'tpye'");
}

TEST(SceneParserErrors, UnknownMaterialListsTheKnownOnes) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "sphere", "material": "whte", "center": [0, 0, 0], "radius": 1})"));
    EXPECT_CONTAINS(e,
                    "scene.json:6:36: error: shapes[0].material: unknown material 'whte'; "
                    "expected one of: white, glass");
}

TEST(SceneParserErrors, DegenerateTriangle) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "triangle", "material": "white", "vertices": [[0, 0, 0], [1, 1, 1], [2, 2, 2]]})"));
    EXPECT_CONTAINS(e, "scene.json:6:59: error: shapes[0].vertices: degenerate triangle");
}

TEST(SceneParserErrors, TriangleNeedsThreePoints) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "triangle", "material": "white", "vertices": [[0, 0, 0], [1, 1, 1]]})"));
    EXPECT_CONTAINS(e, "shapes[0].vertices: expected an array of 3 points, found an array of 2");
}

TEST(SceneParserErrors, QuadCornersMustBeCoplanar) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "quad", "material": "white", "corners": [[0, 0, 0], [1, 0, 0], [1, 0.1, 1], [0, 0, 1]]})"));
    EXPECT_CONTAINS(e, "scene.json:6:54: error: shapes[0].corners: the corners are not coplanar");
}

TEST(SceneParserErrors, QuadMustBeConvex) {
    // A bow-tie: corners 2 and 3 swapped.
    std::string e = error_of(scene_with_shape(
        R"({"type": "quad", "material": "white", "corners": [[0, 0, 0], [1, 0, 0], [0, 0, 1], [1, 0, 1]]})"));
    EXPECT_CONTAINS(e, "scene.json:6:54: error: shapes[0].corners: ");
    EXPECT_TRUE(e.find("not convex") != std::string::npos ||
                e.find("degenerate") != std::string::npos)
        << e;
    // An arrow head: really concave.
    e = error_of(scene_with_shape(
        R"({"type": "quad", "material": "white", "corners": [[0, 0, 0], [2, 0, 0], [0, 0, 2], [0.5, 0, 0.5]]})"));
    EXPECT_CONTAINS(e, "shapes[0].corners: the quad is not convex");
}

TEST(SceneParserErrors, QuadMustNotBeDegenerate) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "quad", "material": "white", "corners": [[0, 0, 0], [1, 0, 0], [1, 0, 0], [0, 0, 1]]})"));
    EXPECT_CONTAINS(e, "shapes[0].corners: degenerate quad: corners 1 and 2 coincide");
    e = error_of(scene_with_shape(
        R"({"type": "quad", "material": "white", "corners": [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 0, 1]]})"));
    EXPECT_CONTAINS(e, "shapes[0].corners: degenerate quad: corners 0, 1 and 2 are collinear");
}

TEST(SceneParserErrors, DiscNormalMustBeNonzero) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "disc", "material": "white", "center": [0, 0, 0], "normal": [0, 0, 0], "radius": 1})"));
    EXPECT_CONTAINS(e, "scene.json:6:74: error: shapes[0].normal: expected a nonzero vector");
}

TEST(SceneParserErrors, CylinderEndsMustDifferAndCapsIsABool) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "cylinder", "material": "white", "base": [0, 1, 0], "top": [0, 1, 0], "radius": 1})"));
    EXPECT_CONTAINS(e,
                    "scene.json:6:73: error: shapes[0].top: top must be at least 1e-06 from base");
    e = error_of(scene_with_shape(
        R"({"type": "cylinder", "material": "white", "base": [0, 0, 0], "top": [0, 1, 0], "radius": 1, "caps": 1})"));
    EXPECT_CONTAINS(e, "shapes[0].caps: expected true or false, found a number");
}

TEST(SceneParserErrors, CameraValidation) {
    const std::string good_prefix =
        R"({"position": [0, 1, 5], "look_at": [0, 1, 0], "up": [0, 1, 0], )";
    std::string e =
        error_of(scene_with_camera(good_prefix + R"("fov": 180, "width": 64, "height": 48})"));
    EXPECT_CONTAINS(e, "scene.json:2:83: error: camera.fov: expected a vertical field of view");
    e = error_of(scene_with_camera(good_prefix + R"("fov": 40, "width": 0, "height": 48})"));
    EXPECT_CONTAINS(e, "scene.json:2:96: error: camera.width: expected an integer >= 1, found 0");
    e = error_of(scene_with_camera(good_prefix + R"("fov": 40, "width": 64, "height": 4.5})"));
    EXPECT_CONTAINS(e, "camera.height: expected an integer, found 4.5");
    e = error_of(scene_with_camera(
        R"({"position": [0, 1, 5], "look_at": [0, 1, 5], "up": [0, 1, 0], "fov": 40, "width": 64, "height": 48})"));
    EXPECT_CONTAINS(e, "scene.json:2:48: error: camera.look_at: look_at must differ from position");
    e = error_of(scene_with_camera(
        R"({"position": [0, 5, 0], "look_at": [0, 1, 0], "up": [0, 1, 0], "fov": 40, "width": 64, "height": 48})"));
    EXPECT_CONTAINS(e, "scene.json:2:65: error: camera.up: up must not be parallel");
    e = error_of(scene_with_camera(R"({"position": [0, 1, 5]})"));
    EXPECT_CONTAINS(e, "scene.json:2:13: error: camera.look_at: missing required key 'look_at'");
}

TEST(SceneParserErrors, MaterialValidation) {
    std::string e = error_of(scene_with_material(
        R"({"name": "red", "type": "diffuse", "reflectance": [0.5, 0.5, 1.5]})"));
    EXPECT_CONTAINS(
        e,
        "scene.json:3:78: error: materials[0].reflectance[2]: expected a value in [0, 1], "
        "found 1.5");
    e = error_of(scene_with_material(R"({"name": "g", "type": "dielectric", "ior": 0})"));
    EXPECT_CONTAINS(
        e, "scene.json:3:60: error: materials[0].ior: expected a positive number, found 0");
    e = error_of(scene_with_material(
        R"({"name": "g", "type": "dielectric", "ior": 1.5, "reflectance": [1, 1, 1]})"));
    EXPECT_CONTAINS(e,
                    "materials[0].reflectance: unknown key 'reflectance'; expected one of: name, "
                    "type, ior, tint");
    e = error_of(scene_with_material(R"({"name": "m", "type": "metal"})"));
    EXPECT_CONTAINS(e,
                    "scene.json:3:39: error: materials[0].type: unknown material type 'metal'; "
                    "expected one of: diffuse, mirror, dielectric");
    e = error_of(scene_with_material(R"({"name": "m", "type": "mirror"})"));
    EXPECT_CONTAINS(e, "scene.json:3:17: error: materials[0].reflectance: missing required key");
}

TEST(SceneParserErrors, DuplicateMaterialNamesNameBothPlaces) {
    std::string e = error_of(scene_with_material(
        R"({"name": "a", "type": "mirror", "reflectance": [1, 1, 1]}, {"name": "a", "type": "mirror", "reflectance": [1, 1, 1]})"));
    EXPECT_CONTAINS(e,
                    "scene.json:3:85: error: materials[1].name: duplicate material name 'a' (first "
                    "defined at scene.json:3:26)");
}

TEST(SceneParserErrors, LuminaireValidation) {
    std::string text = scene_with_shape(
        R"({"type": "sphere", "material": "white", "center": [0, 0, 0], "radius": 1})");
    std::string bad = text;
    bad.replace(bad.find("\"type\": \"sphere\", \"center\": [0, 3, 0]"), 16, "\"type\": \"spot\"");
    std::string e = error_of(bad);
    EXPECT_CONTAINS(e,
                    "scene.json:4:27: error: luminaires[0].type: unknown luminaire type 'spot'; "
                    "expected one of: sphere, quad, disc, polygon");
    bad = text;
    bad.replace(bad.find("[100, 100, 100]"), 15, "[100, -1, 100]");
    e = error_of(bad);
    EXPECT_CONTAINS(
        e,
        "scene.json:4:88: error: luminaires[0].power[1]: expected a value in [0, 1e+12], "
        "found -1");
}

TEST(SceneParserErrors, RenderValidation) {
    std::string base = scene_with_shape(
        R"({"type": "sphere", "material": "white", "center": [0, 0, 0], "radius": 1})");
    auto with_render = [&](const std::string& render) {
        std::string text = base;
        text.insert(text.rfind('}'), ",\n  \"render\": " + render + "\n");
        return text;
    };
    // The render object starts at line 9, column 13.
    std::string e = error_of(with_render(R"({"method": "photon"})"));
    EXPECT_CONTAINS(e,
                    "scene.json:9:24: error: render.method: unknown method 'photon'; expected one "
                    "of: path, twopass, bdpt");
    e = error_of(with_render(R"({"spp": 0})"));
    EXPECT_CONTAINS(e, "scene.json:9:21: error: render.spp: expected an integer >= 1, found 0");
    e = error_of(with_render(R"({"seed": -3})"));
    EXPECT_CONTAINS(e, "render.seed: expected a non-negative integer, found -3");
    e = error_of(with_render(R"({"time_limit": -1})"));
    EXPECT_CONTAINS(e, "render.time_limit: expected a number >= 0, found -1");
    e = error_of(with_render(R"({"sp": 4})"));
    EXPECT_CONTAINS(e,
                    "scene.json:9:14: error: render.sp: unknown key 'sp'; expected one of: method, "
                    "spp, time_limit, threads, seed, max_depth, exposure");
    e = error_of(with_render(R"({"refine_texels": 0})"));
    EXPECT_CONTAINS(e, "render.refine_texels: expected a positive number, found 0");
    Scene s =
        parse_scene_string(with_render(R"({"max_depth": 3, "refine_texels": 0.5})"), "scene.json");
    EXPECT_EQ(s.render.max_depth, 3);
    EXPECT_DOUBLE_EQ(s.render.refine_texels, 0.5);
    EXPECT_EQ(s.render.confusion_kernel, ConfusionKernel::Disc);
    s = parse_scene_string(with_render(R"({"confusion_kernel": "gaussian"})"), "scene.json");
    EXPECT_EQ(s.render.confusion_kernel, ConfusionKernel::Gaussian);
    e = error_of(with_render(R"({"confusion_kernel": "box"})"));
    EXPECT_CONTAINS(e, "render.confusion_kernel");
}

// ---------------------------------------------------------------------------------------------
// Meshes

TEST(SceneParserMesh, InlineMeshDropsDegenerateTrianglesAndTransforms) {
    Scene s = parse_scene_string(scene_with_shape(R"({"type": "mesh", "material": "white",
      "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]],
      "triangles": [[0, 1, 2], [0, 1, 3], [1, 1, 2]],
      "transform": {"scale": [2, 3, 4], "translate": [1, 1, 1]}})"),
                                 "scene.json");
    const auto& mesh = std::get<MeshShape>(s.shapes[0].geometry);
    EXPECT_EQ(mesh.source, "inline");
    ASSERT_EQ(mesh.triangles.size(), 1u);
    EXPECT_EQ(mesh.triangles[0], (std::array<int, 3>{0, 1, 2}));
    ASSERT_EQ(mesh.vertices.size(), 4u);
    EXPECT_EQ(mesh.vertices[1], Vec3(3, 1, 1));
    EXPECT_EQ(mesh.vertices[2], Vec3(1, 4, 1));
}

TEST(SceneParserMesh, InlineIndexOutOfRange) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "mesh", "material": "white", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "triangles": [[0, 1, 2], [0, 1, 3]]})"));
    EXPECT_CONTAINS(e,
                    "scene.json:6:122: error: shapes[0].triangles[1][2]: vertex index 3 is out of "
                    "range; 'vertices' has 3 points");
}

TEST(SceneParserMesh, AllDegenerateIsAnError) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "mesh", "material": "white", "vertices": [[0, 0, 0], [1, 0, 0], [2, 0, 0]], "triangles": [[0, 1, 2]]})"));
    EXPECT_CONTAINS(e,
                    "scene.json:6:103: error: shapes[0].triangles: the mesh has no triangle with "
                    "nonzero area");
}

TEST(SceneParserMesh, FileAndInlineAreExclusiveAndOneIsRequired) {
    std::string e = error_of(scene_with_shape(
        R"({"type": "mesh", "material": "white", "file": "a.obj", "vertices": []})"));
    EXPECT_CONTAINS(e, "scene.json:6:51: error: shapes[0].file: give either 'file' or inline");
    e = error_of(scene_with_shape(R"({"type": "mesh", "material": "white"})"));
    EXPECT_CONTAINS(e, "scene.json:6:5: error: shapes[0].file: missing required key 'file'");
}

TEST(SceneParserMesh, ZeroScaleIsAnError) {
    std::string e = error_of(
        scene_with_shape(
            R"({"type": "mesh", "material": "white", "file": "square.obj", "transform": {"scale": [1, 0, 1]}})"),
        kDataDir + "/scene.json");
    EXPECT_CONTAINS(e, "scene.json:6:88: error: shapes[0].transform.scale: scale must be nonzero");
}

void expect_near(Vec3 a, Vec3 b) {
    EXPECT_NEAR(a.x, b.x, 1e-12) << "y " << a.y << " z " << a.z;
    EXPECT_NEAR(a.y, b.y, 1e-12);
    EXPECT_NEAR(a.z, b.z, 1e-12);
}

TEST(SceneParserMesh, ObjFileWithTransform) {
    // Scale by 2, rotate 90 degrees about +z (x -> y), then translate by (10, 0, 0).
    Scene s = parse_scene_string(
        scene_with_shape(R"({"type": "mesh", "material": "white", "file": "square.obj",
      "transform": {"translate": [10, 0, 0], "scale": 2, "rotate": {"axis": [0, 0, 3], "degrees": 90}}})"),
        kDataDir + "/scene.json");
    const auto& mesh = std::get<MeshShape>(s.shapes[0].geometry);
    EXPECT_EQ(mesh.source, "square.obj");
    ASSERT_EQ(mesh.vertices.size(), 5u);
    expect_near(mesh.vertices[0], Vec3(10, 0, 0));
    expect_near(mesh.vertices[1], Vec3(10, 2, 0));
    expect_near(mesh.vertices[2], Vec3(8, 2, 0));
    expect_near(mesh.vertices[3], Vec3(8, 0, 0));
    // The quad became two triangles; the zero-area face 1 2 5 was dropped.
    ASSERT_EQ(mesh.triangles.size(), 2u);
    for (const auto& t : mesh.triangles) {
        for (int i : t) EXPECT_LT(i, 4);
    }
}

TEST(SceneParserMesh, AsciiPlySkipsOtherPropertiesAndElements) {
    MeshShape mesh = load_ply(kDataDir + "/square_ascii.ply");
    ASSERT_EQ(mesh.vertices.size(), 4u);
    EXPECT_EQ(mesh.vertices[2], Vec3(1, 1, 0));
    EXPECT_EQ(mesh.vertices[3], Vec3(0, 1, 0));
    ASSERT_EQ(mesh.triangles.size(), 2u);
    EXPECT_EQ(mesh.triangles[0], (std::array<int, 3>{0, 1, 2}));
    EXPECT_EQ(mesh.triangles[1], (std::array<int, 3>{0, 2, 3}));

    Scene s = parse_scene_string(
        scene_with_shape(R"({"type": "mesh", "material": "white", "file": "square_ascii.ply",
      "transform": {"translate": [0, 0, -1], "rotate": {"axis": [1, 0, 0], "degrees": 180}}})"),
        kDataDir + "/scene.json");
    const auto& placed = std::get<MeshShape>(s.shapes[0].geometry);
    EXPECT_EQ(placed.source, "square_ascii.ply");
    expect_near(placed.vertices[2], Vec3(1, -1, -1));
}

// A PLY with doubles for positions, a uchar colour to skip, and uint-counted int indices.
std::string binary_ply(bool big_endian) {
    std::string out = std::string("ply\nformat ") +
                      (big_endian ? "binary_big_endian" : "binary_little_endian") +
                      " 1.0\nelement vertex 4\nproperty double x\nproperty double y\n"
                      "property double z\nproperty uchar red\nelement face 1\n"
                      "property list uint int vertex_indices\nend_header\n";
    bool swap = big_endian != (std::endian::native == std::endian::big);
    auto put = [&](const auto& value) {
        char raw[sizeof(value)];
        std::memcpy(raw, &value, sizeof(value));
        if (swap) std::reverse(raw, raw + sizeof(value));
        out.append(raw, sizeof(value));
    };
    const double positions[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0.5}, {0, 1, 0.25}};
    for (const auto& p : positions) {
        put(p[0]);
        put(p[1]);
        put(p[2]);
        put(static_cast<unsigned char>(200));
    }
    put(static_cast<uint32_t>(4));
    for (int32_t i : {3, 2, 1, 0}) put(i);
    return out;
}

TEST(SceneParserMesh, BinaryPlyBothEndiannesses) {
    for (bool big : {false, true}) {
        SCOPED_TRACE(big ? "big endian" : "little endian");
        MeshShape mesh = parse_ply(binary_ply(big), "mem.ply");
        ASSERT_EQ(mesh.vertices.size(), 4u);
        EXPECT_EQ(mesh.vertices[2], Vec3(1, 1, 0.5));
        EXPECT_EQ(mesh.vertices[3], Vec3(0, 1, 0.25));
        ASSERT_EQ(mesh.triangles.size(), 2u);
        EXPECT_EQ(mesh.triangles[0], (std::array<int, 3>{3, 2, 1}));
        EXPECT_EQ(mesh.triangles[1], (std::array<int, 3>{3, 1, 0}));
    }
}

TEST(SceneParserMesh, BinaryPlyFileThroughTheScene) {
    auto dir = std::filesystem::path(testing::TempDir()) /
               ("penumbra_parser_ply_" + std::to_string(getpid()));
    std::filesystem::create_directories(dir / "meshes");
    {
        std::ofstream out(dir / "meshes" / "quad_be.ply", std::ios::binary);
        out << binary_ply(true);
    }
    Scene s = parse_scene_string(
        scene_with_shape(R"({"type": "mesh", "material": "white", "file": "meshes/quad_be.ply",
      "transform": {"scale": [1, 2, 4], "translate": [0, 0, 1]}})"),
        (dir / "scene.json").string());
    const auto& mesh = std::get<MeshShape>(s.shapes[0].geometry);
    EXPECT_EQ(mesh.source, "meshes/quad_be.ply");
    EXPECT_EQ(mesh.vertices[2], Vec3(1, 2, 3));
    EXPECT_EQ(mesh.vertices[3], Vec3(0, 2, 2));
    std::filesystem::remove_all(dir);
}

TEST(SceneParserMesh, TruncatedBinaryPly) {
    std::string bytes = binary_ply(false);
    bytes.resize(bytes.size() - 3);
    try {
        parse_ply(bytes, "cut.ply");
        ADD_FAILURE() << "expected a MeshError";
    } catch (const MeshError& e) {
        EXPECT_CONTAINS(e.what(), "cut.ply: binary data at byte");
        EXPECT_CONTAINS(e.what(), "unexpected end of file; expected face 0 vertex_indices[3]");
    }
}

TEST(SceneParserMesh, PlyHeaderErrorsHaveLineNumbers) {
    try {
        parse_ply("ply\nformat ascii 1.0\nelement vertex 1\nproperty flaot x\nend_header\n",
                  "h.ply");
        ADD_FAILURE() << "expected a MeshError";
    } catch (const MeshError& e) {
        EXPECT_CONTAINS(e.what(), "h.ply:4: unknown property type 'flaot'");
    }
    try {
        parse_ply("solid cube\n", "h.stl.ply");
        ADD_FAILURE() << "expected a MeshError";
    } catch (const MeshError& e) {
        EXPECT_CONTAINS(e.what(), "h.stl.ply:1: not a PLY file");
    }
}

std::string mesh_file_error(const std::string& file) {
    return error_of(
        scene_with_shape(R"({"type": "mesh", "material": "white", "file": ")" + file + R"("})"),
        kDataDir + "/scene.json");
}

TEST(SceneParserMesh, BadMeshFilesNameTheScenePositionAndTheFileProblem) {
    std::string e = mesh_file_error("bad_token.ply");
    EXPECT_CONTAINS(e,
                    "scene.json:6:51: error: shapes[0].file: cannot load mesh 'bad_token.ply': ");
    EXPECT_CONTAINS(e, "bad_token.ply:11: expected a finite number for vertex 1 y, found 'zero'");

    e = mesh_file_error("bad_index.ply");
    EXPECT_CONTAINS(e, "shapes[0].file: cannot load mesh 'bad_index.ply'");
    EXPECT_CONTAINS(e, "bad_index.ply:13: face 0 refers to vertex 7; the file has 3 vertices");

    e = mesh_file_error("missing.obj");
    EXPECT_CONTAINS(e, "scene.json:6:51: error: shapes[0].file: cannot load mesh 'missing.obj'");
    EXPECT_CONTAINS(e, "cannot open file (No such file or directory)");

    e = mesh_file_error("bad_index.obj");
    EXPECT_CONTAINS(e, "shapes[0].file: cannot load mesh 'bad_index.obj'");
    EXPECT_CONTAINS(e,
                    "bad_index.obj:4: a face refers to vertex 9, which does not exist (there are 3 "
                    "vertices so far)");

    e = mesh_file_error("flat.obj");
    EXPECT_CONTAINS(
        e, "scene.json:6:51: error: shapes[0].file: the mesh has no triangle with nonzero area");

    e = mesh_file_error("square.stl");
    EXPECT_CONTAINS(e, "unsupported mesh format '.stl'; expected .obj or .ply");
}

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

// A scene whose only luminaire is `luminaire` (line 4, column 18).
std::string scene_with_luminaire(const std::string& luminaire) {
    return R"({
  "camera": {"position": [0, 1, 5], "look_at": [0, 1, 0], "up": [0, 1, 0], "fov": 40, "width": 64, "height": 48},
  "materials": [],
  "luminaires": [)" +
           luminaire + R"(],
  "shapes": []
})";
}

TEST(SceneParser, PlanarLuminaires) {
    Scene s = parse_scene_string(
        scene_with_luminaire(
            R"({"type": "quad", "corners": [[0, 2, 0], [1, 2, 0], [1, 2, 1], [0, 2, 1]], "power": [10, 20, 30]},
    {"type": "disc", "center": [0, 2, 0], "normal": [0, -2, 0], "radius": 0.5, "power": [1, 1, 1], "two_sided": true},
    {"type": "polygon", "vertices": [[0, 2, 0], [1, 2, 0], [1.5, 2, 0.5], [0.5, 2, 1]], "power": [5, 5, 5]})"),
        "scene.json");
    ASSERT_EQ(s.luminaires.size(), 3u);
    const auto& q = std::get<QuadLuminaire>(s.luminaires[0]);
    EXPECT_EQ(q.corners[2], Vec3(1, 2, 1));
    EXPECT_EQ(q.power, Rgb(10, 20, 30));
    EXPECT_FALSE(q.two_sided);
    const auto& d = std::get<DiscLuminaire>(s.luminaires[1]);
    EXPECT_EQ(d.normal, Vec3(0, -1, 0));  // normalised
    EXPECT_TRUE(d.two_sided);
    EXPECT_EQ(std::get<PolygonLuminaire>(s.luminaires[2]).vertices.size(), 4u);
}

TEST(SceneParserErrors, PlanarLuminaireValidation) {
    auto expect = [](const std::string& luminaire, const std::string& message) {
        EXPECT_CONTAINS(error_of(scene_with_luminaire(luminaire)), message);
    };
    expect(
        R"({"type": "quad", "corners": [[0, 2, 0], [1, 2, 0], [1, 2.5, 1], [0, 2, 1]], "power": [1, 1, 1]})",
        "scene.json:4:46: error: luminaires[0].corners: the corners are not coplanar");
    expect(
        R"({"type": "quad", "corners": [[0, 2, 0], [0, 2, 2], [2, 2, 2], [0.5, 2, 1.5]], "power": [1, 1, 1]})",
        "luminaires[0].corners: the quad is not convex");
    expect(
        R"({"type": "quad", "corners": [[0, 2, 0], [0, 2, 0], [1, 2, 1], [0, 2, 1]], "power": [1, 1, 1]})",
        "luminaires[0].corners: degenerate quad: corners 0 and 1 coincide");
    expect(
        R"({"type": "polygon", "vertices": [[0, 2, 0], [1, 2, 0], [2, 2, 0]], "power": [1, 1, 1]})",
        "luminaires[0].vertices: degenerate polygon: the corners enclose no area");
    expect(R"({"type": "polygon", "vertices": [[0, 2, 0], [1, 2, 0]], "power": [1, 1, 1]})",
           "luminaires[0].vertices: expected an array of 3 to 1024 points");
    // A pentagram turns one way at every corner but winds round twice.
    expect(
        R"({"type": "polygon", "vertices": [[1, 0, 0], [-0.809, 0, 0.588], [0.309, 0, -0.951], [0.309, 0, 0.951], [-0.809, 0, -0.588]], "power": [1, 1, 1]})",
        "luminaires[0].vertices: the polygon is not convex");
    expect(
        R"({"type": "disc", "center": [0, 2, 0], "normal": [0, 0, 0], "radius": 0.5, "power": [1, 1, 1]})",
        "luminaires[0].normal: expected a nonzero vector");
    expect(
        R"({"type": "disc", "center": [0, 2, 0], "normal": [0, -1, 0], "radius": 0, "power": [1, 1, 1]})",
        "luminaires[0].radius:");
    expect(
        R"({"type": "disc", "center": [0, 2, 0], "normal": [0, -1, 0], "radius": 1, "power": [1, 1, 1], "sides": 2})",
        "luminaires[0].sides: unknown key 'sides'");
    expect(
        R"({"type": "quad", "corners": [[0, 2, 0], [1, 2, 0], [1, 2, 1], [0, 2, 1]], "power": [1, 1, 1], "two_sided": 1})",
        "luminaires[0].two_sided:");
}

}  // namespace
}  // namespace penumbra
