#include "reference/path_tracer.h"

#include <gtest/gtest.h>

#include "geometry/camera.h"
#include "optics/luminaire.h"
#include "render/render.h"
#include "tests/test_scenes.h"

namespace penumbra {
namespace {

// The closed form on an unoccluded plane: L = rho / pi * Phi cos(theta) / (4 pi d^2).
TEST(PathTracer, UnoccludedPlaneMatchesClosedForm) {
    // The luminaire is outside the view, so every pixel sees only the floor.
    Scene s = testing::lit_floor(0.5, {2.0, 1.5, -0.4}, 0.2, Rgb(80.0), 24);
    RenderSettings rs;
    rs.method = Method::Path;
    rs.spp = 64;
    rs.threads = 2;
    RenderResult r = render(s, rs);
    PinholeCamera cam(s.camera);
    TraceableScene ts(s);
    const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
    double worst = 0, mean_rel = 0;
    int n = 0;
    for (int y = 0; y < s.camera.height; ++y)
        for (int x = 0; x < s.camera.width; ++x) {
            Hit h = ts.intersect(cam.ray(x + 0.5, y + 0.5));
            if (!h.hit_surface()) continue;
            double expected = 0.5 / kPi * unoccluded_irradiance(l, h.p, h.ng).x;
            double rel = std::abs(r.image.at(x, y).x - expected) / expected;
            worst = std::max(worst, rel);
            mean_rel += rel;
            ++n;
        }
    ASSERT_GT(n, 400);
    EXPECT_LT(mean_rel / n, 0.01);
    EXPECT_LT(worst, 0.05);
    EXPECT_EQ(r.stats.rays.camera, uint64_t(24 * 24 * 64));
    EXPECT_GT(r.stats.rays.shadow, uint64_t(n) * 64 - 1);
}

// White furnace: a luminaire at the centre of a closed diffuse sphere of reflectance rho.
// Direct irradiance on the wall is Phi / (4 pi Rw^2); of the light the wall reflects, the
// fraction 1 - (r / Rw)^2 returns to the wall (the rest is absorbed by the luminaire), so
// L_wall = rho / pi * E_direct / (1 - rho (1 - (r / Rw)^2)) after all bounces.
TEST(PathTracer, WhiteFurnaceMatchesGeometricSeries) {
    const double rho = 0.8, Rw = 2, r = 0.25, phi = 50;
    Scene s;
    s.camera.position = Vec3(0, 0, 1.0);
    s.camera.look_at = Vec3(0, 0, 2);
    s.camera.up = Vec3(0, 1, 0);
    s.camera.fov_degrees = 30;
    s.camera.width = s.camera.height = 16;
    s.materials.push_back(testing::diffuse("wall", rho));
    s.luminaires.push_back(SphereLuminaire{{0, 0, 0}, r, Rgb(phi)});
    s.shapes.push_back(Shape{SphereShape{{0, 0, 0}, Rw}, 0, "wall"});
    RenderSettings rs;
    rs.method = Method::Path;
    rs.spp = 256;
    rs.max_depth = 200;
    RenderResult res = render(s, rs);
    double e_direct = phi / (4 * kPi * Rw * Rw);
    double expected = rho / kPi * e_direct / (1 - rho * (1 - (r / Rw) * (r / Rw)));
    double mean = 0;
    for (const Vec3& p : res.image.pixels) mean += p.x / double(res.image.pixels.size());
    EXPECT_NEAR(mean, expected, 0.01 * expected);
    // Single scattering only would give rho / pi * E_direct: clearly distinguishable.
    EXPECT_GT(mean, 1.5 * rho / kPi * e_direct);
}

TEST(PathTracer, ImagesIdenticalAcrossThreadCounts) {
    Scene s = testing::lit_floor(0.7, {0, 1, 0}, 0.3, Rgb(30.0), 40);
    s.materials.push_back(Material{"glass", MaterialType::Dielectric, Rgb(1.0), 1.5, Rgb(1.0)});
    s.shapes.push_back(Shape{SphereShape{{0.5, 0.4, 0.3}, 0.4}, 1, "ball"});
    RenderSettings rs;
    rs.method = Method::Path;
    rs.spp = 4;
    rs.threads = 1;
    Image one = render(s, rs).image;
    rs.threads = 2;
    Image two = render(s, rs).image;
    rs.threads = 7;
    Image seven = render(s, rs).image;
    ASSERT_EQ(one.pixels.size(), two.pixels.size());
    EXPECT_TRUE(one.pixels == two.pixels);
    EXPECT_TRUE(one.pixels == seven.pixels);
}

}  // namespace
}  // namespace penumbra
