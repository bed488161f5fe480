// Caustics by reflection laid as the luminaire's cone from the mirror (pencil_tracer.cpp,
// cone_disc; the option caustic_cone): a flat mirror under a wide sphere luminaire throws its
// image onto a floor, and the floor's caustic must match quadrature of the mirror image seen
// through the mirror's rectangle, where the first-order disc and its four pieces (the rule
// before) miss it by several percent.
#include <gtest/gtest.h>

#include <cstdio>

#include "tests/test_scenes.h"
#include "tests/twopass_fixture.h"

namespace penumbra {
namespace {

using testing::TwoPass;

// A sphere luminaire over a floor and a rectangular mirror: centre o, unit axes e1 and e2
// along its sides with half-lengths h1 and h2, normal n = e1 x e2 (the mirror reflects on both
// sides).
struct MirrorCase {
    const char* name;
    Vec3 light;
    double radius;
    Vec3 o, e1, e2;
    double h1, h2;
};

constexpr double kPower = 40;
// The floor is wide enough that the caustic's discs stay on it: at a border a disc is
// mirrored back in, which the quadrature below does not do.
constexpr double kFloorHalf = 6;

Scene mirror_scene(const MirrorCase& c) {
    Scene s = testing::lit_floor(0.5, c.light, c.radius, Rgb(kPower));
    s.shapes[0] = Shape{testing::floor_quad(kFloorHalf), 0, "floor"};
    s.materials.push_back(testing::mirror("mirror"));
    Vec3 a = c.e1 * c.h1, b = c.e2 * c.h2;
    s.shapes.push_back(
        Shape{QuadShape{{c.o - a - b, c.o + a - b, c.o + a + b, c.o - a + b}}, 1, "mirror"});
    return s;
}

// The caustic at floor point q by quadrature: the luminaire's image (its centre reflected in
// the mirror's plane) seen from q through the mirror's rectangle, radiance Phi / (4 pi^2 R^2)
// times the cosine at q, over the image's cone in n x n strata.
double exact_caustic(const MirrorCase& c, Vec3 q, int n = 96) {
    const Vec3 normal = cross(c.e1, c.e2);
    const Vec3 image = c.light - normal * (2 * dot(c.light - c.o, normal));
    const double radiance = kPower / (4 * kPi * kPi * c.radius * c.radius);
    // q must lie on the luminaire's side of the mirror to see its image.
    if (dot(q - c.o, normal) * dot(c.light - c.o, normal) <= 0) return 0;
    Vec3 to = image - q;
    double dist = length(to);
    Frame f(to / dist);
    double cos_max = std::sqrt(1 - c.radius * c.radius / (dist * dist));
    double cone = 2 * kPi * (1 - cos_max), sum = 0;
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < n; ++k) {
            double cz = 1 - (1 - cos_max) * (i + 0.5) / n, phi = 2 * kPi * (k + 0.5) / n;
            double sz = std::sqrt(1 - cz * cz);
            Vec3 d = f.to_world({sz * std::cos(phi), sz * std::sin(phi), cz});
            double dn = dot(d, normal);
            if (d.y <= 0 || dn == 0) continue;
            double t = dot(c.o - q, normal) / dn;
            if (!(t > 0)) continue;
            Vec3 m = q + d * t - c.o;
            if (std::abs(dot(m, c.e1)) > c.h1 || std::abs(dot(m, c.e2)) > c.h2) continue;
            sum += d.y;  // the floor's cosine
        }
    return radiance * sum * cone / (n * n);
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
    double peak = 0;
    std::vector<std::pair<Vec3, double>> points;
    for (double x = -3; x <= 3; x += 0.05)
        for (double z = -3; z <= 3; z += 0.05) {
            Vec3 q{x, 0, z};
            double e = exact_caustic(c, q);
            if (e > 0) points.push_back({q, e});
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

// A mirror standing upright beside the luminaire, as in disc_merge_test; a mirror leaning back
// under a smaller luminaire further off; and one turned about both axes, lower down.
const MirrorCase kCases[] = {
    {"upright", {0.2, 1.4, 0.1}, 0.3, {1, 0.6, 0}, {0, 1, 0}, {0, 0, 1}, 0.5, 0.6},
    {"leaning",
     {-0.2, 1.5, 0.3},
     0.35,
     {1.3, 0.8, -0.2},
     normalize(Vec3(-0.35, 1, 0)),
     {0, 0, 1},
     0.6,
     0.7},
    {"turned",
     {0.5, 1.1, -0.6},
     0.25,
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
