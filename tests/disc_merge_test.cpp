// Caustic discs of neighbouring pencils merged into one (the option disc_merge;
// disc_merger.cpp, DiscMerger): a flat mirror throws a wide luminaire's image onto the
// floor as discs tens of pencil spacings wide, which merge (as first-order discs: the mirror's
// exact cones, the option caustic_cone, do not). The merged caustic must keep the
// power and match the exact mirror image as well as the unmerged one does.
#include <gtest/gtest.h>

#include <cstdio>

#include "tests/mirror_caustic.h"
#include "tests/test_scenes.h"
#include "tests/twopass_fixture.h"

namespace penumbra {
namespace {

using testing::TwoPass;

// The luminaire over a floor, and a mirror standing on the floor at x = 1 facing it.
const testing::MirrorCase kMirror{"upright", {0.2, 1.4, 0.1}, 0.3, 40, {1, 0.6, 0},
                                  {0, 1, 0}, {0, 0, 1},       0.5, 0.6};

Scene mirror_scene() {
    Scene s = testing::lit_floor(0.5, kMirror.light, kMirror.radius, Rgb(kMirror.power));
    s.materials.push_back(testing::mirror("mirror"));
    s.shapes.push_back(testing::mirror_shape(kMirror, 1));
    return s;
}

struct Measured {
    double l1 =
        0;  // of the indirect map against quadrature, over the level above a tenth of the peak
    double power = 0;      // on the floor's map
    double deposited = 0;  // what the light pass deposited through the mirror
    uint64_t offered = 0, merged = 0, laid = 0;
};

Measured measure(bool merge, bool pieces) {
    RenderSettings options;
    options.light_rays = 1 << 18;
    options.bounces = 0;
    options.disc_merge = merge;
    options.caustic_pieces = pieces;
    MapSettings ms;
    ms.map_density = 64;
    // The mirror's discs as first-order discs and pieces, which merge: laid as its exact cone
    // (caustic_cone_test.cpp), they have perspective and never do.
    options.caustic_cone = false;
    TwoPass tp(mirror_scene(), options, ms);
    Measured out;
    out.offered = tp.light.counts.caustic_splats;
    out.merged = tp.light.counts.caustic_merged;
    out.laid = tp.light.counts.merged_discs;
    out.power = tp.indirect().surface_power(0).x;
    out.deposited = tp.light.counts.caustic_power.x;
    // Floor points in front of the mirror, where its caustic lies.
    out.l1 = testing::mirror_caustic_l1(tp.indirect(), kMirror, -2.5, 0.95, -1.5, 1.5);
    return out;
}

void print(const char* what, const Measured& merged, const Measured& apart) {
    std::printf(
        "mirror image, %s: L1 %.4f merged, %.4f apart; power %.6g of %.6g; %llu of %llu "
        "deposits merged into %llu splats\n",
        what, merged.l1, apart.l1, merged.power, merged.deposited,
        (unsigned long long)merged.merged, (unsigned long long)merged.offered,
        (unsigned long long)merged.laid);
}

// The whole discs (caustic_pieces off), which merge wherever they are wide.
// Measured: L1 0.1295 merged, 0.1295 apart (the first-order disc's own error: in pieces it is
// 0.0397); 16,868 of 17,156 deposits merged into 8,080 splats.
TEST(DiscMerge, MirrorImageOfAWideLuminaireKeepsItsShapeAndPower) {
    Measured merged = measure(true, false), apart = measure(false, false);
    print("whole discs", merged, apart);
    EXPECT_EQ(apart.merged, 0u);
    // Most deposits merge, two or more to a splat.
    EXPECT_GT(merged.merged, merged.offered / 2);
    EXPECT_LT(merged.laid * 2, merged.merged);
    // The power is kept (to the fixed point's rounding), and the shape as well as apart.
    EXPECT_NEAR(merged.power, merged.deposited, 1e-6 * merged.deposited);
    EXPECT_NEAR(merged.power, apart.power, 1e-6 * apart.power);
    EXPECT_LT(merged.l1, apart.l1 + 0.002);
}

// In pieces (the default), which merge where their windows face alike: a run of pencils whose
// discs are 32 footprint sigmas across (shares_turn), and a refined cell's samples. Here few
// are that wide; the caustic is the same as apart.
// Measured: L1 0.0397 merged, 0.0397 apart; 59,263 of 60,599 deposits merged into 49,484.
TEST(DiscMerge, MirrorImageInPiecesIsTheSameMerged) {
    Measured merged = measure(true, true), apart = measure(false, true);
    print("pieces", merged, apart);
    EXPECT_NEAR(merged.power, merged.deposited, 1e-6 * merged.deposited);
    EXPECT_NEAR(apart.power, apart.deposited, 1e-6 * apart.deposited);
    EXPECT_LT(merged.l1, apart.l1 + 0.002);
}

}  // namespace
}  // namespace penumbra
