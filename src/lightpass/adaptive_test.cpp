// Adaptive sampling on illumination events (ALGORITHM.md 4): where it puts its samples, that
// it conserves power, and that it beats uniform sampling at the same number of rays.
#include <gtest/gtest.h>

#include "lightpass/pencil.h"
#include "optics/luminaire.h"
#include "tests/test_scenes.h"
#include "tests/twopass_fixture.h"

namespace penumbra {
namespace {

// A square occluder over the floor under a small luminaire: a sharp square shadow.
Scene square_shadow(double light_radius) {
    Scene s = testing::lit_floor(0.5, {0, 3, 0}, light_radius, Rgb(400.0), 64);
    s.shapes[0].geometry = testing::floor_quad(1.2);
    s.shapes.push_back(Shape{testing::floor_quad(0.5, 1.0), 0, "roof"});
    return s;
}

// Where a light-pass direction meets the floor (y = 0).
Vec3 floor_point(const SphereLuminaire& l, double u, double v) {
    Vec3 d = sphere_direction(u, v);
    return l.center + d * (-l.center.y / d.y);
}

// Exact direct irradiance at a floor point by quadrature over the luminaire's cone, with
// visibility from the scene itself.
double exact_irradiance(const TraceableScene& ts, const SphereLuminaire& l, Vec3 x) {
    auto cone = sphere_cone(l, x);
    Frame f(cone->axis);
    const int n = 64;
    double sum = 0;
    Hit at;
    at.p = x;
    at.ng = {0, 1, 0};
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            double omc = (i + 0.5) / n * cone->one_minus_cos;
            double ct = 1 - omc, st = std::sqrt(omc * (2 - omc)), phi = 2 * kPi * (j + 0.5) / n;
            Vec3 d = f.to_world({st * std::cos(phi), st * std::sin(phi), ct});
            if (d.y <= 0) continue;
            Ray r = ts.spawn_ray(at, d);
            r.tmax = cone->distance - l.radius;
            if (!ts.occluded(r, RayQuery{true})) sum += d.y;
        }
    return luminaire_radiance(l).x * sum * cone->solid_angle() / (n * n);
}

TEST(Adaptive, RefinementConcentratesSamplesAtTheShadowEdge) {
    Scene s = square_shadow(0.002);
    LightPassSettings lps;
    lps.light_rays = 1 << 16;
    lps.bounces = 0;
    lps.adaptive = true;
    lps.record_spots = true;
    // Texels of 2.5 mm: refinement stops once kernels are about a texel, which these allow
    // only after all three levels.
    MapSettings ms;
    ms.map_density = 400;
    testing::TwoPass tp(s, lps, ms);
    const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
    // The shadow's edge on the floor: the square |x|, |z| = 0.75 (projected from height 1).
    double near_area = 0, far_area = 0;
    int near = 0, far = 0;
    for (const SpotSample& sp : tp.light.spots[0]) {
        Vec3 p = floor_point(l, sp.u, sp.v);
        if (!(p.y == p.y) || std::abs(p.x) > 1.1 || std::abs(p.z) > 1.1) continue;
        double edge = std::abs(std::max(std::abs(p.x), std::abs(p.z)) - 0.75);
        if (edge < 0.01) ++near, near_area += double(sp.cu) * sp.cv;
        if (edge > 0.3) ++far, far_area += double(sp.cu) * sp.cv;
    }
    ASSERT_GT(near, 0);
    ASSERT_GT(far, 0);
    double ratio = (near / near_area) / (far / far_area);
    std::printf("samples per unit direction area: %.3g times denser at the edge\n", ratio);
    EXPECT_GT(tp.light.refined_cells, 0);
    EXPECT_GT(ratio, 32);  // three levels of refinement allow up to 64
}

// A closed room with the luminaire inside and a square tile below it: every direction meets
// a surface, so the accepted samples must tile the whole sphere of directions (every one
// carries its cell's share of the power, children a quarter of their parent's). In the ratio
// form the unoccluded map receives each line's power at every lit surface it crosses: once
// at the room's wall, and once more at the tile for the lines through it, so its total is
// Phi (1 + Omega / 4 pi) with Omega the tile's solid angle; refinement at the tile's edges
// must bring it closer.
TEST(Adaptive, PowerIsConservedThroughRefinement) {
    Scene s = testing::sphere_room(1.6);
    const double h = 1.3, a = 0.6, phi = 100;
    s.luminaires.push_back(SphereLuminaire{{0, 1, 0}, 0.01, Rgb(phi, phi / 2, phi / 4)});
    s.shapes.push_back(Shape{testing::floor_quad(a, 1 - h), 0, "tile"});
    double omega = 4 * std::asin(a * a / (a * a + h * h));
    double exact = phi * (1 + omega / (4 * kPi));
    double error[2] = {0, 0};
    for (bool adaptive : {false, true}) {
        LightPassSettings lps;
        lps.light_rays = 1 << 12;
        lps.bounces = 0;
        lps.form = ShadowForm::Ratio;
        lps.adaptive = adaptive;
        lps.record_spots = true;
        MapSettings ms;
        ms.map_density = 100;  // fine enough for refinement to go all three levels
        testing::TwoPass tp(s, lps, ms);
        double cells = 0;
        for (const SpotSample& sp : tp.light.spots[0]) cells += double(sp.cu) * double(sp.cv);
        EXPECT_NEAR(cells, 1.0, 1e-6);  // float cell extents
        Vec3 u = tp.unoccluded[0]->total_power();
        EXPECT_NEAR(u.y, u.x / 2, 1e-9 * u.x);  // RGB carried through unchanged
        error[adaptive] = std::abs(u.x - exact) / exact;
        if (adaptive) EXPECT_GT(tp.light.refined_cells, 0);
    }
    std::printf("unoccluded power error: uniform %.2e, adaptive %.2e\n", error[0], error[1]);
    EXPECT_LT(error[0], 0.01);
    EXPECT_LT(error[1], 0.5 * error[0]);
}

// L1 error of the floor's direct irradiance over a window across the shadow's edge, relative
// to the mean exact value there.
double shadow_error(const testing::TwoPass& tp, const SphereLuminaire& l) {
    double err = 0, ref = 0;
    for (int i = 0; i < 40; ++i)
        for (int k = 0; k < 8; ++k) {
            Vec3 x(0.55 + 0.4 * (i + 0.5) / 40, 0, -0.3 + 0.6 * (k + 0.5) / 8);
            double exact = exact_irradiance(*tp.scene, l, x);
            err += std::abs(tp.floor_irradiance(x.x, x.z) - exact);
            ref += exact;
        }
    return err / ref;
}

uint64_t light_pass_rays(const LightPassResult& r) {
    return r.rays.light + r.rays.shadow + r.rays.feeler + r.rays.caustic;
}

TEST(Adaptive, BeatsUniformSamplingAtEqualRaysOnAShadow) {
    Scene s = square_shadow(0.01);
    const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
    // Maps fine enough (2 mm texels) to show what the samples resolve.
    MapSettings ms;
    ms.map_density = 500;
    LightPassSettings uniform;
    uniform.light_rays = 1 << 19;
    uniform.bounces = 0;
    uniform.adaptive = false;
    testing::TwoPass u(s, uniform, ms);
    LightPassSettings adaptive = uniform;
    adaptive.adaptive = true;
    adaptive.light_rays = 1 << 15;
    testing::TwoPass a(s, adaptive, ms);
    double eu = shadow_error(u, l), ea = shadow_error(a, l);
    uint64_t ru = light_pass_rays(u.light), ra = light_pass_rays(a.light);
    std::printf("shadow: uniform %llu rays L1 %.4f, adaptive %llu rays L1 %.4f\n",
                (unsigned long long)ru, eu, (unsigned long long)ra, ea);
    EXPECT_LE(ra, ru);
    EXPECT_LT(ea, 0.75 * eu);
}

}  // namespace
}  // namespace penumbra
