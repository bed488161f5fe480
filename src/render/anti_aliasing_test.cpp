// Adaptive anti-aliasing of the eye pass: which pixels it refines, and what that buys at the
// outlines against a high-sample render of the same eye pass.
#include "render/anti_aliasing.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "core/image_metrics.h"
#include "render/render.h"
#include "tests/test_scenes.h"

namespace penumbra {
namespace {

// Pixel indices of a 3 x 3 image flagged at contrast 0.05, after `fill` gave its samples.
template <typename Fill>
std::vector<uint32_t> flagged(Fill fill) {
    PixelAgreement a(3, 3);
    for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 3; ++x) fill(a, x, y);
    return a.disagreeing(0.05);
}

TEST(AntiAliasing, PixelsAreFlaggedByTheirOwnSamplesAndByTheirNeighboursFirstSamples) {
    // All alike: nothing to refine.
    EXPECT_TRUE(flagged([](PixelAgreement& a, int x, int y) {
                    for (int k = 0; k < 4; ++k) a.add(x, y, Vec3(1.0), 7);
                }).empty());
    // The centre's last sample hits something else: the centre alone (its neighbours' first
    // samples agree with its own first).
    EXPECT_EQ(flagged([](PixelAgreement& a, int x, int y) {
                  for (int k = 0; k < 4; ++k)
                      a.add(x, y, Vec3(1.0), x == 1 && y == 1 && k == 3 ? 8 : 7);
              }),
              std::vector<uint32_t>{4});
    // The centre's samples all hit something else: an outline may pass between its samples
    // and its neighbours', so it and its 4-neighbours, not the corners.
    EXPECT_EQ(flagged([](PixelAgreement& a, int x, int y) {
                  for (int k = 0; k < 4; ++k) a.add(x, y, Vec3(1.0), x == 1 && y == 1 ? 8 : 7);
              }),
              (std::vector<uint32_t>{1, 3, 4, 5, 7}));
    // Radiance contrast (max - min) / (max + min) in one channel: 0.2 / 2.2 is over 0.05,
    // 0.05 / 2.05 is not.
    for (double step : {0.2, 0.05}) {
        auto f = flagged([&](PixelAgreement& a, int x, int y) {
            for (int k = 0; k < 4; ++k)
                a.add(x, y, x == 2 && y == 0 && k == 1 ? Vec3(1.0, 1.0 + step, 1.0) : Vec3(1.0), 7);
        });
        EXPECT_EQ(f, step > 0.1 ? std::vector<uint32_t>{2} : std::vector<uint32_t>{}) << step;
    }
}

// A floor with a ball on it and a luminaire in view, seen at a slant so that the frame holds
// the ball's outline, the luminaire's disc, the floor's far edge against black and the ball's
// shadow.
Scene outlines_scene() {
    Scene s;
    s.camera.position = {0, 1.2, 4};
    s.camera.look_at = {0, 0.6, 0};
    s.camera.up = {0, 1, 0};
    s.camera.fov_degrees = 50;
    s.camera.width = 48;
    s.camera.height = 32;
    s.materials.push_back(testing::diffuse("floor", 0.5));
    s.materials.push_back(testing::diffuse("ball", 0.8));
    s.shapes.push_back(Shape{testing::floor_quad(3), 0, "floor"});
    s.shapes.push_back(Shape{SphereShape{{0, 0.5, 0}, 0.5}, 1, "ball"});
    s.luminaires.push_back(SphereLuminaire{{-1.0, 1.6, -1.0}, 0.25, Rgb(300.0)});
    return s;
}

double figure(const RenderStats& s, const std::string& name) {
    for (const auto& [n, v] : s.figures)
        if (n == name) return v;
    ADD_FAILURE() << "no figure " << name;
    return -1;
}

TEST(AntiAliasing, OutlinesGetMoreSamplesAndComeCloserToAHighSampleEyePass) {
    Scene scene = outlines_scene();
    RenderSettings s;
    s.light_rays = 4096;  // the same maps in every render: only the eye pass differs
    s.bounces = 0;
    s.spp = 4;
    s.threads = 2;
    RenderSettings off = s;
    off.anti_aliasing = false;
    RenderSettings fine = off;
    fine.spp = 256;
    RenderResult on = render(scene, s), plain = render(scene, off), ref = render(scene, fine);
    const int w = scene.camera.width, h = scene.camera.height;

    // Few pixels are refined, and only those change: the flat ones keep their 4 samples.
    double refined = figure(on.stats, "aa_pixels_refined");
    EXPECT_GT(refined, 0.03 * w * h);
    EXPECT_LT(refined, 0.4 * w * h);
    EXPECT_EQ(figure(on.stats, "aa_samples_added"), refined * s.aa_spp);
    EXPECT_EQ(figure(plain.stats, "aa_pixels_refined"), 0);
    EXPECT_EQ(on.stats.rays.camera - plain.stats.rays.camera, uint64_t(refined) * s.aa_spp);
    long changed = 0;
    for (size_t i = 0; i < on.image.pixels.size(); ++i)
        changed += on.image.pixels[i] != plain.image.pixels[i];
    EXPECT_LE(changed, long(refined));
    EXPECT_GT(changed, long(0.9 * refined));

    // The error of the 4-sample image against the 256-sample one is at the outlines; there it
    // drops several-fold (about 9x for the luminaire's disc, 6x for the ball's top).
    ImageError before = compare_images(plain.image, ref.image);
    ImageError after = compare_images(on.image, ref.image);
    EXPECT_LT(after.rmse, 0.35 * before.rmse) << before.rmse << " -> " << after.rmse;
    for (PixelWindow window : {PixelWindow{13, 4, 21, 11},      // the luminaire
                               PixelWindow{18, 11, 30, 22}}) {  // the ball's top, on the floor
        ImageError b = compare_images(plain.image, ref.image, window);
        ImageError a = compare_images(on.image, ref.image, window);
        EXPECT_LT(a.rmse, 0.35 * b.rmse) << window.x0 << ": " << b.rmse << " -> " << a.rmse;
    }

    // The same image at any thread count.
    RenderSettings one = s;
    one.threads = 1;
    RenderResult single = render(scene, one);
    EXPECT_EQ(single.image.pixels, on.image.pixels);
}

}  // namespace
}  // namespace penumbra
