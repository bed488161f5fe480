// A tessellated sphere against the analytic `sphere` shape in the same scene (issue 17's
// correctness on curved meshes): the two-pass method's irradiance on the floor under it,
// shadow and penumbra, and on the sphere itself, lit side, terminator and the underside lit
// by the floor.
#include <gtest/gtest.h>

#include <cstdio>

#include "optics/luminaire.h"
#include "tests/maps_test_util.h"
#include "tests/test_scenes.h"
#include "tests/twopass_fixture.h"

namespace penumbra {
namespace {

using testing::TwoPass;

const Vec3 kCentre(0, 1, 0);
constexpr double kRadius = 0.5;

Scene ball_over_floor(bool mesh, int rows) {
    Scene s = testing::lit_floor(0.5, {0.4, 3, 0.2}, 0.4, Rgb(400.0), 64);
    if (mesh) {
        MeshShape m;
        maps_test::uv_sphere(kCentre, kRadius, rows, &m.vertices, &m.triangles);
        m.source = "inline";
        s.shapes.push_back(Shape{std::move(m), 0, "ball"});
    } else {
        s.shapes.push_back(Shape{SphereShape{kCentre, kRadius}, 0, "ball"});
    }
    return s;
}

// Irradiance on the ball where a ray from outside along -d meets it.
double ball_irradiance(const TwoPass& tp, Vec3 d) {
    Ray r{kCentre + d * 0.6, -d, INFINITY};
    Hit h = tp.scene->intersect(r);
    return h.hit_surface() ? tp.eye->irradiance(h, r.direction).x : -1;
}

struct Profiles {
    std::vector<double> floor, ball;
};

Profiles measure(const TwoPass& tp) {
    Profiles p;
    for (int j = 0; j < 24; ++j)
        for (int i = 0; i < 24; ++i)
            p.floor.push_back(
                tp.floor_irradiance(-1.6 + 2.4 * (i + 0.5) / 24, -1.4 + 2.4 * (j + 0.5) / 24));
    // Directions over the whole ball but the top cap the floor rays cannot see past... all
    // of it: the ball is tested from every side (its underside sees only the floor's light).
    for (int j = 0; j < 16; ++j)
        for (int i = 0; i < 32; ++i) {
            double ct = 1 - 2 * (j + 0.5) / 16, st = std::sqrt(1 - ct * ct);
            double ph = 2 * kPi * (i + 0.5) / 32;
            p.ball.push_back(ball_irradiance(tp, {st * std::cos(ph), ct, st * std::sin(ph)}));
        }
    return p;
}

// L1 of a against b relative to b's total.
double rel_l1(const std::vector<double>& a, const std::vector<double>& b) {
    double err = 0, ref = 0;
    for (size_t k = 0; k < a.size(); ++k) {
        EXPECT_GE(a[k], 0);
        err += std::abs(a[k] - b[k]);
        ref += std::abs(b[k]);
    }
    return err / ref;
}

// A 159,200-triangle sphere (facets 0.9 degrees across) and the analytic sphere, both by the
// two-pass method with the same settings. Direct light (no bounce, so no sampling noise): the
// floor under them, the shadow and penumbra region, and the ball itself agree within 1% in
// L1. On the ball the mesh's facets (flat shading) make most of it: 1.6% with facets twice as
// wide. With a diffuse bounce, the ball's underside is lit by the floor through its maps
// (charts and seams): the difference is within 1% beyond the analytic sphere's own noise,
// measured as the same difference between two seeds.
TEST(DenseMesh, TessellatedSphereMatchesTheAnalyticSphere) {
    RenderSettings rs;
    rs.light_rays = 1 << 18;
    rs.threads = 2;
    rs.bounces = 0;
    {
        Profiles pm = measure(TwoPass(ball_over_floor(true, 200), rs));
        Profiles pa = measure(TwoPass(ball_over_floor(false, 0), rs));
        double floor_l1 = rel_l1(pm.floor, pa.floor), ball_l1 = rel_l1(pm.ball, pa.ball);
        std::printf("direct: floor L1 %.4f, ball L1 %.4f\n", floor_l1, ball_l1);
        RecordProperty("direct_floor_l1", std::to_string(floor_l1));
        RecordProperty("direct_ball_l1", std::to_string(ball_l1));
        EXPECT_LT(floor_l1, 0.01);
        EXPECT_LT(ball_l1, 0.01);
    }
    rs.bounces = 1;
    Profiles pm = measure(TwoPass(ball_over_floor(true, 200), rs));
    Profiles pa = measure(TwoPass(ball_over_floor(false, 0), rs));
    rs.seed = 7;
    Profiles p2 = measure(TwoPass(ball_over_floor(false, 0), rs));
    double floor_l1 = rel_l1(pm.floor, pa.floor), ball_l1 = rel_l1(pm.ball, pa.ball);
    double floor_noise = rel_l1(p2.floor, pa.floor), ball_noise = rel_l1(p2.ball, pa.ball);
    std::printf("one bounce: floor L1 %.4f (analytic seed to seed %.4f), ball L1 %.4f (%.4f)\n",
                floor_l1, floor_noise, ball_l1, ball_noise);
    RecordProperty("floor_l1", std::to_string(floor_l1));
    RecordProperty("ball_l1", std::to_string(ball_l1));
    RecordProperty("ball_noise", std::to_string(ball_noise));
    EXPECT_LT(floor_l1, 0.01 + floor_noise);
    EXPECT_LT(ball_l1, 0.01 + ball_noise);
}

// --maps-out on a curved mesh: a coarse sphere (24 rows: charts whose planes lie up to 0.03 off
// it), nothing between it and the luminaire, direct light only. Each texel of the `irradiance`
// image holds the eye pass's irradiance at the texel's point: the map's visible fraction (1
// here) times the analytic unoccluded irradiance. Taken on the mesh, the point is where the
// line along the chart's axis through the texel's centre meets the ball, found here by a ray,
// with that triangle's normal. Taken on the chart's plane (through a corner of the chart, not
// tangent to it), with the chart's axis as the normal, as before, it was off by 61% on average
// and by up to a factor of 6.
TEST(DenseMesh, MapImagesOfACurvedMeshAreTakenOnItsTriangles) {
    RenderSettings rs;
    rs.light_rays = 1 << 16;
    rs.threads = 2;
    rs.bounces = 0;
    Scene scene = ball_over_floor(true, 24);
    TwoPass tp(scene, rs);
    EyePass::PartImages parts = tp.eye->map_images();
    const MapImage* total = nullptr;
    for (const MapImage& mi : parts.total)
        if (mi.name == "ball") total = &mi;
    ASSERT_TRUE(total);
    const SurfaceMap& m = *tp.occluded().map(total->surface);
    ASSERT_TRUE(m.mesh);
    const auto& light = std::get<SphereLuminaire>(scene.luminaires[0]);
    double err = 0, worst = 0;
    int lit = 0;
    for (int c = 0; c < int(m.charts.size()); ++c) {
        const PlanarChart& ch = m.charts[size_t(c)];
        for (int j = 1; j + 1 < ch.rect.h; ++j)
            for (int i = 1; i + 1 < ch.rect.w; ++i) {
                Vec3 x = from_map(m, {c, i + 0.5, j + 0.5});
                Ray r{x + ch.n * 0.2, -ch.n, 0.4};
                Hit h = tp.scene->intersect(r);
                if (!h.hit_surface() || m.chart_of_prim(h.prim) != c) continue;  // off the chart
                Vec3 ng = normalize(h.ng);
                if (dot(ng, ch.n) < 0) ng = -ng;
                double want = unoccluded_irradiance(light, h.p, ng).x;
                if (want < 0.2 * light.power.x / (4 * kPi * 9)) continue;  // the terminator
                double got = total->irradiance.at(ch.rect.x0 + i, ch.rect.y0 + j).x;
                double d = std::abs(got / want - 1);
                err += d;
                worst = std::max(worst, d);
                ++lit;
            }
    }
    ASSERT_GT(lit, 100);
    std::printf("irradiance image on the lit side: mean error %.4f, largest %.4f, %d texels\n",
                err / lit, worst, lit);
    EXPECT_LT(err / lit, 0.002);
    EXPECT_LT(worst, 0.01);
}

}  // namespace
}  // namespace penumbra
