// Caustics by reflection laid as the luminaire's cone from the mirror (pencil_tracer.cpp,
// cone_disc; the option caustic_cone): a flat mirror under a wide sphere luminaire throws its
// image onto a floor, and the floor's caustic must match quadrature of the mirror image seen
// through the mirror's rectangle, where the first-order disc and its four pieces (the rule
// before) miss it by several percent.
#include <gtest/gtest.h>

#include <cstdio>

#include "tests/mirror_caustic.h"
#include "tests/test_scenes.h"
#include "tests/twopass_fixture.h"

namespace penumbra {
namespace {

using testing::TwoPass;

using testing::MirrorCase;

// The floor is wide enough that the caustic's discs stay on it: at a border a disc is
// mirrored back in, which the quadrature does not do.
constexpr double kFloorHalf = 6;

Scene mirror_scene(const MirrorCase& c) {
    Scene s = testing::lit_floor(0.5, c.light, c.radius, Rgb(c.power));
    s.shapes[0] = Shape{testing::floor_quad(kFloorHalf), 0, "floor"};
    s.materials.push_back(testing::mirror("mirror"));
    s.shapes.push_back(testing::mirror_shape(c, 1));
    return s;
}

struct Measured {
    double l1 = 0;  // against quadrature, over the level above a tenth of the peak
    double power = 0, deposited = 0;
    uint64_t pieces = 0, cones = 0;
};

Measured measure(const MirrorCase& c, bool cone) {
    RenderSettings options;
    options.light_rays = 1 << 18;
    options.bounces = 0;
    MapSettings ms;
    ms.map_density = 40;
    options.caustic_cone = cone;
    TwoPass tp(mirror_scene(c), options, ms);
    Measured out;
    out.power = tp.indirect().surface_power(0).x;
    out.deposited = tp.light.counts.caustic_power.x;
    out.pieces = tp.light.counts.caustic_pieces;
    out.cones = tp.light.counts.caustic_cones;
    out.l1 = testing::mirror_caustic_l1(tp.indirect(), c, -3, 3, -3, 3);
    return out;
}

// A mirror standing upright beside the luminaire, as in disc_merge_test; a mirror leaning over
// the floor under a wider luminaire; and one turned about both axes, its lowest corner 0.05
// above the floor.
const MirrorCase kCases[] = {
    {"upright", {0.2, 1.4, 0.1}, 0.3, 40, {1, 0.6, 0}, {0, 1, 0}, {0, 0, 1}, 0.5, 0.6},
    {"leaning",
     {-0.2, 1.5, 0.3},
     0.35,
     40,
     {1.3, 0.8, -0.2},
     normalize(Vec3(-0.35, 1, 0)),
     {0, 0, 1},
     0.6,
     0.7},
    {"turned",
     {0.5, 1.1, -0.6},
     0.25,
     40,
     {0.9, 0.6, 0.5},
     normalize(Vec3(0.2, 1, 0.3)),
     normalize(cross(normalize(Vec3(0.2, 1, 0.3)), normalize(Vec3(-1, 0, 0.8)))),
     0.4,
     0.5},
};

// Measured (L1 against quadrature, as the cone / as before, first-order discs in pieces):
//   upright 0.0083 / 0.0391, leaning 0.0051 / 0.0170, turned 0.0184 / 0.0575.
// What is left is mostly where the mirror's edges or its foot throw sharp edges, which the
// pencils' own kernels and the texels (1/40 here) blur; the turned mirror's lowest corner is
// 0.05 above the floor.
TEST(CausticCone, FlatMirrorsCausticsMatchQuadrature) {
    for (const MirrorCase& c : kCases) {
        Measured cone = measure(c, true), before = measure(c, false);
        std::printf(
            "%s mirror: L1 %.4f as the cone, %.4f as before (%llu pencils in pieces); "
            "power %.6g of %.6g\n",
            c.name, cone.l1, before.l1, (unsigned long long)before.pieces, cone.power,
            cone.deposited);
        // The cone is the caustic itself, up to the pencils' own kernels and the texels.
        EXPECT_LT(cone.l1, 0.022) << c.name;
        EXPECT_LT(cone.l1, 0.5 * before.l1) << c.name;
        // Every caustic is a cone, and no pencil goes in pieces: the cone needs none.
        EXPECT_GT(cone.cones, 1000u) << c.name;
        EXPECT_EQ(before.cones, 0u) << c.name;
        EXPECT_EQ(cone.pieces, 0u) << c.name;
        EXPECT_NEAR(cone.power, cone.deposited, 1e-6 * cone.deposited) << c.name;
    }
}

}  // namespace
}  // namespace penumbra
