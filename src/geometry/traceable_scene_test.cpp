#include "geometry/traceable_scene.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/rng.h"
#include "geometry/shapes.h"
#include "optics/bsdf.h"
#include "tests/test_scenes.h"

namespace penumbra {
namespace {

Vec2 uv_of(const TraceableScene& scene, const Hit& h) {
    return surface_uv(scene.surface(h.surface), h.p, h.prim);
}

Scene one_shape(ShapeGeometry g) {
    Scene s;
    s.materials.push_back(testing::diffuse("m", 0.5));
    s.shapes.push_back(Shape{std::move(g), 0, "shape"});
    return s;
}

Ray ray(Vec3 o, Vec3 d) { return {o, normalize(d), INFINITY}; }

TEST(Intersect, Sphere) {
    TraceableScene ts(one_shape(SphereShape{{1, 2, 3}, 0.5}));
    Hit h = ts.intersect(ray({1, 2, -5}, {0, 0, 1}));
    ASSERT_TRUE(h.hit_surface());
    EXPECT_NEAR(h.t, 7.5, 1e-12);
    EXPECT_NEAR(h.ng.z, -1, 1e-12);
    EXPECT_NEAR(uv_of(ts, h).y, -1, 1e-12);  // z = cos theta at the -z pole
    EXPECT_FALSE(ts.intersect(ray({1, 2.6, -5}, {0, 0, 1})).hit_anything());
    // From inside, the far wall.
    Hit in = ts.intersect(ray({1, 2, 3}, {1, 0, 0}));
    ASSERT_TRUE(in.hit_surface());
    EXPECT_NEAR(in.t, 0.5, 1e-12);
    EXPECT_NEAR(in.ng.x, 1, 1e-12);
}

TEST(Intersect, QuadAndTriangle) {
    TraceableScene ts(one_shape(testing::floor_quad(1, 0.25)));
    Hit h = ts.intersect(ray({0.3, 2, -0.4}, {0, -1, 0}));
    ASSERT_TRUE(h.hit_surface());
    EXPECT_NEAR(h.t, 1.75, 1e-12);  // refined in double precision
    EXPECT_NEAR(h.ng.y, 1, 1e-12);
    EXPECT_NEAR(h.p.x, 0.3, 1e-12);
    EXPECT_FALSE(ts.intersect(ray({1.2, 2, 0}, {0, -1, 0})).hit_anything());

    TraceableScene tri(one_shape(TriangleShape{{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)}}));
    Hit t = tri.intersect(ray({0.2, 0.2, 3}, {0, 0, -1}));
    ASSERT_TRUE(t.hit_surface());
    EXPECT_NEAR(t.t, 3, 1e-12);
    EXPECT_NEAR(t.ng.z, 1, 1e-12);
    EXPECT_NEAR(uv_of(tri, t).x, 0.2, 1e-12);
    EXPECT_NEAR(uv_of(tri, t).y, 0.2, 1e-12);
    EXPECT_FALSE(tri.intersect(ray({0.6, 0.6, 3}, {0, 0, -1})).hit_anything());
}

TEST(Intersect, Disc) {
    TraceableScene ts(one_shape(DiscShape{{0, 1, 0}, {0, 0, 1}, 2}));
    Hit h = ts.intersect(ray({1.5, 1, -4}, {0, 0, 1}));
    ASSERT_TRUE(h.hit_surface());
    EXPECT_NEAR(h.t, 4, 1e-12);
    EXPECT_NEAR(std::hypot(uv_of(ts, h).x, uv_of(ts, h).y), 1.5, 1e-12);
    EXPECT_FALSE(ts.intersect(ray({1.5, 2.5, -4}, {0, 0, 1})).hit_anything());
}

TEST(Intersect, CylinderBandAndCaps) {
    Scene open = one_shape(CylinderShape{{0, 0, 0}, {0, 2, 0}, 1, false});
    TraceableScene band(open);
    ASSERT_EQ(band.surfaces().size(), 1u);
    Hit h = band.intersect(ray({-5, 1, 0}, {1, 0, 0}));
    ASSERT_TRUE(h.hit_surface());
    EXPECT_NEAR(h.t, 4, 1e-12);
    EXPECT_NEAR(h.ng.x, -1, 1e-12);
    EXPECT_NEAR(uv_of(band, h).y, 1, 1e-12);
    // Looking down the open band's axis: no hit.
    EXPECT_FALSE(band.intersect(ray({0.5, 5, 0}, {0, -1, 0})).hit_anything());
    // From inside, the band's far side.
    Hit in = band.intersect(ray({0, 1, 0}, {0, 0, 1}));
    EXPECT_NEAR(in.t, 1, 1e-12);

    TraceableScene capped(one_shape(CylinderShape{{0, 0, 0}, {0, 2, 0}, 1, true}));
    ASSERT_EQ(capped.surfaces().size(), 3u);
    Hit top = capped.intersect(ray({0.5, 5, 0}, {0, -1, 0}));
    ASSERT_TRUE(top.hit_surface());
    EXPECT_EQ(top.surface, 2);
    EXPECT_NEAR(top.t, 3, 1e-12);
    EXPECT_NEAR(top.ng.y, 1, 1e-12);
    Hit bottom = capped.intersect(ray({0.5, -5, 0}, {0, 1, 0}));
    EXPECT_EQ(bottom.surface, 1);
    EXPECT_NEAR(bottom.ng.y, -1, 1e-12);
}

TEST(Intersect, Mesh) {
    MeshShape tetra;
    tetra.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    tetra.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    TraceableScene ts(one_shape(tetra));
    EXPECT_TRUE(ts.surfaces()[0].closed);
    Hit h = ts.intersect(ray({0.2, 0.2, -3}, {0, 0, 1}));
    ASSERT_TRUE(h.hit_surface());
    EXPECT_EQ(h.prim, 0);
    EXPECT_NEAR(h.t, 3, 1e-12);
    EXPECT_NEAR(h.ng.z, -1, 1e-12);  // outward
    Hit slanted = ts.intersect(ray({1, 1, 1}, {-1, -1, -1}));
    EXPECT_EQ(slanted.prim, 3);
    EXPECT_NEAR(slanted.t, std::sqrt(3.0) - 1 / std::sqrt(3.0), 1e-9);
}

// Rays Embree refuses (coordinates past 1.8e18, NaNs) are misses, not an assertion inside
// Embree: a light-pass beam whose footprint a grazing hit had blown up cast wall rays from
// 1e15 away at --bounces 12 in room-spheres, and the render aborted.
TEST(Intersect, RaysEmbreeRefusesAreMisses) {
    Scene s = one_shape(testing::floor_quad(1));
    TraceableScene ts(s);
    // Along the quad's own plane's normal from far away, and from nearby: the second hits.
    Ray far{{0, 1e19, 0}, {0, -1, 0}, INFINITY};
    Ray near{{0, 1, 0}, {0, -1, 0}, INFINITY};
    Ray nan{{0, std::nan(""), 0}, {0, -1, 0}, INFINITY};
    Ray huge_direction{{0, 1, 0}, {0, -1e19, 0}, INFINITY};
    EXPECT_FALSE(ts.intersect(far).hit_anything());
    EXPECT_FALSE(ts.occluded(far));
    EXPECT_FALSE(ts.intersect(nan).hit_anything());
    EXPECT_FALSE(ts.occluded(nan));
    EXPECT_FALSE(ts.intersect(huge_direction).hit_anything());
    EXPECT_TRUE(ts.intersect(near).hit_surface());
    EXPECT_TRUE(ts.occluded(near));
}

TEST(Intersect, LuminairesCanBeIgnored) {
    Scene s = one_shape(SphereShape{{0, 0, 5}, 1});
    s.luminaires.push_back(SphereLuminaire{{0, 0, 0}, 0.5, Rgb(1.0)});
    TraceableScene ts(s);
    Hit h = ts.intersect(ray({0, 0, 0}, {0, 0, 1}));
    EXPECT_TRUE(h.hit_luminaire());
    EXPECT_NEAR(h.t, 0.5, 1e-12);
    Hit past = ts.intersect(ray({0, 0, 0}, {0, 0, 1}), RayQuery{true});
    EXPECT_TRUE(past.hit_surface());
    EXPECT_NEAR(past.t, 4, 1e-12);
}

// Rays leaving a surface must not find that surface again at the start, at any scale.
class SelfIntersection : public ::testing::TestWithParam<double> {};

TEST_P(SelfIntersection, SpawnedRaysLeaveCleanly) {
    double k = GetParam();
    Scene s;
    s.materials.push_back(testing::diffuse("m", 0.5));
    Vec3 off(1000 * k, -300 * k, 20 * k);  // far from the origin: float rounding is large
    s.shapes.push_back(Shape{SphereShape{off + Vec3(0, k, 0), k}, 0, "ball"});
    QuadShape q = testing::floor_quad(10 * k);
    for (auto& c : q.corners) c += off;
    s.shapes.push_back(Shape{q, 0, "floor"});
    s.shapes.push_back(Shape{
        CylinderShape{off + Vec3(4 * k, 0, 0), off + Vec3(4 * k, 2 * k, 0), k, false}, 0, "band"});
    TraceableScene ts(s);
    Rng rng(7);
    int bad = 0, total = 0;
    for (int i = 0; i < 4000; ++i) {
        Vec3 target = off + Vec3((rng.uniform() * 12 - 6) * k, rng.uniform() * 2.5 * k,
                                 (rng.uniform() * 4 - 2) * k);
        Vec3 o = off + Vec3(0, 6 * k, 8 * k);
        Hit h = ts.intersect(ray(o, target - o));
        if (!h.hit_surface()) continue;
        Vec3 n = dot(h.ng, target - o) < 0 ? h.ng : -h.ng;
        // A grazing-to-steep spread of outgoing directions on the near side.
        Vec3 d = sample_cosine_hemisphere(n, rng.uniform2());
        Hit again = ts.intersect(ts.spawn_ray(h, d));
        ++total;
        // The planar floor can never be re-hit; the sphere only at its far side, which from
        // outside cannot happen; the band only across its interior (t >= chord > 0).
        if (again.hit_surface() && again.surface == h.surface && again.t < 1e-6 * k) ++bad;
    }
    EXPECT_GT(total, 2000);
    EXPECT_EQ(bad, 0);
}

INSTANTIATE_TEST_SUITE_P(Scales, SelfIntersection, ::testing::Values(1e-4, 1.0, 1e4));

}  // namespace
}  // namespace penumbra
