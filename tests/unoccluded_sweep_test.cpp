// The ratio form's two sweeps (PencilTracer's Sweep, light_pass.cpp): U's deposits that no
// lookup beside O's can read are skipped, and the image must not change. Checked here against
// the light pass that keeps U whole, lookup by lookup, to the bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "tests/room.h"
#include "tests/test_scenes.h"
#include "tests/twopass_fixture.h"

namespace penumbra {
namespace {

using testing::TwoPass;

// The irradiance the eye pass reads over an n x n grid of points origin + s e1 + t e2 of a
// receiver with normal nrm, seen from that side.
std::vector<Rgb> lookups(const TwoPass& tp, Vec3 origin, Vec3 e1, Vec3 e2, Vec3 nrm, int n) {
    std::vector<Rgb> out;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            Vec3 x = origin + e1 * ((i + 0.5) / n) + e2 * ((j + 0.5) / n);
            Ray r{x + nrm * 1e-3, -nrm, INFINITY};
            Hit h = tp.scene->intersect(r);
            out.push_back(h.hit_surface() ? tp.eye->irradiance(h, r.direction) : Rgb(-1.0));
        }
    return out;
}

// A room lit by a wide sphere luminaire (soft shadows reaching far), with a ball in the air, a
// smaller one casting a shadow on it, and a box standing on the floor against the back wall
// (a contact, and walls that clip kernels).
TEST(UnoccludedSweep, SkippedDepositsLeaveEveryLookupTheSame) {
    Scene s = testing::closed_room(48, SphereLuminaire{{0.3, 1.7, 0.2}, 0.25, Rgb(80, 70, 60)});
    s.shapes.push_back({testing::box_mesh({0.2, 0, -1.2}, {0.7, 0.5, -0.7}), 0, "box"});
    // A small ball between the luminaire and the big one: a shadow on a sphere's map.
    s.shapes.push_back({SphereShape{{-0.12, 1.05, -0.2}, 0.12}, 0, "small ball"});
    RenderSettings options;
    options.light_rays = 1 << 16;
    options.bounces = 1;
    MapSettings ms;
    ms.map_density = 120;
    LightPassTuning whole;
    whole.unoccluded_near_shadows = false;
    TwoPass skipping(s, options, ms), kept(s, options, ms, whole);

    // The sweep did skip most of U's deposits, and kept some.
    EXPECT_EQ(kept.light.counts.unoccluded_skipped, 0u);
    uint64_t skipped = skipping.light.counts.unoccluded_skipped;
    std::printf("U deposits skipped: %llu, of %llu shadow-line deposits (O and U)\n",
                (unsigned long long)skipped, (unsigned long long)kept.light.counts.shadow_splats);
    EXPECT_GT(skipped, kept.light.counts.shadow_splats / 4);
    // Every U deposit of the whole pass is either made or skipped.
    EXPECT_EQ(skipping.light.counts.shadow_splats + skipped, kept.light.counts.shadow_splats);
    double u_kept = kept.unoccluded()->total_power().x;
    double u_skipping = skipping.unoccluded()->total_power().x;
    EXPECT_LT(u_skipping, 0.8 * u_kept);
    // And U's pages that the skipped deposits would have written stay unwritten.
    size_t w_kept = kept.unoccluded()->written_bytes();
    size_t w_skipping = skipping.unoccluded()->written_bytes();
    std::printf("U written: %zu bytes kept whole, %zu skipping\n", w_kept, w_skipping);
    EXPECT_LT(double(w_skipping), 0.8 * double(w_kept));
    EXPECT_LE(w_kept, kept.unoccluded()->texel_bytes() + kept.unoccluded()->folded_bytes());
    // O and the indirect light are the same set for set.
    EXPECT_EQ(skipping.occluded().total_power().x, kept.occluded().total_power().x);
    EXPECT_EQ(skipping.indirect().total_power().x, kept.indirect().total_power().x);

    struct Receiver {
        const char* name;
        Vec3 origin, e1, e2, n;
    };
    const double w = 1.2, h = 2.2, z0 = -1.2, z1 = 2.0;
    const Receiver receivers[] = {
        {"floor", {-w, 0, z0}, {2 * w, 0, 0}, {0, 0, z1 - z0}, {0, 1, 0}},
        {"back wall", {-w, 0, z0}, {2 * w, 0, 0}, {0, h, 0}, {0, 0, 1}},
        {"left wall", {-w, 0, z0}, {0, 0, z1 - z0}, {0, h, 0}, {1, 0, 0}},
        {"box top", {0.2, 0.5, -1.2}, {0.5, 0, 0}, {0, 0, 0.5}, {0, 1, 0}},
    };
    for (const Receiver& r : receivers) {
        std::vector<Rgb> a = lookups(skipping, r.origin, r.e1, r.e2, r.n, 96);
        std::vector<Rgb> b = lookups(kept, r.origin, r.e1, r.e2, r.n, 96);
        int differ = 0;
        double worst = 0;
        for (size_t k = 0; k < a.size(); ++k)
            for (int c = 0; c < 3; ++c)
                if (a[k][c] != b[k][c]) {
                    ++differ;
                    worst = std::max(worst, std::abs(a[k][c] - b[k][c]) / std::abs(b[k][c]));
                }
        EXPECT_EQ(differ, 0) << r.name << ": largest relative difference " << worst;
    }
    // The big ball, from all round: a sphere's map, whose U is skipped only where O holds
    // nothing on the whole map (here it holds the small ball's shadow).
    const Vec3 centre{-0.4, 0.4, -0.5};
    int differ = 0;
    for (int j = 0; j < 48; ++j)
        for (int i = 0; i < 96; ++i) {
            double z = 1 - 2 * (j + 0.5) / 48, phi = 2 * kPi * (i + 0.5) / 96;
            double rho = std::sqrt(1 - z * z);
            Vec3 d{rho * std::cos(phi), z, rho * std::sin(phi)};
            Ray ray{centre + d * 0.41, -d, INFINITY};
            Hit ha = skipping.scene->intersect(ray), hb = kept.scene->intersect(ray);
            if (!ha.hit_surface() || !hb.hit_surface()) continue;
            Rgb a = skipping.eye->irradiance(ha, ray.direction);
            Rgb b = kept.eye->irradiance(hb, ray.direction);
            differ += a[0] != b[0] || a[1] != b[1] || a[2] != b[2];
        }
    EXPECT_EQ(differ, 0) << "ball";
}

}  // namespace
}  // namespace penumbra
