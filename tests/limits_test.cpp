// Impossible requests, stopping early, and a luminaire shut in (issue 15): each test is a
// finding of the hardening audit, and each fails on the code before the fix (a bare
// std::bad_alloc after minutes, no bound, a lost render, or a silent wrong answer).
#include "render/limits.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "core/interrupt.h"
#include "geometry/traceable_scene.h"
#include "io/input_limits.h"
#include "io/mesh_io.h"
#include "io/scene_parser.h"
#include "lightpass/light_pass.h"
#include "maps/illumination_map.h"
#include "render/enclosure.h"
#include "render/progressive.h"
#include "render/render.h"
#include "tests/scene_text.h"
#include "tests/temp_dir_test.h"

namespace penumbra {
namespace {

namespace fs = std::filesystem;
const std::string kData = std::string(PENUMBRA_SOURCE_DIR) + "/tests/data";

#define EXPECT_CONTAINS(text, part) \
    EXPECT_NE(std::string(text).find(part), std::string::npos) << "in: " << (text)

using testing::scene_text;

// --- Limits before the work -------------------------------------------------------------------

Scene parsed(const std::string& text) { return parse_scene_string(text, kData + "/scene.json"); }

std::string limit_error(const Scene& scene, const RenderSettings& s) {
    try {
        check_limits(scene, s);
    } catch (const LimitError& e) {
        return e.what();
    }
    ADD_FAILURE() << "expected a LimitError";
    return "";
}

// The default scene with a strip of 200,000 triangles.
Scene strip_scene() {
    MeshShape mesh;
    for (int i = 0; i <= 100000; ++i) {
        mesh.vertices.push_back(Vec3(i * 1e-3, 0, (i % 2) * 1e-3));
        mesh.vertices.push_back(Vec3(i * 1e-3, 1, (i % 3) * 1e-3));
    }
    for (int i = 0; i < 100000; ++i) {
        mesh.triangles.push_back({2 * i, 2 * i + 2, 2 * i + 1});
        mesh.triangles.push_back({2 * i + 1, 2 * i + 2, 2 * i + 3});
    }
    Scene scene = parsed(scene_text(""));
    scene.shapes.push_back(Shape{mesh, 0, "strip"});
    return scene;
}

// The default scene's surfaces, seen from right above the floor: the view asks for fine maps.
struct CloseFloor {
    Scene scene = parsed(scene_text(""));
    TraceableScene traceable{scene};
    Camera close = [](Camera c) {
        c.position = Vec3(0, 0.05, 0);
        return c;
    }(scene.camera);
    std::vector<bool> wants = std::vector<bool>(traceable.surfaces().size(), true);
    void build(IlluminationMaps& maps, const MapSettings& ms) const {
        maps.build(traceable.surfaces(), wants, close, ms);
    }
};

TEST(HardeningLimits, AnAbsurdCameraIsRefusedBeforeAnythingIsAllocated) {
    Scene scene = parsed(scene_text(""));
    scene.camera.width = scene.camera.height = 1000000000;
    for (Method m : {Method::TwoPass, Method::Path}) {
        RenderSettings s = scene.render;
        s.method = m;
        std::string e = limit_error(scene, s);
        EXPECT_CONTAINS(e, "camera.width x camera.height = 1000000000 x 1000000000");
        EXPECT_CONTAINS(e, "over the memory limit of 8.0 GiB (--memory-limit");
        // render() refuses too (it printed a bare std::bad_alloc, after minutes for two-pass).
        EXPECT_THROW(render(scene, s), LimitError);
    }
}

TEST(HardeningLimits, LightRaysAreBoundedAndTheGridCannotOverflow) {
    Scene scene = parsed(scene_text(""));
    RenderSettings s = scene.render;
    s.light_rays = 1000000000000;
    EXPECT_CONTAINS(limit_error(scene, s), "--light-rays 1000000000000 (render.light_rays)");
    // nv = 2 nu stays an int however many pencils are asked for.
    int64_t cells = light_pass_cells(std::numeric_limits<int64_t>::max());
    EXPECT_EQ(cells, int64_t(kMaxGridRows) * 2 * kMaxGridRows);
    EXPECT_EQ(light_pass_cells(1 << 20), int64_t(724) * 1448);
}

// A one-sided panel traced from a single patch has a sphere grid of twice --light-rays cells
// (its back half skipped): the estimate counts that grid, not the sphere luminaire's.
TEST(HardeningLimits, TheGridEstimateIsTheLargestSourcesGrid) {
    Scene scene = parsed(scene_text(""));
    RenderSettings s = scene.render;
    s.method = Method::TwoPass;
    s.light_rays = 1 << 20;
    double sphere = estimate_resources(scene, s).grid_bytes;
    EXPECT_DOUBLE_EQ(sphere, light_pass_grid_bytes(1 << 20, false));
    scene.luminaires = {QuadLuminaire{
        {Vec3(-0.5, 2, -0.5), Vec3(0.5, 2, -0.5), Vec3(0.5, 2, 0.5), Vec3(-0.5, 2, 0.5)},
        Rgb(100.0)}};
    s.area_patches = 1;
    EXPECT_DOUBLE_EQ(estimate_resources(scene, s).grid_bytes,
                     light_pass_grid_bytes(2 << 20, false));
    s.area_patches = 0;  // 3 x 3 patches, each of 2 / 9 of the cells
    EXPECT_DOUBLE_EQ(estimate_resources(scene, s).grid_bytes, sphere);
    std::get<QuadLuminaire>(scene.luminaires[0]).two_sided = true;
    s.area_patches = 1;
    EXPECT_DOUBLE_EQ(estimate_resources(scene, s).grid_bytes, sphere);
}

TEST(HardeningLimits, MeshesAreEstimatedAgainstBothCaps) {
    Scene scene = strip_scene();
    RenderSettings s = scene.render;
    s.light_rays = 4096;
    s.memory_limit_mb = 4;
    EXPECT_CONTAINS(limit_error(scene, s),
                    "the meshes' 200000 triangles (the largest: 'strip', 200000 triangles) need "
                    "about 61.0 MiB");
    s.memory_limit_mb = 8192;
    // The charts' tables, 8 bytes a triangle (1.5 MiB), in every form: 3 map sets in the
    // ratio form (occluded, unoccluded, indirect), 1 in the negative form.
    s.map_memory_mb = 1;
    EXPECT_CONTAINS(limit_error(scene, s), "need at least 1.5 MiB (3 map sets, the charts'");
    s.shadow_form = ShadowForm::Negative;
    EXPECT_CONTAINS(limit_error(scene, s), "need at least 1.5 MiB (1 map set, the charts'");
    EXPECT_CONTAINS(limit_error(scene, s), "over the cap of 1.0 MiB (--map-memory");
    s.map_memory_mb = 2;
    EXPECT_NO_THROW(check_limits(scene, s));
}

TEST(HardeningLimits, LuminaireCountIsCappedAndALongLightPassIsWarnedOf) {
    Scene scene = parsed(scene_text(""));
    scene.luminaires.assign(10000, scene.luminaires[0]);
    EXPECT_CONTAINS(limit_error(scene, scene.render), "10000 luminaires; the limit is 1024");
    scene.luminaires.resize(1024);
    RenderSettings s = scene.render;
    EXPECT_TRUE(check_limits(scene, s).empty());  // 2^30 pencils: long, but not yet warned of
    s.light_rays = 2 << 20;
    auto warnings = check_limits(scene, s);
    ASSERT_EQ(warnings.size(), 1u);
    EXPECT_CONTAINS(warnings[0], "1024 luminaires x --light-rays 2097152");
}

TEST(HardeningLimits, TheMapCapIsOnAllSetsTogether) {
    // A cap per set let 3.3 GiB of maps through a 2048 MiB cap.
    CloseFloor floor;
    MapSettings ms;
    ms.memory_cap_bytes = 4 << 20;
    ms.min_log2 = 3;
    IlluminationMaps one, nine;
    floor.build(one, ms);
    ms.texel_sets = 9;
    floor.build(nine, ms);
    auto total = [](const IlluminationMaps& m, int sets) {
        double texels = 0;
        for (const MapInfo& i : m.info()) texels += double(i.pyramid_texels);
        return double(m.memory_bytes()) + (sets - 1) * texels * sizeof(TexelPower);
    };
    EXPECT_LE(total(one, 1), double(ms.memory_cap_bytes));
    EXPECT_LE(total(nine, 9), double(ms.memory_cap_bytes));
    EXPECT_GT(nine.info()[0].reduced_by, one.info()[0].reduced_by);
}

// The cap is on the total: --memory-limit covers the maps beside the image, the grid and the
// meshes, with --map-memory a cap within it. Before, the maps were checked against
// --map-memory alone, so a render under --memory-limit could hold up to 2 GiB more.
TEST(HardeningLimits, TheMemoryLimitCoversTheMapsToo) {
    // Before anything is read or built: the meshes' least map memory beside the rest.
    Scene scene = strip_scene();
    RenderSettings s = scene.render;
    s.light_rays = 4096;
    ResourceEstimate e = estimate_resources(scene, s);
    constexpr double kMiB = 1024.0 * 1024.0;
    ASSERT_NEAR(e.min_map_bytes, 200000 * 8.0, 1.0);
    s.memory_limit_mb = (e.total_bytes() + 0.5 * e.min_map_bytes) / kMiB;
    std::string what = limit_error(scene, s);
    EXPECT_CONTAINS(what,
                    "need at least 1.5 MiB; with the image, the light pass's grid and the "
                    "meshes (61.");
    EXPECT_CONTAINS(what, "(--memory-limit, render.memory_limit_mb)");
    s.memory_limit_mb = (e.total_bytes() + 2 * e.min_map_bytes) / kMiB;
    EXPECT_NO_THROW(check_limits(scene, s));
    // The budget the maps get: what the limit leaves them, when that is below --map-memory.
    MapBudget b = map_budget(scene, s);
    EXPECT_NEAR(b.other_bytes, e.total_bytes(), 1.0);
    EXPECT_NEAR(b.total_limit_bytes - b.other_bytes, 2 * e.min_map_bytes, 1.0);
    EXPECT_EQ(b.map_cap_bytes, 2048 * kMiB);
}

TEST(HardeningLimits, MapsAreCoarsenedToWhatTheMemoryLimitLeavesThemOrRefused) {
    CloseFloor floor;
    MapSettings ms;
    ms.memory_cap_bytes = size_t(1) << 30;
    ms.min_log2 = 3;
    IlluminationMaps free_maps, limited;
    floor.build(free_maps, ms);
    ASSERT_GT(free_maps.memory_bytes(), size_t(8) << 20);
    ms.total_limit_bytes = 10 << 20;
    ms.other_bytes = 6 << 20;  // leaves the maps 4 MiB
    floor.build(limited, ms);
    EXPECT_LE(double(limited.memory_bytes()), 4.0 * (1 << 20));
    EXPECT_GT(limited.info()[0].reduced_by, free_maps.info()[0].reduced_by);
    // Nothing left to coarsen: refused, naming the maps, the rest, the sum and the limit.
    ms.min_log2 = ms.max_log2 = 11;
    IlluminationMaps refused;
    try {
        floor.build(refused, ms);
        ADD_FAILURE() << "expected the maps to be refused";
    } catch (const std::runtime_error& err) {
        std::string what = err.what();
        EXPECT_CONTAINS(what, "with the image, the light pass's grid and the meshes (6.0 MiB)");
        EXPECT_CONTAINS(what, "over the memory limit of 10.0 MiB (--memory-limit");
        EXPECT_CONTAINS(what, "Raise --memory-limit");
    }
    // With --map-memory the tighter cap, that one is named.
    ms.memory_cap_bytes = 2 << 20;
    try {
        floor.build(refused, ms);
        ADD_FAILURE() << "expected the maps to be refused";
    } catch (const std::runtime_error& err) {
        EXPECT_CONTAINS(err.what(), "over the cap of 2.0 MiB (--map-memory");
    }
}

// Mesh files are counted before they are read: a PLY file by its header, an OBJ file by a scan
// of its v and f lines that keeps nothing.
TEST(HardeningLimits, MeshFilesAreCountedAsTheReadersReadThem) {
    for (const char* name : {"square.obj", "flat.obj"}) {
        MeshFileCounts c = count_mesh_file(kData + "/" + name);
        MeshShape m = load_mesh(kData + "/" + name);
        EXPECT_EQ(c.vertices, m.vertices.size()) << name;
        EXPECT_EQ(c.triangles, m.triangles.size()) << name;
    }
    // A PLY header gives the faces: a lower bound on the triangles (here one quad, two).
    MeshFileCounts ply = count_mesh_file(kData + "/square_ascii.ply");
    EXPECT_EQ(ply.vertices, 4u);
    EXPECT_EQ(ply.triangles, 1u);
    EXPECT_EQ(load_mesh(kData + "/square_ascii.ply").triangles.size(), 2u);
    // Tabs, CRLF, comments (also after a face's corners), statements that start with v but are
    // not v, corner forms with slashes, negative indices, and no final newline.
    const std::string obj =
        "# v 9 9 9\r\nv 0 0 0\r\n\tv 1 0 0 # three\nv 1 1 0 1\nvt 0 0\nvn 0 0 1\nv 0 1 0\n"
        "f 1/1/1 2//1 3 4 # f 1 2 3\n  f\t-4 -3 -2\nvp 0.5 0.5\nf 2 3 4";
    MeshFileCounts c = count_obj(obj);
    MeshShape m = parse_obj(obj, "mixed.obj");
    EXPECT_EQ(c.vertices, 4u);
    EXPECT_EQ(c.vertices, m.vertices.size());
    EXPECT_EQ(c.triangles, 4u);
    EXPECT_EQ(c.triangles, m.triangles.size());
}

class HardeningMeshFiles : public testing::TempDirTest {};

TEST_F(HardeningMeshFiles, AMeshTooLargeIsRefusedBeforeItsFileIsRead) {
    // Each file holds 5,000 faces that the reader would reject only at the end (an index out
    // of range, a face of binary zeros): a refusal that names the limit proves the limits saw
    // the counts before the reader ran. 5,000 triangles need about 1.5 MiB against 1 MiB.
    std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    for (int i = 0; i < 5000; ++i) obj += "f 1 2 3\n";
    obj += "f 1 2 99\n";
    write("big.obj", obj);
    std::string ply =
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
        "property float y\nproperty float z\nelement face 5000\n"
        "property list uchar int vertex_indices\nend_header\n";
    ply += std::string(3 * 12 + 5000 * 13, '\0');
    write("big.ply", ply);
    for (const char* file : {"big.obj", "big.ply"}) {
        std::string text = scene_text(
            std::string(R"({"name": "big", "type": "mesh", "material": "white", "file": ")") +
            file + R"("})");
        std::string path = write("scene.json", text);
        RenderSettings s;
        s.method = Method::Path;
        s.memory_limit_mb = 1;
        try {
            load_scene(path, [&](const Scene& counted) { check_limits(counted, s); });
            ADD_FAILURE() << file << ": expected a LimitError";
        } catch (const LimitError& e) {
            EXPECT_CONTAINS(e.what(), std::string("the largest: 'big' (") + file);
            EXPECT_CONTAINS(e.what(), "counted in the file before reading it");
            EXPECT_CONTAINS(e.what(), "over the memory limit of 1.0 MiB (--memory-limit");
        }
        // Within the limit, the file is read, and the reader finds what is wrong with it.
        s.memory_limit_mb = 8192;
        try {
            load_scene(path, [&](const Scene& counted) { check_limits(counted, s); });
            ADD_FAILURE() << file << ": expected a SceneError";
        } catch (const SceneError& e) {
            EXPECT_CONTAINS(e.what(), "cannot load mesh");
        }
    }
    // A mesh that fits is counted, then read, and renders as before.
    std::string path =
        write("square.json", scene_text(R"({"type": "mesh", "material": "white", "file": ")" +
                                        kData + R"(/square.obj"})"));
    int calls = 0;
    Scene scene = load_scene(path, [&](const Scene& counted) {
        ++calls;
        const auto& mesh = std::get<MeshShape>(counted.shapes[1].geometry);
        EXPECT_TRUE(mesh.vertices.empty());
        EXPECT_EQ(mesh.counted_triangles, 3u);
    });
    EXPECT_EQ(calls, 1);
    const auto& mesh = std::get<MeshShape>(scene.shapes[1].geometry);
    EXPECT_EQ(mesh.triangles.size(), 2u);  // the zero-area face dropped
    EXPECT_EQ(mesh.counted_triangles, 0u);
}

// --- Stopping -----------------------------------------------------------------------------------

struct StopGuard {
    ~StopGuard() { clear_stop(); }
};

TEST(HardeningStop, AStopRequestEndsThePassesAfterTheCurrentOne) {
    StopGuard guard;
    PassSettings p;
    p.width = 40;
    p.height = 40;
    p.spp = 1000;
    int calls = 0;
    PassResult r = render_passes(p,
                                 [&](int, int, int pass, Rng&, SampleCounts&) {
                                     if (pass == 2) request_stop();
                                     ++calls;
                                     return Vec3(double(pass));
                                 },
                                 {});
    EXPECT_TRUE(r.interrupted);
    EXPECT_EQ(r.passes, 3);
    // Every pixel has whole passes: its value is the mean of 0, 1 (and 2 where reached).
    for (const Vec3& v : r.image.pixels) EXPECT_TRUE(v.x == 0.5 || v.x == 1.0) << v.x;
    EXPECT_LT(calls, 3 * 40 * 40 + 1);
}

TEST(HardeningStop, AnInterruptedTwoPassStillReturnsAnImageMarkedIncomplete) {
    StopGuard guard;
    Scene scene = parsed(scene_text(""));
    RenderSettings s = scene.render;
    s.light_rays = 4096;
    request_stop();
    RenderResult r = render(scene, s);
    EXPECT_FALSE(r.stats.complete);
    EXPECT_EQ(r.stats.samples_per_pixel, 1);
    ASSERT_FALSE(r.stats.warnings.empty());
    EXPECT_CONTAINS(r.stats.warnings[0], "interrupted in the light pass: 0 of 45 rows");
    EXPECT_EQ(r.image.width, 16);
}

TEST(HardeningStop, TheTimeLimitCoversTheLightPass) {
    Scene scene = parsed(scene_text(""));
    RenderSettings s = scene.render;
    s.light_rays = 4096;
    s.spp = 64;
    s.time_limit = 1e-9;  // gone before the light pass starts
    RenderResult r = render(scene, s);
    EXPECT_FALSE(r.stats.complete);
    EXPECT_EQ(r.stats.samples_per_pixel, 1);  // the eye pass still makes its one pass
    ASSERT_FALSE(r.stats.warnings.empty());
    // Under a time limit the first round has 2^10 pencils: 23 rows (45 at the 4096 asked for).
    EXPECT_CONTAINS(r.stats.warnings[0], "time limit reached in the light pass: 0 of 23 rows");
    s.time_limit = 0;
    RenderResult full = render(scene, s);
    EXPECT_TRUE(full.stats.complete);
    EXPECT_TRUE(full.stats.warnings.empty());
}

TEST(HardeningStop, ATimeLimitBeyondTheClockIsNoLimit) {
    // The deadline's nanoseconds overflowed from about 9.2e9 s: a limit of 1e10 s expired at
    // once and left the light pass unsampled.
    for (double seconds : {1e10, 1e19, 1e300}) {
        Deadline d = Deadline::after(seconds);
        EXPECT_FALSE(d.timed()) << seconds;
        EXPECT_FALSE(d.expired()) << seconds;
    }
    EXPECT_TRUE(Deadline::after(1e6).timed());
    EXPECT_FALSE(Deadline::after(1e6).expired());
    Scene scene = parsed(scene_text(""));
    RenderSettings s = scene.render;
    s.light_rays = 4096;
    s.time_limit = 1e12;
    RenderResult r = render(scene, s);
    EXPECT_TRUE(r.stats.complete);
    EXPECT_TRUE(r.stats.warnings.empty());
}

// Between two perfect mirrors, with the camera looking straight at one: an eye ray bounces
// until max_depth. At the cap (1024) both methods finish; beyond it the scene is refused (at
// 10^9 the two-pass eye pass overflowed its stack).
TEST(HardeningLimits, RecursionDepthsAreBounded) {
    const std::string mirrors = R"({
  "camera": {"position": [0, 1, 0], "look_at": [0, 1, -1], "up": [0, 1, 0], "fov": 1,
             "width": 4, "height": 4},
  "materials": [{"name": "m", "type": "mirror", "reflectance": [1, 1, 1]}],
  "luminaires": [{"type": "sphere", "center": [0, 5, 0], "radius": 0.1, "power": [100, 100, 100]}],
  "shapes": [
    {"type": "quad", "material": "m", "corners": [[-1000, -1000, -1], [1000, -1000, -1], [1000, 1000, -1], [-1000, 1000, -1]]},
    {"type": "quad", "material": "m", "corners": [[-1000, -1000, 1], [-1000, 1000, 1], [1000, 1000, 1], [1000, -1000, 1]]}
  ],
  "render": {"max_depth": DEPTH, "light_rays": 1024, "spp": 1}
})";
    auto with_depth = [&](const std::string& depth) {
        std::string text = mirrors;
        return text.replace(text.find("DEPTH"), 5, depth);
    };
    Scene scene = parsed(with_depth("1024"));
    for (Method m : {Method::TwoPass, Method::Path}) {
        RenderSettings s = scene.render;
        s.method = m;
        RenderResult r = render(scene, s);
        EXPECT_TRUE(r.stats.complete);
    }
    try {
        parsed(with_depth("1000000000"));
        ADD_FAILURE() << "expected a SceneError";
    } catch (const SceneError& e) {
        EXPECT_CONTAINS(e.what(), "render.max_depth: expected an integer in [1, 1024]");
    }
}

// --- A luminaire shut in -----------------------------------------------------------------------

double image_sum(const RenderResult& r) {
    double sum = 0;
    for (const Vec3& v : r.image.pixels) sum += v.x + v.y + v.z;
    return sum;
}

// The scene rendered by method m, cheaply: 16,384 light rays, 4 samples per pixel.
RenderResult quick_render(const Scene& scene, Method m) {
    RenderSettings s = scene.render;
    s.method = m;
    s.light_rays = 16384;
    s.spp = 4;
    return render(scene, s);
}

TEST(HardeningEnclosure, AnEnclosedLuminaireLightsNothingInEitherMethod) {
    // Two-pass leaked a mean of 0.005 here (the path tracer gives 0) and was 40x slower.
    for (
        const char* shell :
        {R"({"name": "shell", "type": "sphere", "material": "white", "center": [0.3, 1.5, 0.2], "radius": 0.6})",
         R"({"name": "can", "type": "cylinder", "material": "white", "base": [0.3, 0.8, 0.2], "top": [0.3, 2.2, 0.2], "radius": 0.6, "caps": true})"}) {
        Scene scene = parsed(scene_text(shell, "[0.3, 1.5, 0.2]"));
        for (Method m : {Method::TwoPass, Method::Path}) {
            RenderResult r = quick_render(scene, m);
            EXPECT_EQ(image_sum(r), 0.0) << shell;
            ASSERT_EQ(r.stats.warnings.size(), 1u);
            EXPECT_CONTAINS(r.stats.warnings[0], "luminaires[0] is enclosed by '");
            EXPECT_CONTAINS(r.stats.warnings[0], std::string(shell).substr(10, 3));
        }
    }
    // Poking out of the shell, or with the camera inside it, it is not enclosed.
    Scene poking = parsed(scene_text(
        R"({"name": "shell", "type": "sphere", "material": "white", "center": [0.3, 1.5, 0.2], "radius": 0.6})",
        "[0.3, 2.05, 0.2]"));
    TraceableScene t(poking);
    EXPECT_TRUE(enclosed_luminaires(t, poking.camera).empty());
    Scene inside = parsed(scene_text(
        R"({"name": "shell", "type": "sphere", "material": "white", "center": [0.3, 1.5, 0.2], "radius": 0.6})",
        "[0.3, 1.5, 0.2]"));
    inside.camera.position = Vec3(0.3, 1.2, 0.2);
    TraceableScene ti(inside);
    EXPECT_TRUE(enclosed_luminaires(ti, inside.camera).empty());
    inside.camera.position = Vec3(0.3, 3, 3);
    EXPECT_EQ(enclosed_luminaires(ti, inside.camera).size(), 1u);
}

// Six quads as a box (or a room): centre c, half size h. The wall at +x is of `material`;
// `gap` lowers the top edge of the wall at -x, leaving a slit that wide under the top wall.
std::string quad_box(Vec3 c, double h, const std::string& prefix, double gap = 0,
                     const std::string& material = "white") {
    Vec3 lo = c - Vec3(h), hi = c + Vec3(h);
    const int faces[6][4][3] = {
        {{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1}}, {{0, 1, 0}, {0, 1, 1}, {1, 1, 1}, {1, 1, 0}},
        {{0, 0, 0}, {0, 0, 1}, {0, 1, 1}, {0, 1, 0}}, {{1, 0, 0}, {1, 1, 0}, {1, 1, 1}, {1, 0, 1}},
        {{0, 0, 0}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}}, {{0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}}};
    std::string out;
    for (int f = 0; f < 6; ++f) {
        std::string corners;
        for (int k = 0; k < 4; ++k) {
            const int* v = faces[f][k];
            double y = v[1] ? hi.y - (f == 2 ? gap : 0) : lo.y;
            char buf[96];
            std::snprintf(buf, sizeof buf, "%s[%.9g, %.9g, %.9g]", k ? ", " : "",
                          v[0] ? hi.x : lo.x, y, v[2] ? hi.z : lo.z);
            corners += buf;
        }
        out += std::string(f ? ",\n    " : "") + R"({"name": ")" + prefix + std::to_string(f) +
               R"(", "type": "quad", "material": ")" + (f == 3 ? material : "white") +
               R"(", "corners": [)" + corners + "]}";
    }
    return out;
}

TEST(HardeningEnclosure, ABoxOfSixQuadsShutsItsLuminaireInForBothMethods) {
    // The two-pass leaked a mean of 0.017 here (48 x 36 pixels, 65,536 light rays; the path
    // tracer gives 0): every shadow line stops in a wall close to the luminaire, whose wide
    // confusion discs do not cancel the analytic term on the floor outside.
    Scene scene = parsed(scene_text(quad_box({0.3, 1.5, 0.2}, 0.6, "wall"), "[0.3, 1.5, 0.2]"));
    for (Method m : {Method::TwoPass, Method::Path}) {
        RenderResult r = quick_render(scene, m);
        EXPECT_EQ(image_sum(r), 0.0);
        ASSERT_EQ(r.stats.warnings.size(), 1u);
        EXPECT_CONTAINS(r.stats.warnings[0],
                        "luminaires[0] is enclosed by opaque surfaces all round it, with the "
                        "camera outside ('wall0', 'wall1', 'wall2', 'wall3', 'wall4', 'wall5')");
    }
    // The same box with the camera inside it is a room: its luminaire lights it.
    Scene inside = scene;
    inside.camera.position = Vec3(0.5, 1.3, 0.6);
    TraceableScene ti(inside);
    EXPECT_TRUE(enclosed_luminaires(ti, inside.camera).empty());
}

TEST(HardeningEnclosure, ARoomOfQuadsWithTheCameraInsideIsNotShutIn) {
    // Walls, floor and ceiling of quads around the camera and the luminaire.
    Scene room = parsed(scene_text(quad_box({0, 2, 0}, 6, "room"), "[0, 3, 0]"));
    TraceableScene t(room);
    EXPECT_TRUE(enclosed_luminaires(t, room.camera).empty());
    RenderSettings s = room.render;
    s.light_rays = 4096;
    s.spp = 1;
    RenderResult r = render(room, s);
    EXPECT_TRUE(r.stats.warnings.empty());
    EXPECT_GT(image_sum(r), 0.0);
}

TEST(HardeningEnclosure, AnOpeningOrAGlassWallLetsTheLightOut) {
    // A slit of 1 mm under the top of a 1.2 m box: the flood fill finds it (the path tracer
    // sees light through it), as it finds a wall of glass.
    for (auto [gap, material] : {std::pair{0.001, "white"}, std::pair{0.0, "glass"}}) {
        std::string text =
            scene_text(quad_box({0.3, 1.5, 0.2}, 0.6, "wall", gap, material), "[0.3, 1.5, 0.2]");
        text.replace(text.find(R"("materials": [)"), 14,
                     R"("materials": [{"name": "glass", "type": "dielectric", "ior": 1.5}, )");
        Scene scene = parsed(text);
        TraceableScene t(scene);
        EXPECT_TRUE(enclosed_luminaires(t, scene.camera).empty()) << gap << " " << material;
    }
    // A luminaire that a wall cuts is not shut in either: part of it is outside.
    Scene cut = parsed(scene_text(quad_box({0.3, 1.5, 0.2}, 0.6, "wall"), "[0.3, 1.5, 0.75]"));
    TraceableScene tc(cut);
    EXPECT_TRUE(enclosed_luminaires(tc, cut.camera).empty());
}

// --- The command line ----------------------------------------------------------------------------

class HardeningCli : public testing::TempDirTest {
  protected:
    // Runs penumbra with `args`; if `signal_after` > 0, sends `signals` SIGINTs that many
    // seconds after the start. Returns the exit status (128 + signal if killed) and output.
    std::pair<int, std::string> run(std::vector<std::string> args, double signal_after = 0,
                                    int signals = 1, double gap = 0.1) {
        std::string log = (dir / "log.txt").string();
        pid_t pid = fork();
        if (pid == 0) {
            FILE* f = std::freopen(log.c_str(), "w", stderr);
            (void)f;
            std::vector<char*> argv{const_cast<char*>(PENUMBRA_BINARY)};
            for (auto& a : args) argv.push_back(a.data());
            argv.push_back(nullptr);
            execv(PENUMBRA_BINARY, argv.data());
            _exit(127);
        }
        if (signal_after > 0) {
            usleep(useconds_t(signal_after * 1e6));
            for (int i = 0; i < signals; ++i) {
                if (i > 0) usleep(useconds_t(gap * 1e6));
                kill(pid, SIGINT);
            }
        }
        int status = 0;
        waitpid(pid, &status, 0);
        std::ifstream in(log);
        std::string out((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        return {code, out};
    }
    bool any_partial() const {
        for (const auto& e : fs::directory_iterator(dir))
            if (e.path().string().find(".partial") != std::string::npos) return true;
        return false;
    }
};

TEST_F(HardeningCli, AnAbsurdCameraIsRefusedWithTheWidthNamed) {
    std::string scene = write("huge.json", scene_text("", "[0, 3, 0]", 1000000000, 1000000000));
    std::string out = (dir / "o.exr").string();
    auto [code, text] = run({"render", scene, "-o", out});
    EXPECT_EQ(code, 1);
    EXPECT_CONTAINS(text, "penumbra: camera.width x camera.height = 1000000000 x 1000000000");
    EXPECT_EQ(text.find("bad_alloc"), std::string::npos) << text;
    EXPECT_FALSE(fs::exists(out));
}

TEST_F(HardeningCli, AMeshTooLargeIsRefusedBeforeItIsRead) {
    // 5,000 faces, the last of them bad: the refusal comes before the reader would find it.
    std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    for (int i = 0; i < 5000; ++i) obj += "f 1 2 3\n";
    write("big.obj", obj + "f 1 2 99\n");
    std::string scene =
        write("s.json", scene_text(R"({"type": "mesh", "material": "white", "file": "big.obj"})"));
    std::string out = (dir / "o.exr").string();
    auto [code, text] =
        run({"render", scene, "-o", out, "--method", "path", "--memory-limit", "1"});
    EXPECT_EQ(code, 1);
    EXPECT_CONTAINS(text,
                    "penumbra: the meshes' 5001 triangles (the largest: 'shapes[1]' "
                    "(big.obj), 5001 triangles, counted in the file before reading it)");
    EXPECT_CONTAINS(text, "(--memory-limit, render.memory_limit_mb)");
    EXPECT_FALSE(fs::exists(out));
}

TEST_F(HardeningCli, SigintWritesTheImageSoFarMarkedIncomplete) {
    std::string scene = write("s.json", scene_text("", "[0, 3, 0]", 64, 48));
    std::string out = (dir / "o.exr").string(), stats = (dir / "s.json.out").string();
    auto [code, text] = run({"render", scene, "-o", out, "--method", "path", "--spp", "100000000",
                             "--stats", stats, "--quiet"},
                            2);
    EXPECT_EQ(code, 128 + SIGINT) << text;
    EXPECT_CONTAINS(text, "penumbra: interrupted: finishing the current pass unit");
    EXPECT_CONTAINS(text, "the image is INCOMPLETE");
    EXPECT_TRUE(fs::exists(out));
    std::ifstream in(stats);
    std::string json((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_CONTAINS(json, "\"complete\": false");
    EXPECT_FALSE(any_partial());
}

TEST_F(HardeningCli, ASecondSignalAbortsAtOnceLeavingNothing) {
    // Large enough that the first pass (which a first signal lets finish) takes far longer
    // than the 0.01 s between the signals, however fast the machine: floor and ceiling make
    // the paths long. (At 0.1 s apart and 1200 x 1200 the pass sometimes won the race.)
    std::string scene = write("s.json", scene_text(R"({"type": "quad", "material": "white",
            "corners": [[-4, 4, -3], [4, 4, -3], [4, 4, 3], [-4, 4, 3]]})",
                                                   "[0, 3, 0]", 2400, 2400));
    std::string out = (dir / "o.exr").string();
    auto [code, text] = run({"render", scene, "-o", out, "--method", "path", "--spp", "100000000",
                             "--max-depth", "64", "--quiet"},
                            0.5, 2, 0.01);
    EXPECT_EQ(code, 128 + SIGINT) << text;
    EXPECT_CONTAINS(text, "penumbra: aborted");
    EXPECT_FALSE(fs::exists(out));
    EXPECT_FALSE(any_partial());
}

}  // namespace
}  // namespace penumbra
