// Caustic discs of neighbouring pencils merged into one (the option disc_merge;
// pencil_tracer.cpp, DiscMerger): a flat mirror throws a wide luminaire's image onto the
// floor as discs tens of pencil spacings wide, which merge (as first-order discs: the mirror's
// exact cones, the option caustic_cone, do not). The merged caustic must keep the
// power and match the exact mirror image as well as the unmerged one does.
#include <gtest/gtest.h>

#include <cstdio>

#include "tests/test_scenes.h"
#include "tests/twopass_fixture.h"

namespace penumbra {
namespace {

using testing::TwoPass;

// The luminaire over a floor, and a mirror standing on the floor at x = 1 facing it.
constexpr Vec3 kLight{0.2, 1.4, 0.1};
constexpr double kRadius = 0.3, kPower = 40;
constexpr double kMirrorX = 1, kMirrorY0 = 0.1, kMirrorY1 = 1.1, kMirrorZ = 0.6;

Scene mirror_scene() {
    Scene s = testing::lit_floor(0.5, kLight, kRadius, Rgb(kPower));
    s.materials.push_back(testing::mirror("mirror"));
    // Wound so that its normal faces -x, towards the luminaire.
    s.shapes.push_back(
        Shape{QuadShape{{Vec3(kMirrorX, kMirrorY0, -kMirrorZ), Vec3(kMirrorX, kMirrorY1, -kMirrorZ),
                         Vec3(kMirrorX, kMirrorY1, kMirrorZ), Vec3(kMirrorX, kMirrorY0, kMirrorZ)}},
              1, "mirror"});
    return s;
}

// The mirror's caustic at floor point q by quadrature: the luminaire's image (its centre
// reflected in the mirror's plane) seen from q through the mirror's rectangle, radiance
// Phi / (4 pi^2 R^2) times the cosine at q, over the image's cone in n x n strata.
double exact_caustic(Vec3 q, int n = 96) {
    const Vec3 image{2 * kMirrorX - kLight.x, kLight.y, kLight.z};
    const double radiance = kPower / (4 * kPi * kPi * kRadius * kRadius);
    Vec3 to = image - q;
    double dist = length(to);
    Frame f(to / dist);
    double cos_max = std::sqrt(1 - kRadius * kRadius / (dist * dist));
    double cone = 2 * kPi * (1 - cos_max), sum = 0;
    for (int a = 0; a < n; ++a)
        for (int b = 0; b < n; ++b) {
            double c = 1 - (1 - cos_max) * (a + 0.5) / n, phi = 2 * kPi * (b + 0.5) / n;
            double s = std::sqrt(1 - c * c);
            Vec3 d = f.to_world({s * std::cos(phi), s * std::sin(phi), c});
            if (!(d.x > 0) || d.y <= 0) continue;
            double t = (kMirrorX - q.x) / d.x;
            Vec3 m = q + d * t;
            if (m.y < kMirrorY0 || m.y > kMirrorY1 || std::abs(m.z) > kMirrorZ) continue;
            sum += d.y;  // the floor's cosine
        }
    return radiance * sum * cone / (n * n);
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
    double peak = 0;
    std::vector<std::pair<Vec3, double>> points;
    for (double x = -2.5; x <= 0.95; x += 0.05)
        for (double z = -1.5; z <= 1.5; z += 0.05) {
            Vec3 q{x, 0, z};
            double e = exact_caustic(q);
            points.push_back({q, e});
            peak = std::max(peak, e);
        }
    double err = 0, level = 0;
    for (const auto& [q, e] : points) {
        if (e < 0.1 * peak) continue;
        err += std::abs(tp.indirect().irradiance(0, q).x - e);
        level += e;
    }
    out.l1 = err / level;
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
