#include "maps/resolution.h"

#include <gtest/gtest.h>

#include "core/rng.h"
#include "tests/maps_test_util.h"

namespace penumbra {
namespace {

using namespace maps_test;

Surface square_at_origin() {
    // 2 x 2 square in the z = 0 plane, x in [-1, 1], y in [0, 2], facing the default camera.
    Surface s;
    s.kind = SurfaceKind::Polygon;
    s.name = "square";
    s.polygon = {Vec3(-1, 0, 0), Vec3(1, 0, 0), Vec3(1, 2, 0), Vec3(-1, 2, 0)};
    s.frame = Frame(Vec3(0, 0, 1));
    return s;
}

// Default camera: at (0, 1, 5), 40 degree vertical field of view, 512 rows. Pixel angle
// 0.6981 / 512 = 1.3635e-3 rad; at the nearest point (distance 5) half a pixel spans
// 3.409e-3, so the 2-unit square needs 2 / 3.409e-3 = 586.7 texels: n = 10.
TEST(Resolution, ViewDependentRuleForAKnownCamera) {
    Camera cam;
    Surface s = square_at_origin();
    EXPECT_NEAR(pixel_angle(cam), 40 * kPi / 180 / 512, 1e-15);
    EXPECT_NEAR(nearest_distance(s, cam.position), 5, 1e-12);
    EXPECT_NEAR(map_extent(s), 2, 1e-12);
    EXPECT_EQ(unclamped_view_log2(s, cam), 10);
    MapSettings settings;
    MapResolution r = choose_resolution(s, cam, settings);
    EXPECT_EQ(r.log2, 10);
    EXPECT_EQ(r.resolution, 1024);
    // Four times as far: 146.7 texels, n = 8.
    cam.position = Vec3(0, 1, 20);
    EXPECT_EQ(choose_resolution(s, cam, settings).log2, 8);
    // Twice the image height: twice the texels.
    cam.height = 1024;
    EXPECT_EQ(choose_resolution(s, cam, settings).log2, 9);
    // Clamps.
    cam.position = Vec3(0, 1, 1e4);
    EXPECT_EQ(choose_resolution(s, cam, settings).log2, settings.min_log2);
    cam.position = Vec3(0, 1, 1e-4);
    EXPECT_EQ(choose_resolution(s, cam, settings).log2, settings.max_log2);
    cam.position = Vec3(0, 1, 0);  // on the surface
    EXPECT_EQ(choose_resolution(s, cam, settings).log2, settings.max_log2);
    // The camera off to the side: nearest point is the square's edge, not the plane.
    cam.position = Vec3(4, 1, 4);
    EXPECT_NEAR(nearest_distance(s, cam.position), 5, 1e-12);
}

TEST(Resolution, DensityModeCountsTexelsPerUnitLength) {
    Surface s = square_at_origin();
    MapSettings settings;
    settings.map_density = 100;
    MapResolution r = choose_resolution(s, Camera{}, settings);
    EXPECT_EQ(r.resolution, 200);
    EXPECT_EQ(r.log2, -1);
    Surface sphere = make_sphere();
    EXPECT_EQ(choose_resolution(sphere, Camera{}, settings).resolution, 140);
}

// nearest_distance against brute force over points on each surface.
TEST(Resolution, NearestDistanceMatchesBruteForce) {
    Rng rng(9);
    for (const Surface& s : all_surfaces()) {
        auto pts = area_samples(s, 200);
        for (int k = 0; k < 20; ++k) {
            Vec3 q(4 * rng.uniform() - 2, 4 * rng.uniform() - 1, 4 * rng.uniform() - 1);
            double brute = INFINITY;
            for (const AreaSample& a : pts) brute = std::min(brute, length(a.p - q));
            double d = nearest_distance(s, q);
            EXPECT_LE(d, brute + 1e-9) << s.name;
            EXPECT_GT(d, brute - 0.05) << s.name;
        }
    }
}

}  // namespace
}  // namespace penumbra
