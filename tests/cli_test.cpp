// The command line as a user meets it: bad flags and bad scenes give a clear message and a
// non-zero exit, and leave no output file; a good scene renders.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "io/image_io.h"
#include "tests/temp_dir_test.h"

namespace {

namespace fs = std::filesystem;

struct Outcome {
    int status = -1;
    std::string output;  // stdout and stderr together
};

Outcome run(const std::string& args) {
    Outcome r;
    std::string cmd = std::string("'") + PENUMBRA_BINARY + "' " + args + " 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return r;
    char buf[4096];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
    r.status = pclose(p);
    return r;
}

class Cli : public penumbra::testing::TempDirTest {
  protected:
    std::string scene(const std::string& extra_render = "") {
        return write("scene.json", R"({
  "camera": {"position": [0, 3, 3], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov": 40,
             "width": 8, "height": 8},
  "materials": [{"name": "white", "type": "diffuse", "reflectance": [0.5, 0.5, 0.5]}],
  "luminaires": [{"type": "sphere", "center": [0, 2, 0], "radius": 0.1, "power": [100, 100, 100]}],
  "shapes": [{"type": "sphere", "material": "white", "center": [0, 0, 0], "radius": 0.5}],
  "render": {"light_rays": 4096, "spp": 1)" +
                                       extra_render + R"(}
})");
    }
};

TEST_F(Cli, RendersAGoodScene) {
    std::string out = (dir / "out.exr").string();
    Outcome r = run("render '" + scene() + "' -o '" + out + "' --quiet");
    EXPECT_EQ(r.status, 0) << r.output;
    EXPECT_TRUE(fs::exists(out));
}

TEST_F(Cli, BdptRendersAndCountsItsRaysByKind) {
    std::string out = (dir / "out.exr").string(), stats = (dir / "stats.json").string();
    Outcome r = run("render '" + scene() + "' -o '" + out + "' --method bdpt --spp 2 --stats '" +
                    stats + "' --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    std::ifstream f(stats);
    std::string json((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    EXPECT_NE(json.find("\"method\": \"bdpt\""), std::string::npos) << json;
    EXPECT_NE(json.find("\"samples_per_pixel\": 2"), std::string::npos) << json;
    // 8 x 8 pixels, 2 passes: one light subpath per sample, each at least one ray.
    auto count = [&](const std::string& key) {
        size_t at = json.find("\"" + key + "\": ");
        return at == std::string::npos ? -1L : std::stol(json.substr(at + key.size() + 4));
    };
    EXPECT_EQ(count("camera"), 128);
    EXPECT_GE(count("light"), 128);
    EXPECT_GT(count("shadow"), 0);
}

// An image against itself has an infinite PSNR, which JSON cannot hold: --json prints null
// there, and the rest as numbers (it printed "psnr": inf, which no JSON reader takes).
TEST_F(Cli, CompareJsonHoldsNoInfinities) {
    std::string out = (dir / "out.exr").string();
    ASSERT_EQ(run("render '" + scene() + "' -o '" + out + "' --quiet").status, 0);
    Outcome r = run("compare '" + out + "' '" + out + "' --json");
    ASSERT_EQ(r.status, 0) << r.output;
    nlohmann::json j = nlohmann::json::parse(r.output);
    EXPECT_TRUE(j["psnr"].is_null()) << r.output;
    EXPECT_EQ(j["rmse"].get<double>(), 0.0);
    EXPECT_EQ(j["pixels"].get<long>(), 64);
}

TEST_F(Cli, OutOfRangeFlagSaysWhatIsExpected) {
    std::string out = (dir / "out.exr").string();
    Outcome r = run("render '" + scene() + "' -o '" + out + "' --spp -1");
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.output.find("--spp: expected an integer >= 1, found '-1'"), std::string::npos)
        << r.output;
    r = run("render '" + scene() + "' -o '" + out + "' --refine-texels 0");
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.output.find("--refine-texels: expected a positive number, found '0'"),
              std::string::npos)
        << r.output;
    EXPECT_FALSE(fs::exists(out));
}

TEST_F(Cli, BadSceneNamesFileLineColumnAndKey) {
    std::string out = (dir / "out.exr").string();
    std::string path = scene(R"(, "refine_txels": 0.5)");
    Outcome r = run("render '" + path + "' -o '" + out + "'");
    EXPECT_NE(r.status, 0);
    // The render object is on line 7; the misspelled key follows "spp": 1.
    EXPECT_NE(r.output.find(path + ":7:"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("render.refine_txels: unknown key 'refine_txels'"), std::string::npos)
        << r.output;
    EXPECT_FALSE(fs::exists(out));
}

// --maps-out creates its folder and writes, per surface, what the eye pass reads and its
// parts; the ball's umbra must show on the floor's maps.
TEST_F(Cli, MapsOutShowsTheShadowOnTheFloor) {
    std::string path = write("shadow.json", R"({
  "camera": {"position": [0, 4, 3], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov": 50,
             "width": 24, "height": 24},
  "materials": [{"name": "white", "type": "diffuse", "reflectance": [0.5, 0.5, 0.5]}],
  "luminaires": [{"type": "sphere", "center": [0, 2, 0], "radius": 0.1, "power": [100, 100, 100]}],
  "shapes": [{"type": "quad", "material": "white", "name": "floor",
              "corners": [[-2, 0, -2], [-2, 0, 2], [2, 0, 2], [2, 0, -2]]},
             {"type": "sphere", "material": "white", "name": "ball", "center": [0, 0.6, 0],
              "radius": 0.3}],
  "render": {"light_rays": 16384, "spp": 1, "map_density": 8, "bounces": 1}
})");
    fs::path maps = dir / "maps" / "new";
    std::string out = (dir / "out.exr").string();
    Outcome r =
        run("render '" + path + "' -o '" + out + "' --quiet --maps-out '" + maps.string() + "'");
    ASSERT_EQ(r.status, 0) << r.output;
    for (const char* part : {"irradiance", "visible", "caustics", "interreflection"}) {
        EXPECT_TRUE(fs::exists(maps / (std::string("floor.") + part + ".exr"))) << part;
        EXPECT_TRUE(fs::exists(maps / (std::string("floor.") + part + ".png"))) << part;
    }
    penumbra::Image e = penumbra::read_exr((maps / "floor.irradiance.exr").string());
    penumbra::Image v = penumbra::read_exr((maps / "floor.visible.exr").string());
    ASSERT_EQ(e.width, 32);  // 4 m at 8 texels per metre
    // The map spans the floor: its centre lies in the ball's umbra, and texel (4, 4), centred
    // at x = z = -1.4375, is lit: 100 / (4 pi) 2 / d^3 with d^2 = 2 1.4375^2 + 4, 0.686 W/m^2,
    // plus a little light from the ball.
    auto at = [](const penumbra::Image& im, double fx, double fy) {
        return im.at(int(fx * im.width), int(fy * im.height)).x;
    };
    EXPECT_LT(at(v, 0.5, 0.5), 0.02);
    EXPECT_GT(at(v, 0.125, 0.125), 0.98);
    EXPECT_LT(at(e, 0.5, 0.5), 0.05 * at(e, 0.125, 0.125));
    EXPECT_NEAR(at(e, 0.125, 0.125), 0.686, 0.01);
}

}  // namespace
