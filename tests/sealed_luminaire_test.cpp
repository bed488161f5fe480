// Luminaires sealed in mirrors or glass (render/enclosure.h, sealed_luminaires; Emitter::sealed):
// which count as sealed, and what the two passes make of one. A luminaire inside an
// index-matched glass ball (ior 1: no refraction, no reflection) lights the floor as if the ball
// were not there, so the floor must match the closed form of the bare luminaire, all of it
// carried through the ball as caustics.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/rng.h"
#include "optics/bsdf.h"
#include "optics/luminaire.h"
#include "render/enclosure.h"
#include "render/render.h"
#include "tests/test_scenes.h"
#include "tests/twopass_fixture.h"

namespace penumbra {
namespace {

using testing::TwoPass;

constexpr Vec3 kLight{0, 1, 0};
// Small against the ball (sin beta 0.057 at its surface), where the caustics' first-order
// confusion disc is exact enough to judge the sealing by. (At 0.1, sin beta 0.29, sealed, the
// floor read L1 0.029 against the closed form: 2-4% high out to r = 1.3, and 20% low at r = 2,
// where the discs reach past this floor's edge at 3. On a floor of half-size 6 it read 1-5%
// high out to r = 2, L1 0.036, and the floor's map held 4.01 W of the 4.25 W it catches. The
// first-order disc through glass under a wide luminaire; see issue 12.)
constexpr double kLightRadius = 0.02;

Material glass(double ior) {
    Material m;
    m.name = "glass";
    m.type = MaterialType::Dielectric;
    m.ior = ior;
    return m;
}

// A floor under the luminaire, and a ball of `material` (appended) about `centre`.
Scene ball_around_light(const Material& material, Vec3 centre, double radius,
                        double light_radius = kLightRadius) {
    Scene s = testing::lit_floor(0.5, kLight, light_radius, Rgb(10.0));
    s.materials.push_back(material);
    s.shapes.push_back(Shape{SphereShape{centre, radius}, 1, "ball"});
    return s;
}

std::vector<int> sealed(const Scene& s) { return sealed_luminaires(TraceableScene(s)); }

TEST(SealedLuminaire, OnlyAClosedMirrorOrGlassShapeWithNothingElseInsideSeals) {
    EXPECT_EQ(sealed(ball_around_light(glass(1.5), kLight, 0.35)), std::vector<int>{0});
    EXPECT_EQ(sealed(ball_around_light(testing::mirror("m"), kLight, 0.35)), std::vector<int>{0});
    // Off centre, still holding the whole luminaire.
    EXPECT_EQ(sealed(ball_around_light(glass(1.5), kLight + Vec3(0.2, 0, 0), 0.35)),
              std::vector<int>{0});
    // Opaque: left to enclosed_luminaires.
    EXPECT_TRUE(sealed(ball_around_light(testing::diffuse("d", 0.5), kLight, 0.35)).empty());
    // The luminaire pokes out of the ball, or lies beside it.
    EXPECT_TRUE(sealed(ball_around_light(glass(1.5), kLight + Vec3(0.34, 0, 0), 0.35)).empty());
    EXPECT_TRUE(sealed(ball_around_light(glass(1.5), kLight, 0.35, 0.4)).empty());
    EXPECT_TRUE(sealed(ball_around_light(glass(1.5), kLight + Vec3(1, 0, 0), 0.35)).empty());
    // Something else inside the ball (a small diffuse ball under the luminaire), or reaching
    // into its box (a floor it rests on).
    Scene inside = ball_around_light(glass(1.5), kLight, 0.35);
    inside.shapes.push_back(Shape{SphereShape{kLight - Vec3(0, 0.2, 0), 0.05}, 0, "pebble"});
    EXPECT_TRUE(sealed(inside).empty());
    EXPECT_TRUE(sealed(ball_around_light(glass(1.5), kLight, 1.0)).empty());
}

struct FloorError {
    double l1 = 0;  // mean |E - exact| over mean exact, on a grid of points within r = 2
    double peak = 0;
};

FloorError floor_error(const TwoPass& tp) {
    const SphereLuminaire bare{kLight, kLightRadius, Rgb(10.0)};
    double sum = 0, ref = 0, peak = 0;
    constexpr int kSteps = 41;
    for (int i = 0; i < kSteps; ++i)
        for (int j = 0; j < kSteps; ++j) {
            double x = -2 + 4.0 * i / (kSteps - 1), z = -2 + 4.0 * j / (kSteps - 1);
            if (x * x + z * z > 4) continue;
            double e = tp.floor_irradiance(x, z);
            double exact = unoccluded_irradiance(bare, Vec3(x, 0, z), Vec3(0, 1, 0)).x;
            sum += std::abs(e - exact);
            ref += exact;
            peak = std::max(peak, std::abs(e - exact) / exact);
        }
    return {sum / ref, peak};
}

TEST(SealedLuminaire, AnIndexMatchedBallRoundTheLuminaireLeavesTheFloorAsTheBareLuminaireLightsIt) {
    RenderSettings options;
    options.light_rays = 1 << 18;
    options.bounces = 0;
    MapSettings ms;
    ms.map_density = 40;
    const Scene scene = ball_around_light(glass(1.0), kLight, 0.35);
    TwoPass tp(scene, options, ms);
    ASSERT_TRUE(tp.scene->luminaires()[0].sealed);
    EXPECT_EQ(tp.light.counts.shadow_splats, 0u);
    FloorError e = floor_error(tp);
    std::printf("sealed: floor L1 %.4f, worst point %.4f\n", e.l1, e.peak);
    // Measured 0.0014 and 0.0112.
    EXPECT_LT(e.l1, 0.003);
    EXPECT_LT(e.peak, 0.02);

    // Not sealed, the analytic term and its shadow lines' O / U come back, and the caustic
    // through the ball adds to what they fail to cancel.
    TwoPass open(scene, options, ms, {}, /*mark_sealed=*/false);
    ASSERT_FALSE(open.scene->luminaires()[0].sealed);
    FloorError o = floor_error(open);
    std::printf("unsealed: floor L1 %.4f, worst point %.4f\n", o.l1, o.peak);
    // Measured 0.0035 and 0.0341.
    EXPECT_GT(o.l1, 2 * e.l1);
    EXPECT_GT(o.peak, 0.025);
    EXPECT_GT(open.light.counts.shadow_splats, 0u);
}

// Seen from outside through its glass, a sealed luminaire's radiance is 1 / n^2 of its own
// (L / n^2 is invariant along a ray; bsdf.h, refraction_radiance_scale), times the
// transmittance. A ray towards the ball's centre meets its surface at normal incidence:
// T = 1 - ((n - 1) / (n + 1))^2 = 0.96 for n = 1.5, so the luminaire reads 0.96 / 2.25 = 0.4267
// of its radiance, in the eye pass exactly and in the path tracer and bdpt within their noise.
// (Without the factor the eye pass and the path tracer read 0.96 of it.) The reflected branch
// leaves the scene.
TEST(SealedLuminaire, SeenThroughItsGlassItIsDimmerByTheIndexSquared) {
    Scene s = ball_around_light(glass(1.5), kLight, 0.35, 0.1);
    s.camera.position = Vec3(3, 1, 0);
    s.camera.look_at = kLight;
    s.camera.up = Vec3(0, 1, 0);
    s.camera.fov_degrees = 0.5;  // the pixels see the luminaire's middle only
    s.camera.width = s.camera.height = 4;
    const double t = 1 - 0.04;
    const Emitter bare = make_emitter(s.luminaires[0]);
    const double expected = t / 2.25 * emitted_radiance(bare, Vec3(1, 0, 0)).x;

    RenderSettings options;
    options.light_rays = 1 << 12;
    options.bounces = 0;
    TwoPass tp(s, options);
    RayCounts counts;
    EyeSample seen = tp.eye->sample(Ray{s.camera.position, Vec3(-1, 0, 0), INFINITY}, counts);
    EXPECT_NEAR(seen.radiance.x / expected, 1.0, 1e-6);

    for (Method method : {Method::Path, Method::Bdpt}) {
        RenderSettings r;
        r.method = method;
        r.spp = 1024;
        r.threads = 2;
        RenderResult out = render(s, r);
        double mean = 0;
        for (const Vec3& p : out.image.pixels) mean += p.x;
        mean /= double(out.image.pixels.size());
        std::printf("%s: %.4f of the expected radiance\n", method == Method::Path ? "path" : "bdpt",
                    mean / expected);
        // 16 pixels x 1024 samples, each 1 / 0.96 or 0: relative noise about 0.25%.
        EXPECT_NEAR(mean / expected, 1.0, 0.015);
    }
}

// Photons from the luminaire (uniform points, cosine directions), each branch of glass taken
// with its Fresnel probability: the power that reaches the diffuse surface `target`, an
// unbiased estimate with no pencils, discs or maps in it.
double light_traced_power(const TraceableScene& scene, const SphereLuminaire& light, int target,
                          int photons) {
    Rng rng(7, 1);
    long reached = 0;
    for (int i = 0; i < photons; ++i) {
        Vec3 n = sample_uniform_sphere({rng.uniform(), rng.uniform()});
        Vec3 d = sample_cosine_hemisphere(n, {rng.uniform(), rng.uniform()});
        Hit h = scene.intersect(Ray{light.center + n * (light.radius * (1 + 1e-9)), d, INFINITY});
        for (int k = 0; k < 64 && h.hit_surface(); ++k) {
            const Material& m = scene.material_of(h.surface);
            if (m.type == MaterialType::Diffuse) {
                reached += h.surface == target;
                break;
            }
            d = sample_specular(m, d, h.ng, rng.uniform()).direction;  // weight 1: lossless
            h = scene.intersect(scene.spawn_ray(h, d));
        }
    }
    return light.power.x * double(reached) / photons;
}

// A wide luminaire sealed in a capped glass cylinder (ior 1.45; sin beta 0.15-0.24 at the
// side wall, so many pencils meet it within the luminaire's half-angle of the critical angle).
// Its disc goes through in pieces, each with its own Fresnel weights, which there fall far
// below the centre's, while the whole beam withholds the centre's share for them. The floor
// must get all the light that reaches it. Measured: 0.9121 of the light-traced power before
// the pieces were scaled to what the whole beam withholds (scatter_pieces), 1.0031 after (1.0026
// with the refracted discs also held above the surface, hold_above_surface); with
// confusion off (a point luminaire, no pieces), 1.0005 against another draw of the photons.
TEST(SealedLuminaire, InAGlassCylinderItsPiecesLoseNoneOfTheLightThatReachesTheFloor) {
    const double radius = 0.06;
    Scene s = testing::lit_floor(0.5, kLight, radius, Rgb(10.0));
    s.shapes[0] = Shape{testing::floor_quad(6), 0, "floor"};
    s.materials.push_back(glass(1.45));
    s.shapes.push_back(
        Shape{CylinderShape{kLight - Vec3(0, 0.3, 0), kLight + Vec3(0, 0.3, 0), 0.25, true}, 1,
              "lantern"});
    RenderSettings options;
    options.light_rays = 1 << 16;
    options.bounces = 0;
    MapSettings ms;
    ms.map_density = 10;
    TwoPass tp(s, options, ms);
    ASSERT_TRUE(tp.scene->luminaires()[0].sealed);
    ASSERT_GT(tp.light.counts.caustic_pieces, 1000u);
    // 4e5 photons, each reaching the floor or not (p about 0.42): relative noise 0.2%.
    const double traced =
        light_traced_power(*tp.scene, std::get<SphereLuminaire>(s.luminaires[0]), 0, 400000);
    const double laid = tp.light.counts.caustic_power.x;
    std::printf("floor: laid %.4f W, light-traced %.4f W, ratio %.4f\n", laid, traced,
                laid / traced);
    EXPECT_NEAR(laid / traced, 1.0, 0.01);
}

}  // namespace
}  // namespace penumbra
