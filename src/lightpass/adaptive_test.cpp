// Adaptive sampling on illumination events (ALGORITHM.md 4): where it puts its samples, that
// it conserves power, and that it beats uniform sampling at the same number of rays.
#include <gtest/gtest.h>

#include "tests/adaptive_scenes.h"

namespace penumbra {
namespace {

using testing::caustic_error;
using testing::exact_caustic;
using testing::floor_point;
using testing::FloorBins;
using testing::light_pass_rays;
using testing::mirror_ring;
using testing::shadow_error;
using testing::square_shadow;

TEST(Adaptive, RefinementConcentratesSamplesAtTheShadowEdge) {
    Scene s = square_shadow(0.002);
    RenderSettings lps;
    lps.light_rays = 1 << 16;
    lps.bounces = 0;
    lps.adaptive = true;
    lps.keep_spots = true;
    // Texels of 2.5 mm: refinement stops once kernels are about half a texel, which these allow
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
    EXPECT_GT(tp.light.counts.refined_cells, 0);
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
        RenderSettings lps;
        lps.light_rays = 1 << 12;
        lps.bounces = 0;
        lps.shadow_form = ShadowForm::Ratio;
        lps.adaptive = adaptive;
        lps.keep_spots = true;
        MapSettings ms;
        ms.map_density = 100;  // fine enough for refinement to go all three levels
        LightPassTuning whole_u;
        whole_u.unoccluded_near_shadows = false;  // U holds every line: its power is weighed
        testing::TwoPass tp(s, lps, ms, whole_u);
        double cells = 0;
        for (const SpotSample& sp : tp.light.spots[0]) cells += double(sp.cu) * double(sp.cv);
        EXPECT_NEAR(cells, 1.0, 1e-6);  // float cell extents
        Vec3 u = tp.unoccluded()->total_power();
        EXPECT_NEAR(u.y, u.x / 2, 1e-9 * u.x);  // RGB carried through unchanged
        error[adaptive] = std::abs(u.x - exact) / exact;
        if (adaptive) EXPECT_GT(tp.light.counts.refined_cells, 0);
    }
    std::printf("unoccluded power error: uniform %.2e, adaptive %.2e\n", error[0], error[1]);
    EXPECT_LT(error[0], 0.01);
    EXPECT_LT(error[1], 0.5 * error[0]);
}

TEST(Adaptive, BeatsUniformSamplingAtEqualRaysOnAShadow) {
    Scene s = square_shadow(0.01);
    const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
    // Maps fine enough (2 mm texels) to show what the samples resolve.
    MapSettings ms;
    ms.map_density = 500;
    RenderSettings uniform;
    uniform.light_rays = 1 << 19;
    uniform.bounces = 0;
    uniform.adaptive = false;
    testing::TwoPass u(s, uniform, ms);
    RenderSettings adaptive = uniform;
    adaptive.adaptive = true;
    adaptive.light_rays = 1 << 15;
    testing::TwoPass a(s, adaptive, ms);
    double eu = shadow_error(u, l), ea = shadow_error(a, l);
    uint64_t ru = light_pass_rays(u.light), ra = light_pass_rays(a.light);
    std::printf("shadow: uniform %llu rays L1 %.4f, adaptive %llu rays L1 %.4f\n",
                (unsigned long long)ru, eu, (unsigned long long)ra, ea);
    EXPECT_LE(ra, ru);
    EXPECT_LT(ea, 0.6 * eu);
}

// The mirror ring's nephroid, against exact rays binned: at no more light-pass rays than
// uniform sampling, adaptive sampling's caustic is closer. Its refinement comes from the
// edges of the ring's silhouette and from the folds, where neighbouring pencils arrive by the
// same path with opposite orientations; kernels widen back gradually around both.
TEST(Adaptive, BeatsUniformSamplingAtEqualRaysOnACaustic) {
    Scene s = mirror_ring();
    MapSettings ms;
    ms.map_density = 128;
    TraceableScene ts(s);
    FloorBins ref = exact_caustic(ts, std::get<SphereLuminaire>(s.luminaires[0]), 4096);
    RenderSettings uniform;
    uniform.bounces = 0;
    uniform.adaptive = false;
    uniform.light_rays = 660000;
    testing::TwoPass u(s, uniform, ms);
    RenderSettings adaptive = uniform;
    adaptive.adaptive = true;
    adaptive.light_rays = 1 << 15;
    adaptive.keep_spots = true;
    testing::TwoPass a(s, adaptive, ms);
    double eu = caustic_error(u, ref), ea = caustic_error(a, ref);
    uint64_t ru = light_pass_rays(u.light), ra = light_pass_rays(a.light);
    int at_folds = 0;
    for (const SpotSample& sp : a.light.spots[0]) at_folds += sp.kind == SpotKind::FocusAdded;
    std::printf(
        "caustic: uniform %llu rays L1 %.4f, adaptive %llu rays L1 %.4f (%d samples "
        "added at folds)\n",
        (unsigned long long)ru, eu, (unsigned long long)ra, ea, at_folds);
    EXPECT_GT(at_folds, 0);
    EXPECT_LE(ra, ru);
    EXPECT_LT(ea, 0.8 * eu);
}

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

// The largest relative deviation of the reflected light from the exact field over the
// mirror's patch on the floor from 7 cm inside its near edge (at x = -0.69) to where
// refinement around that edge has faded (x from -0.62 to 0.2, |z| < 0.3).
double patch_deviation(bool adaptive, double grading) {
    Scene s = testing::mirror_patch();
    RenderSettings lps;
    lps.bounces = 0;
    lps.light_rays = 1 << 16;
    lps.adaptive = adaptive;
    LightPassTuning tuning;
    tuning.refine_grading = grading;
    MapSettings ms;
    ms.map_density = 256;
    testing::TwoPass tp(s, lps, ms, tuning);
    if (adaptive) EXPECT_GT(tp.light.counts.refined_cells, 0);
    double worst = 0;
    for (double x = -0.62; x <= 0.2; x += 0.005)
        for (double z = -0.3; z <= 0.3; z += 0.05) {
            Vec3 p(x, 0, z);
            double e = tp.indirect().irradiance(0, p).x;
            worst = std::max(worst, std::abs(e / testing::mirror_patch_exact(p) - 1));
        }
    return worst;
}

// Where refined and unrefined cells meet, kernels of different widths must still sum to the
// smooth field. Widening back over `refine_grading` cells keeps the reflected light close to
// exact up to the patch's sharp edge; widening back within one cell leaves ripples where the
// widths change, and uniform sampling blurs the edge.
TEST(Adaptive, RefinedKernelsMeetWithoutRipples) {
    const double grading = LightPassTuning{}.refine_grading;
    double smooth = patch_deviation(true, grading);
    double abrupt = patch_deviation(true, 1);
    double uniform = patch_deviation(false, grading);
    std::printf(
        "mirror patch, largest deviation from exact: graded over %.0f cells %.3f, over "
        "1 cell %.3f, uniform %.3f\n",
        grading, smooth, abrupt, uniform);
    EXPECT_LT(smooth, 0.05);
    EXPECT_GT(abrupt, 2 * smooth);
    EXPECT_GT(uniform, 2 * smooth);
}

}  // namespace
}  // namespace penumbra
