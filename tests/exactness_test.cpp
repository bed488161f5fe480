// The exactness family (issue 12): two-pass shadows against quadrature over the luminaire,
// on occluders thick and thin, on a floor and on a tilted receiver. Each prints its figures
// (L1 over the shadow in units of the unoccluded level, the quadrature's own noise beside it,
// the umbra's residual light) so the closing note's table can be rebuilt with
//   ./build/penumbra_tests --gtest_filter='Exactness*'
#include "tests/exactness.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "io/scene_parser.h"
#include "tests/test_scenes.h"

namespace penumbra {
namespace {

using testing::ShadowErrors;
using testing::TwoPass;

RenderSettings direct_only(int64_t light_rays = 1 << 18) {
    RenderSettings options;
    options.light_rays = light_rays;
    options.bounces = 0;  // direct light only: the shadow is what the shadow lines make
    options.caustics = false;
    return options;
}

// Maps fine enough to show the sharpest penumbra here (rho about 0.01 under R/d = 0.02),
// on a floor just large enough for every shadow: the figures measure the light pass's model,
// not the map's resolution.
constexpr double kDensity = 320;

TwoPass two_pass(const Scene& s, const RenderSettings& options = direct_only()) {
    MapSettings ms;
    ms.map_density = kDensity;
    return TwoPass(s, options, ms);
}

Scene small_floor(Vec3 light, double radius, double half = 2.5) {
    Scene s = testing::lit_floor(0.5, light, radius, Rgb(400.0), 64);
    s.shapes[0] = Shape{testing::floor_quad(half), 0, "floor"};
    return s;
}

void print(const char* name, const ShadowErrors& e) {
    EXPECT_EQ(e.missed, 0) << name << ": points off the receiver";
    std::printf(
        "%-34s L1 %.4f (quadrature noise %.4f)  umbra mean %.4f max %.4f  (%d points, %d umbra)\n",
        name, e.l1, e.reference, e.umbra, e.umbra_max, e.shadow_points, e.umbra_points);
}

// A sphere of radius 0.3 at centre height h over the floor, the luminaire at height 3 and a
// little to the side, its radius R = ratio times its distance to the occluder's centre.
// `l1` and `umbra`: the bounds each case meets. The goal is 1% and 0.5%; where a bound is
// above it, the goal is missed by that much (issue 12's closing note has the table).
struct SphereCase {
    double height, ratio, l1, umbra;
};

Scene sphere_case(const SphereCase& c) {
    Vec3 light{0.4, 3, 0}, occ{0, c.height, 0};
    double radius = c.ratio * length(light - occ);
    Scene s = small_floor(light, radius);
    s.shapes.push_back(Shape{SphereShape{occ, 0.3}, 0, "ball"});
    return s;
}

// The floor window that holds the shadow and its penumbra.
ShadowErrors floor_errors(const TwoPass& tp, const Scene& s, double x0, double x1, double z0,
                          double z1, int n = 28) {
    const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
    return testing::shadow_errors(tp, l, {x0, 0, z0}, {x1 - x0, 0, 0}, {0, 0, z1 - z0}, {0, 1, 0},
                                  n);
}

// A sphere case's shadow: the window about the point-source shadow's centre, wide enough for
// the penumbra.
ShadowErrors sphere_errors(const TwoPass& tp, const Scene& s, const SphereCase& c) {
    double scale = 3 / (3 - c.height);
    double cx = 0.4 + (0 - 0.4) * scale;
    double half = 0.3 * scale + c.ratio * 3 * 1.2 + 0.1;
    return floor_errors(tp, s, cx - half, cx + half, -half, half);
}

class ExactnessSphere : public ::testing::TestWithParam<SphereCase> {};

TEST_P(ExactnessSphere, PenumbraMatchesQuadrature) {
    SphereCase c = GetParam();
    Scene s = sphere_case(c);
    ShadowErrors e = sphere_errors(two_pass(s), s, c);
    char name[64];
    std::snprintf(name, sizeof name, "sphere h %.1f R/d %.2f", c.height, c.ratio);
    print(name, e);
    EXPECT_LT(e.l1, c.l1);
    EXPECT_LT(e.umbra, c.umbra);
}

// Measured (L1 / umbra, heights 0.5, 1.0, 1.6 across, R/d 0.02, 0.1, 0.3 along):
//   h 0.5: 0.0077 / 0.0030, 0.0092 / 0.0046, 0.0065 / 0
//   h 1.0: 0.0048 / 0.0037, 0.0053 / 0.0026, 0.0051 / 0
//   h 1.6: 0.0054 / 0.0029, 0.0038 / 0.0017, 0.0049 / 0
// Before the wide luminaires' shadows went in pieces (PencilTracer::ShadowPiece; the same
// with shadow_pieces off): 0.0077 0.0065 0.0167 / 0.0048 0.0050 0.0090 / 0.0054 0.0044 0.0096,
// h 0.5 under R/d 0.3 missing the goal (the single centre's limit, ALGORITHM.md 3.6).
// Before the split shadow lines beside wide-disc edges (PencilTracer::split_shadow):
// 0.0077 0.0059 0.0163 / 0.0048 0.0064 0.0096 / 0.0052 0.0046 0.0098.
// Before the wide-confusion edges refined further and widened back gradually (light_pass.h):
// L1 0.0145 0.0103 0.0171 / 0.0094 0.0098 0.0131 / 0.0072 0.0091 0.0121. Before issue 12 (the
// exit apex, Gaussian kernels): 0.0119 0.0278 0.0653 / 0.0075 0.0305 0.0561 / 0.0085 0.0341
// 0.0567.
INSTANTIATE_TEST_SUITE_P(
    HeightsAndLuminaires, ExactnessSphere,
    ::testing::Values(SphereCase{0.5, 0.02, 0.01, 0.005}, SphereCase{0.5, 0.1, 0.01, 0.005},
                      SphereCase{0.5, 0.3, 0.01, 0.005}, SphereCase{1.0, 0.02, 0.01, 0.005},
                      SphereCase{1.0, 0.1, 0.01, 0.005}, SphereCase{1.0, 0.3, 0.01, 0.005},
                      SphereCase{1.6, 0.02, 0.01, 0.005}, SphereCase{1.6, 0.1, 0.01, 0.005},
                      SphereCase{1.6, 0.3, 0.01, 0.005}),
    [](const ::testing::TestParamInfo<SphereCase>& info) {
        char name[32];
        std::snprintf(name, sizeof name, "h%02d_ratio%03d",
                      int(std::lround(info.param.height * 10)),
                      int(std::lround(info.param.ratio * 100)));
        return std::string(name);
    });

// Wide O discs merge (PencilTracer::DiscMerger): neighbouring shadow lines' O deposits whose
// discs are much wider than their footprints are laid as one, and the penumbra is the same.
// Measured at 2^18 light rays (L1 merged / apart; O deposits merged -> splats):
//   h 0.5, R/d 0.3: 0.0064 / 0.0065; 9,366 -> 4,125
//   h 1.0, R/d 0.3: 0.0051 / 0.0051; 14,985 -> 4,071
//   h 1.0, R/d 0.1: 0.0053 / 0.0053; 18,150 -> 10,081
TEST(Exactness, WideDiscsMergeWithoutChangingThePenumbra) {
    for (SphereCase c :
         {SphereCase{0.5, 0.3, 0, 0}, SphereCase{1.0, 0.3, 0, 0}, SphereCase{1.0, 0.1, 0, 0}}) {
        Scene s = sphere_case(c);
        RenderSettings apart = direct_only();
        apart.disc_merge = false;
        TwoPass on = two_pass(s), off = two_pass(s, apart);
        ShadowErrors e_on = sphere_errors(on, s, c), e_off = sphere_errors(off, s, c);
        const LightPassCounts& n = on.light.counts;
        std::printf(
            "sphere h %.1f R/d %.2f: L1 %.4f merged, %.4f apart; %llu O deposits merged into "
            "%llu\n",
            c.height, c.ratio, e_on.l1, e_off.l1, (unsigned long long)n.shadow_merged,
            (unsigned long long)n.merged_shadow_discs);
        EXPECT_EQ(off.light.counts.shadow_merged, 0u);
        EXPECT_GT(n.shadow_merged, 1000u);
        EXPECT_LT(4 * n.merged_shadow_discs, 3 * n.shadow_merged);  // a quarter fewer at least
        EXPECT_NEAR(e_on.l1, e_off.l1, 0.0005);
        EXPECT_LT(e_on.umbra, e_off.umbra + 0.0005);
    }
}

// A wide luminaire's shadow lines go in pieces (PencilTracer::ShadowPiece), and that is what
// brings the ball close to the floor under R/d 0.3 to the goal: 0.65% L1 against 1.67% from
// the centre's lines alone. Under R/d 0.02 the luminaire is too narrow for them (sin(beta)
// under shadow_pieces_from at every apex) and none are laid.
TEST(Exactness, WideLuminairesShadowsGoInPieces) {
    for (double ratio : {0.3, 0.02}) {
        SphereCase c{0.5, ratio, 0, 0};
        Scene s = sphere_case(c);
        RenderSettings centre = direct_only();
        centre.shadow_pieces = false;
        TwoPass on = two_pass(s), off = two_pass(s, centre);
        ShadowErrors e_on = sphere_errors(on, s, c), e_off = sphere_errors(off, s, c);
        std::printf(
            "sphere h 0.5 R/d %.2f: L1 %.4f in pieces (%llu deposits), %.4f from the "
            "centre\n",
            ratio, e_on.l1, (unsigned long long)on.light.counts.shadow_pieces, e_off.l1);
        EXPECT_EQ(off.light.counts.shadow_pieces, 0u);
        if (ratio > 0.1) {
            EXPECT_GT(on.light.counts.shadow_pieces, 0u);
            EXPECT_GT(e_off.l1, 0.015);
            EXPECT_LT(e_on.l1, 0.5 * e_off.l1);
        } else {
            EXPECT_EQ(on.light.counts.shadow_pieces, 0u);
            EXPECT_EQ(e_on.l1, e_off.l1);  // the same maps
        }
    }
}

// A ball resting on the floor (radius 0.3, touching it at the origin) under R/d 0.2 and 0.3: a
// thick occluder whose side comes down to the receiver, so that beside the contact each floor
// point sees the luminaire past another part of the ball. Floor points under the ball whose
// probe would start inside it are left out (none on this grid). Measured, L1 (umbra) in pieces
// and from the centre alone: R/d 0.2 1.72% (1.01%) and 2.30% (0.15%); R/d 0.3 1.64% (0.44%) and
// 3.59% (0.00%). Missed: beside the ball, 0.3 from the contact across the light, the floor is 4-5%
// of the unoccluded level too bright in pieces and 8-11% from the centre (the inner part of
// the penumbra, which the lower hemisphere casts from close by). Pieces whose disc is narrow
// against the pencils' spacing are weighed out (shadow_pieces_narrow): without that, light
// leaked under the ball, up to 9% where the exact fraction is 0; with it at 2 spacings instead
// of 1 the box's umbra rose from 0.39% to 0.91%.
TEST(Exactness, BallRestingOnTheFloor) {
    for (double ratio : {0.2, 0.3}) {
        Vec3 light{0.4, 3, 0}, occ{0, 0.3, 0};
        Scene s = small_floor(light, ratio * length(light - occ), 3.5);
        s.shapes.push_back(Shape{SphereShape{occ, 0.3}, 0, "ball"});
        const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
        double half = 0.3 * 1.1 + ratio * 4.5 + 0.1, cx = 0.4 * (1 - 1.1);
        ShadowErrors e[2];
        for (bool pieces : {true, false}) {
            RenderSettings options = direct_only();
            options.shadow_pieces = pieces;
            e[pieces] =
                testing::shadow_errors(two_pass(s, options), l, {cx - half, 0, -half},
                                       {2 * half, 0, 0}, {0, 0, 2 * half}, {0, 1, 0}, 40, 48, true);
            std::printf(
                "ball resting on the floor, R/d %.1f, %s: L1 %.4f (quadrature noise "
                "%.4f)  umbra mean %.4f  (%d points, %d umbra, %d under the ball)\n",
                ratio, pieces ? "pieces" : "centre", e[pieces].l1, e[pieces].reference,
                e[pieces].umbra, e[pieces].shadow_points, e[pieces].umbra_points, e[pieces].missed);
        }
        EXPECT_GT(e[1].shadow_points, 60);
        EXPECT_LT(e[1].missed, 10);
        EXPECT_LT(e[1].l1, 0.02);      // missed: the goal is 1%
        EXPECT_LT(e[1].umbra, 0.012);  // missed: the goal is 0.5%
        EXPECT_LT(e[1].l1, 0.8 * e[0].l1);
    }
}

// The confusion disc's perspective (LightPassTuning::disc_perspective, off by default): the
// wide penumbrae, where the first-order ellipse is furthest from the luminaire's true
// footprint, come closer to quadrature. Measured (L1 with the ellipse, with the perspective):
// sphere h 1.0 R/d 0.3 0.0090, 0.0078; h 1.6 R/d 0.3 0.0096, 0.0074; the tilted receiver 0.0077,
// 0.0062; h 0.5 R/d 0.3 0.0167, 0.0154. Both are the centre's lines alone (shadow_pieces off);
// the default, the pieces, reads 0.0051 and 0.0049 on the two spheres.
TEST(Exactness, DiscPerspectiveNarrowsTheWidePenumbraeError) {
    LightPassTuning exact;
    exact.disc_perspective = true;
    MapSettings ms;
    ms.map_density = kDensity;
    for (double height : {1.0, 1.6}) {
        SphereCase c{height, 0.3, 0, 0};
        Scene s = sphere_case(c);
        // Both with the centre's lines alone: the perspective shapes a whole disc, and the
        // pieces (PencilTracer::ShadowPiece) are laid without it.
        RenderSettings centre = direct_only();
        centre.shadow_pieces = false;
        ShadowErrors first = sphere_errors(two_pass(s, centre), s, c);
        ShadowErrors with = sphere_errors(TwoPass(s, centre, ms, exact), s, c);
        char name[64];
        std::snprintf(name, sizeof name, "sphere h %.1f R/d 0.30, perspective", height);
        print(name, with);
        EXPECT_LT(with.l1, 0.0085);
        EXPECT_LT(with.l1, first.l1 - 0.001);
        EXPECT_LT(with.umbra, 0.005);
    }
}

// The pencils' beat with the texels (kShadowMinorSigma, splat.cpp). plate1b-r050 as the suite
// renders it, its maps sized by its camera (pencils 1.16 texels apart on the floor, kernels of
// 0.7 texel), direct light only. In the umbra O / U must stay even, and at or above 1: with
// the half-texel floor U beat by +-1.5% against the texels, and along the lines below O / U
// read 0.9988 to 1.0267 across the grid's rows (0.9957 to 1.0372 along them), which showed as
// stripes in the umbra and a stair-step along its edge.
//
// With the centre's lines alone (shadow_pieces off) O / U sits 0.65-2% above 1 here, a bias of
// the single centre's disc that kept the umbra black. The pieces take most of it away (O / U
// 1.0054-1.0087 across the rows), and along the rows U's own ripple then dips just under 1:
// 0.99897, which leaves 0.1% of the unoccluded light in a few texels. So the pieces' bound on
// the lowest O / U is 0.998 (0.2% of light, against the exactness family's 0.5% for the umbra),
// and the evenness bounds are the same for both.
TEST(Exactness, UmbraIsEvenWherePencilsAreATexelApart) {
    Scene s = load_scene(std::string(PENUMBRA_SOURCE_DIR) + "/scenes/plate1b-r050.json");
    for (bool pieces : {false, true}) {
        RenderSettings options;
        options.bounces = 0;
        options.caustics = false;
        options.shadow_pieces = pieces;
        TwoPass tp(s, options);
        // The point shadow's centre: the line from the luminaire's centre through the ball's.
        const Vec3 centre{0.32, 0, 0.24};
        for (Vec3 along : {Vec3{0, 0, 1}, Vec3{1, 0, 0}}) {
            double lo = INFINITY, hi = -INFINITY;
            for (int k = 0; k <= 200; ++k) {
                Vec3 x = centre + along * (-0.2 + 0.4 * k / 200.0);
                double o = tp.occluded().irradiance(0, x).x;
                double u = tp.unoccluded()->irradiance(0, x).x;
                ASSERT_GT(u, 0);
                lo = std::min(lo, o / u);
                hi = std::max(hi, o / u);
            }
            std::printf("umbra along (%g, %g, %g), %s: O / U from %.5f to %.5f\n", along.x, along.y,
                        along.z, pieces ? "pieces" : "centre", lo, hi);
            EXPECT_GT(lo, pieces ? 0.998 : 1.0);
            // Across the rows the beat is gone (0.33-0.36% left); along them the lattice's own
            // ripple is 1.3-1.4% from end to end (its kernels' cut at 3 sigma, splat.cpp).
            EXPECT_LT(hi - lo, along.z > 0 ? 0.006 : 0.02);
        }
    }
}

// A thin disc (no thickness: its apex is unambiguous) at height 1.
TEST(Exactness, ThinDiscOccluder) {
    Scene s = small_floor({0.3, 3, 0}, 0.3);
    s.shapes.push_back(Shape{DiscShape{{0, 1, 0}, {0, 1, 0}, 0.4}, 0, "disc"});
    TwoPass tp = two_pass(s);
    ShadowErrors e = floor_errors(tp, s, -1.1, 0.9, -1.0, 1.0);
    print("thin disc", e);
    // 0.42%: an open surface gets no pieces (0.38% when it did; 0.85% before the
    // wide-confusion edges; 2.09% before issue 12)
    EXPECT_LT(e.l1, 0.01);
    EXPECT_LT(e.umbra, 0.005);
}

// A box standing on the floor: its shadow, and no light leaking in at the contact on the
// shadow side (the exact visible fraction is 0 there).
TEST(Exactness, BoxOnTheFloor) {
    Scene s = small_floor({-2, 3, 0}, 0.3);
    s.shapes.push_back(Shape{testing::box_mesh({-0.5, 0, -0.5}, {0.5, 1, 0.5}), 0, "box"});
    TwoPass tp = two_pass(s);
    // The floor beside the box on every side and the shadow behind it, the box's base left out.
    const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
    ShadowErrors e =
        testing::shadow_errors(tp, l, {0.5, 0, -1.2}, {1.6, 0, 0}, {0, 0, 2.4}, {0, 1, 0}, 28);
    print("box on the floor", e);
    double leak = 0;
    for (double gap : {0.003, 0.01, 0.03})
        for (double z : {-0.3, 0.0, 0.3}) {
            Vec3 x{0.5 + gap, 0, z};
            leak = std::max(leak, testing::twopass_irradiance(tp, x, {0, 1, 0}) /
                                      unoccluded_irradiance(l, x, {0, 1, 0}).x);
        }
    std::printf("box on the floor: contact leak %.4f\n", leak);
    // 0.86% and an umbra of 0.39% (1.32% and 0.66% with the centre's lines alone, before the
    // shadows went in pieces; 1.62% before the wide-confusion edges; 2.33% before issue 12).
    EXPECT_LT(e.l1, 0.01);
    EXPECT_LT(e.umbra, 0.005);
    EXPECT_LT(leak, 0.01);
}

// A ring standing on the floor (the band of plate4-band, open, one surface thick), the
// luminaire low beside it. Inside, along the near wall, the floor is in the wall's umbra; just
// outside it, fully lit. Kernels that reached across the wall's foot lit the umbra by a kernel's
// width (0.16 to 0.50 of the unoccluded level half a texel in, on plate4-band) and darkened the
// lit side; walls (splat.h) stop them there.
TEST(Exactness, RingOnTheFloorKeepsItsContactHard) {
    Scene s = small_floor({-2.6, 1.0, 0.2}, 0.05);
    s.shapes.push_back(Shape{CylinderShape{{0, 0, 0}, {0, 0.5, 0}, 1.0, false}, 0, "ring"});
    TwoPass tp = two_pass(s, direct_only(1 << 16));
    const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
    const double texel = 1 / kDensity;
    double leak = 0, dark = 0;
    for (double angle = -0.6; angle <= 0.6; angle += 0.1)
        for (double d : {1.5, 3.0, 6.0})
            for (double side : {-1.0, 1.0}) {  // inside, outside
                double r = 1 + side * d * texel;
                Vec3 x{-r * std::cos(angle), 0, r * std::sin(angle)};
                double f = testing::visible_fraction(*tp.scene, l, x, {0, 1, 0}, 32, 0);
                double v = testing::twopass_irradiance(tp, x, {0, 1, 0}) /
                           unoccluded_irradiance(l, x, {0, 1, 0}).x;
                if (side < 0) {
                    ASSERT_EQ(f, 0) << "inside, at " << angle;
                    leak = std::max(leak, v);
                } else {
                    ASSERT_EQ(f, 1) << "outside, at " << angle;
                    dark = std::max(dark, 1 - v);
                }
            }
    std::printf("ring on the floor: umbra leak inside %.4f, darkening outside %.4f\n", leak, dark);
    // With --no-clip-walls: 0.57 and 0.47.
    EXPECT_LT(leak, 0.01);
    EXPECT_LT(dark, 0.01);

    // Closer than a texel and a half the lookup's taps straddle the foot. Where a texel can show
    // (over half a pixel's footprint: here pixels of 0.002 radians seen from 0.4 above, a
    // quarter of a texel), the eye pass reads the map from a texel and a half in instead
    // (EyePass::off_walls). Where it cannot (the fixture's eye pass, pixel angle 0), it reads
    // in place.
    double seen_leak = 0, plain_leak = 0;
    EyePass fine(*tp.scene, *tp.maps, 8, tp.light.wall_tiles.get(), 0.002);
    for (double angle = -0.6; angle <= 0.6; angle += 0.1)
        for (double d : {0.25, 0.5, 1.0}) {
            double r = 1 - d * texel;
            Vec3 x{-r * std::cos(angle), 0, r * std::sin(angle)};
            Ray down{x + Vec3(0, 0.4, 0), {0, -1, 0}, INFINITY};
            RayCounts counts;
            // The floor's reflectance is 0.5 (testing::lit_floor).
            double lit = 0.5 / kPi * unoccluded_irradiance(l, x, {0, 1, 0}).x;
            seen_leak = std::max(seen_leak, fine.sample(down, counts).radiance.x / lit);
            plain_leak = std::max(plain_leak, tp.eye->sample(down, counts).radiance.x / lit);
        }
    std::printf("ring on the floor, under a texel from the foot: %.4f, read in place %.4f\n",
                seen_leak, plain_leak);
    EXPECT_LT(seen_leak, 0.01);
}

// plate4-band's ring and luminaire (radius 1, height 0.5; R = 0.2 at 4.5 from the ring's
// axis, 1.55 up), the floor cut down to fit the maps: the far wall's inner foot, where the near
// wall's umbra gives way to the light over its rim (polar angles 280 to 350 degrees from +x).
// The maps there show a sawtooth along the foot (issue 12, item 3). What the light pass lays
// near it, measured with a scratch build on plate4-band itself (2^20 light rays, 170 texels a
// unit):
// - U, every line's pencil kernel folded back at the foot (walls, splat.h), swings from 0.3 to
//   1.4 of its level a texel and a half in: the last lines before the foot lie from 0 to a
//   spacing from it, the offset varying along the foot, and their mirror images leave a gap or
//   a crowd. The teeth are about four pencil spacings apart and halve with 4x the light rays,
//   but keep their height. O's kernels, the confusion disc (semi-axes about 0.08 x 0.28), are
//   smooth, so O / U keeps U's teeth. Before a straight wall the same: U 1.39 of its level,
//   O 1.0, a quarter of the luminaire seen where none is.
// - O is also short in the umbra before the foot (at 300 degrees): by 11% 0.15 in, 21% 0.1 in
//   and 25% 0.075 in, with the walls on or off: the lines that would reach there with the near
//   wall's disc land past the far wall, where their apex is the far wall and their disc small.
// - PencilTracer::walls_near drops the ring's wall for kernels reaching past about 0.44 of its
//   radius (its check that the wall goes on wants it straight within a quarter of the reach and
//   26 degrees): O's discs here. Letting it curve (a scratch change) brought O just past the
//   foot from 1.29 to 1.08 of its level, but the floor inside read worse (mean error a texel
//   and a half in, all round the ring, 0.045 -> 0.057) and the shadow's L1 over the ring
//   0.0106 -> 0.0116.
// Goal: within 1%, steps no larger than the exact field's; missed (the bounds hold today's
// figures, about 10% above them).
// Measured: mean |two-pass - exact| 0.110 a texel and a half in, 0.083 at three texels;
// largest step 0.153 (exact 0.009). In a scratch run with 720 samples: 0.114, 0.113 and 0.110
// a texel and a half in at 2^18, 2^20 and 2^22 light rays.
TEST(Exactness, RingsFarFootShowsNoSawtooth) {
    Scene s = small_floor({-4.5, 1.55, 0.2}, 0.2);
    s.shapes.push_back(Shape{CylinderShape{{0, 0, 0}, {0, 0.5, 0}, 1.0, false}, 0, "ring"});
    TwoPass tp = two_pass(s);
    const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
    const double texel = 1 / kDensity;
    const int n = 700;  // a tenth of a degree apart
    double err[2] = {0, 0}, step[2] = {0, 0}, exact_step[2] = {0, 0};
    for (int k = 0; k < 2; ++k) {
        double r = 1 - (k == 0 ? 1.5 : 3.0) * texel, previous = 0, previous_exact = 0;
        for (int a = 0; a < n; ++a) {
            double angle = (280 + 70 * (a + 0.5) / n) * kPi / 180;
            Vec3 x{r * std::cos(angle), 0, r * std::sin(angle)};
            double f = testing::visible_fraction(*tp.scene, l, x, {0, 1, 0}, 32, 0);
            double v = testing::twopass_irradiance(tp, x, {0, 1, 0}) /
                       unoccluded_irradiance(l, x, {0, 1, 0}).x;
            err[k] += std::abs(v - f) / n;
            // The largest step from sample to sample: a sawtooth's is its teeth's height.
            if (a > 0) {
                step[k] = std::max(step[k], std::abs(v - previous));
                exact_step[k] = std::max(exact_step[k], std::abs(f - previous_exact));
            }
            previous = v;
            previous_exact = f;
        }
    }
    std::printf(
        "ring's far foot: mean |two-pass - exact| %.4f at 1.5 texels in, %.4f at 3; largest "
        "step between samples 0.1 degree apart %.4f and %.4f (exact %.4f and %.4f)\n",
        err[0], err[1], step[0], step[1], exact_step[0], exact_step[1]);
    EXPECT_LT(err[0], 0.12);   // goal 0.01: missed
    EXPECT_LT(err[1], 0.092);  // goal 0.01: missed
    EXPECT_LT(step[0], 0.17);  // goal: the exact field's: missed
}

// A tilted receiver: a wall at x = 1.5 facing -x, a sphere before it, the luminaire low and to
// the side so the light meets the wall obliquely (the confusion disc becomes an ellipse).
TEST(Exactness, TiltedReceiver) {
    Scene s = small_floor({-1.0, 1.8, 0.6}, 0.3);
    s.camera.position = {-2, 1, 0};
    s.camera.look_at = {1.5, 1, 0};
    s.camera.up = {0, 1, 0};
    s.shapes.push_back(
        Shape{QuadShape{{Vec3(1.5, 0, -2), Vec3(1.5, 2.5, -2), Vec3(1.5, 2.5, 2), Vec3(1.5, 0, 2)}},
              0, "wall"});
    s.shapes.push_back(Shape{SphereShape{{0.6, 1.2, 0.3}, 0.3}, 0, "ball"});
    TwoPass tp = two_pass(s);
    const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
    ShadowErrors e =
        testing::shadow_errors(tp, l, {1.5, 0.2, -0.9}, {0, 1.6, 0}, {0, 0, 1.6}, {-1, 0, 0}, 28);
    print("tilted receiver (wall)", e);
    // 0.54% (0.77% before the shadows went in pieces; 1.15% before the wide-confusion edges;
    // 4.75% before issue 12)
    EXPECT_LT(e.l1, 0.01);
    EXPECT_LT(e.umbra, 0.005);
}

// A long thin rod (a capped cylinder of radius 0.03) across the floor at height 0.8, turned
// `degrees` about the vertical from the x axis. Along x its shadow lines lie along a row of
// the luminaire's direction grid, and along z along a column: there each column (row) used
// to hit the rod or miss it in step, and the shadow came out 2.07% (1.78%) off, against 0.71%
// at 30 degrees. The split shadow lines beside edges (PencilTracer::split_shadow) take that
// out: 0.62%, 0.56% and 0.78%; with the shadows in pieces (PencilTracer::ShadowPiece),
// 0.64%, 0.58% and 0.91%.
class LongThinRod : public ::testing::TestWithParam<double> {};

TEST_P(LongThinRod, PenumbraMatchesQuadrature) {
    double a = GetParam() * kPi / 180;
    auto turn = [&](Vec3 p) {
        return Vec3{std::cos(a) * p.x + std::sin(a) * p.z, p.y,
                    -std::sin(a) * p.x + std::cos(a) * p.z};
    };
    Scene s = small_floor({0.2, 3, 0.1}, 0.15, 3.0);
    s.shapes.push_back(
        Shape{CylinderShape{turn({-1.2, 0.8, 0}), turn({1.2, 0.8, 0}), 0.03, true}, 0, "rod"});
    TwoPass tp = two_pass(s);
    const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
    ShadowErrors e = testing::shadow_errors(tp, l, turn({-1.2, 0, -0.5}), turn({2.4, 0, 0}),
                                            turn({0, 0, 1.0}), {0, 1, 0}, 36);
    char name[64];
    std::snprintf(name, sizeof name, "long thin rod at %.0f degrees", GetParam());
    print(name, e);
    EXPECT_LT(e.l1, 0.01);
    EXPECT_LT(e.umbra, 0.005);
}

INSTANTIATE_TEST_SUITE_P(Exactness, LongThinRod, ::testing::Values(0.0, 30.0, 90.0),
                         [](const ::testing::TestParamInfo<double>& info) {
                             return "turned" + std::to_string(int(info.param));
                         });

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

// Consistency: more light rays, less error. The pencil's own kernel shrinks with its spacing
// while the confusion disc stays the luminaire's, so the penumbra converges towards the
// model's limit; over three doublings of the light rays the L1 falls at each step. The case is
// a sharp penumbra (R/d 0.02), where the pencil's kernel is a large part of the error:
// 0.0047, 0.0043, 0.0042, 0.0039. Under R/d 0.1 the error is near the disc model's own floor
// from 2^16 rays on (0.0070, 0.0061, 0.0067, 0.0050), and it does not fall at every
// step.
TEST(Exactness, PenumbraErrorFallsAsLightRaysDouble) {
    Scene s = sphere_case({1.0, 0.02, 0, 0});
    double previous = INFINITY;
    for (int64_t rays : {int64_t(1) << 16, int64_t(1) << 17, int64_t(1) << 18, int64_t(1) << 19}) {
        TwoPass tp = two_pass(s, direct_only(rays));
        ShadowErrors e = floor_errors(tp, s, -1.2, 0.6, -0.9, 0.9);
        char name[64];
        std::snprintf(name, sizeof name, "sphere h 1.0 R/d 0.02, %lld rays", (long long)rays);
        print(name, e);
        EXPECT_LT(e.l1, previous) << rays << " light rays";
        previous = e.l1;
    }
}

}  // namespace
}  // namespace penumbra
