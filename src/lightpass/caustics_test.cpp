// Caustics: pencils through glass and mirrors against geometric optics (ALGORITHM.md 7).
#include <gtest/gtest.h>

#include "geometry/shapes.h"
#include "lightpass/differentials.h"
#include "optics/bsdf.h"
#include "optics/luminaire.h"
#include "tests/test_scenes.h"
#include "tests/twopass_fixture.h"

namespace penumbra {
namespace {

Material glass(double ior, Rgb tint = Rgb(1.0)) {
    Material m;
    m.name = "glass";
    m.type = MaterialType::Dielectric;
    m.ior = ior;
    m.tint = tint;
    return m;
}

// A ray through a glass sphere (two refractions), exactly; nothing if it misses or is
// totally reflected.
std::optional<Ray> through_ball(const Surface& ball, double ior, Ray r) {
    for (int k = 0; k < 2; ++k) {
        auto t = intersect_sphere(ball.center, ball.radius, r, 1e-9, INFINITY);
        if (!t) return std::nullopt;
        Vec3 p = r.at(*t);
        Vec3 ng = normalize(p - ball.center);
        bool entering = dot(r.direction, ng) < 0;
        Vec3 n = entering ? ng : -ng;
        auto d = refract(r.direction, n, entering ? 1 / ior : ior);
        if (!d) return std::nullopt;
        r = Ray{p, *d, INFINITY};
    }
    return r;
}

// The same, carrying first-order differentials.
struct DiffRay {
    Ray ray;
    RayDifferentials diff;
};
DiffRay through_ball_differential(const Surface& ball, double ior, Ray r, RayDifferentials d) {
    for (int k = 0; k < 2; ++k) {
        double t = *intersect_sphere(ball.center, ball.radius, r, 1e-9, INFINITY);
        Vec3 p = r.at(t);
        Vec3 ng = normalize(p - ball.center);
        bool entering = dot(r.direction, ng) < 0;
        double sign = entering ? 1 : -1;
        Vec3 n = ng * sign;
        double eta = entering ? 1 / ior : ior;
        d = transfer(d, r.direction, t, ng);
        Vec3 out = *refract(r.direction, n, eta);
        d = refract_differentials(d, r.direction, n, eta, out, ball, sign);
        r = Ray{p, out, INFINITY};
    }
    return {r, d};
}

// Where a ray meets the plane y = y0.
Vec3 on_plane(const Ray& r, double y0) { return r.at((y0 - r.origin.y) / r.direction.y); }

Surface ball_surface(double radius) {
    Scene s;
    s.materials.push_back(glass(1.5));
    s.shapes.push_back(Shape{SphereShape{{0, 0, 0}, radius}, 0, "ball"});
    return build_surfaces(s)[0];
}

// Differentials (first order) against exact paraxial rays through a ball lens: the landing
// offsets agree to first order in the offset, for rays near and far from the axis.
TEST(Caustics, DifferentialsMatchExactParaxialRaysThroughALens) {
    const double ior = 1.5;
    Surface ball = ball_surface(1.0);
    for (double b : {0.0, 0.2, 0.5, 0.7}) {
        Ray axial{{b, 5, 0.1 * b}, {0, -1, 0}, INFINITY};
        RayDifferentials d;
        d.dp = {Vec3(1, 0, 0), Vec3(0, 0, 1)};  // a parallel pencil: position offsets only
        DiffRay dr = through_ball_differential(ball, ior, axial, d);
        auto exact_axial = through_ball(ball, ior, axial);
        ASSERT_TRUE(exact_axial);
        const double y0 = -3, eps = 1e-6;
        Vec3 p0 = on_plane(*exact_axial, y0);
        RayDifferentials at_plane = transfer(
            dr.diff, dr.ray.direction, (y0 - dr.ray.origin.y) / dr.ray.direction.y, {0, 1, 0});
        for (int k = 0; k < 2; ++k) {
            Ray offset = axial;
            offset.origin += d.dp[size_t(k)] * eps;
            Vec3 exact = (on_plane(*through_ball(ball, ior, offset), y0) - p0) / eps;
            Vec3 first_order = at_plane.dp[size_t(k)];
            EXPECT_NEAR(length(exact - first_order), 0, 1e-4 * (1 + length(exact)))
                << "impact " << b << " offset " << k;
        }
    }
}

// The paraxial focus of a ball lens from the propagated differentials: the pencil's
// cross-section vanishes at f = n r / (2 (n - 1)) from the centre.
TEST(Caustics, PencilFocusOfABallLensIsTheClosedForm) {
    for (double ior : {1.3, 1.5, 1.8})
        for (double r : {0.01, 1.0, 40.0}) {
            Surface ball = ball_surface(r);
            Ray axial{{0, 5 * r, 0}, {0, -1, 0}, INFINITY};
            RayDifferentials d;
            d.dp = {Vec3(r, 0, 0), Vec3(0, 0, r)};
            DiffRay out = through_ball_differential(ball, ior, axial, d);
            // dp + t dd = 0 along the exit ray.
            Vec3 dp = out.diff.dp[0], dd = out.diff.dd[0];
            double t = -dot(dp, dd) / dot(dd, dd);
            double focus = -(out.ray.at(t).y);
            EXPECT_NEAR(focus, ior * r / (2 * (ior - 1)), 1e-9 * r) << "n " << ior << " r " << r;
        }
}

// The glass ball's focus in the illumination map. An aperture stop lets through only the
// near-axis light of a small luminaire above the ball (so spherical aberration moves the
// focus by under a texel); the paraxial image of the luminaire lies at s' with
// 1/s' = 1/f - 1/s, f = n r / (2 (n - 1)) from the centre (a ball lens's principal planes are
// at its centre). With the floor there, the caustic is a point within two texels of the axis;
// with the floor just below the ball, it is a disc.
struct CausticSpot {
    double power = 0;    // total caustic power on the floor
    double central = 0;  // of which within two texels of the axis
    Vec3 peak;           // centre of the brightest texel
};

CausticSpot caustic_spot(double floor_y, double density) {
    const double r = 0.5, ior = 1.5, a = 0.03, light_height = 2.0;
    Scene s = testing::lit_floor(0.5, {0, light_height, 0}, 1e-3, Rgb(100.0), 16);
    s.shapes[0].geometry = testing::floor_quad(0.4, floor_y);
    s.materials.push_back(glass(ior));
    s.materials.push_back(testing::diffuse("black", 0));
    s.shapes.push_back(Shape{SphereShape{{0, 0, 0}, r}, 1, "ball"});
    double y = 1.2 * r, L = 3.0;
    auto quad = [&](double x0, double x1, double z0, double z1) {
        return QuadShape{{Vec3(x0, y, z0), Vec3(x0, y, z1), Vec3(x1, y, z1), Vec3(x1, y, z0)}};
    };
    for (QuadShape q :
         {quad(-L, -a, -L, L), quad(a, L, -L, L), quad(-a, a, a, L), quad(-a, a, -L, -a)})
        s.shapes.push_back(Shape{q, 2, "stop"});
    RenderSettings lps;
    lps.light_rays = 1 << 21;
    lps.bounces = 0;
    MapSettings ms;
    ms.map_density = density;
    testing::TwoPass tp(s, lps, ms);
    const SurfaceMap& m = *tp.indirect().map(0);
    GridRect rect = m.chart_rect(0);
    CausticSpot spot;
    double best = -1;
    const double within = 2.0 / density;
    for (int j = 0; j < rect.h; ++j)
        for (int i = 0; i < rect.w; ++i) {
            size_t idx = m.texel_index(0, i, j);
            double w = tp.indirect().texel_power(0, idx).x;
            Vec3 p = from_map(m, MapCoord{0, i + 0.5, j + 0.5});
            spot.power += w;
            if (std::hypot(p.x, p.z) <= within) spot.central += w;
            if (w > best) best = w, spot.peak = p;
        }
    return spot;
}

TEST(Caustics, BallLensFocusInTheMapIsWhereTheClosedFormPutsIt) {
    const double f = 1.5 * 0.5 / (2 * 0.5);
    const double image = 1 / (1 / f - 1 / 2.0);
    const double density = 200, texel = 1 / density;
    CausticSpot focused = caustic_spot(-image, density);
    CausticSpot halfway = caustic_spot(-0.55, density);  // just below the ball
    std::printf("caustic power within two texels of the axis: focused %.3f, halfway %.3f\n",
                focused.central / focused.power, halfway.central / halfway.power);
    EXPECT_GT(focused.power, 0);
    EXPECT_LT(std::hypot(focused.peak.x, focused.peak.z), 2 * texel);
    // Two refractions pass (1 - F)^2 ~ 92% straight through; internal reflections scatter
    // the rest widely.
    EXPECT_GT(focused.central, 0.85 * focused.power);
    EXPECT_LT(halfway.central, 0.3 * halfway.power);
    // The same light gets through either way.
    EXPECT_NEAR(halfway.power, focused.power, 1e-3 * focused.power);
}

// A mirror ring (an open band) on the floor, lit from the side by a distant small luminaire,
// draws a nephroid: in the floor plane the band acts as a circular mirror, whose caustic for
// a source at distance s from the far wall has its cusp at the paraxial focus s' of that
// mirror, 1/s + 1/s' = 2/R (s' -> R/2, half the radius, for a source at infinity). Along the
// axis of symmetry the light is bright between the caustic's two branches and drops at the
// cusp; any blur moves the brightest point into the bright side, so the cusp is taken where
// the light falls off fastest, and found there within two texels.
TEST(Caustics, MirrorRingDrawsItsNephroidWithTheCuspAtHalfTheRadius) {
    const double R = 1, H = 0.6, light_x = 5, light_y = 3;
    Scene s = testing::lit_floor(0.5, {light_x, light_y, 0}, 0.01, Rgb(1000.0), 16);
    s.materials.push_back(testing::mirror("chrome"));
    s.shapes.push_back(Shape{CylinderShape{{0, 0, 0}, {0, H, 0}, R, false}, 1, "ring"});
    RenderSettings lps;
    lps.light_rays = 1 << 22;
    lps.bounces = 0;
    MapSettings ms;
    const double density = 100, texel = 1 / density;
    ms.map_density = density;
    testing::TwoPass tp(s, lps, ms);
    double source = light_x + R;  // from the far wall, in the floor plane
    double focus = 1 / (2 / R - 1 / source);
    double cusp_x = -R + focus;
    std::vector<double> xs, es;
    for (double x = -0.95; x <= 0.0; x += texel / 4) {
        xs.push_back(x);
        es.push_back(tp.indirect().irradiance(0, {x, 0, 0}).x);
    }
    size_t peak = size_t(std::max_element(es.begin(), es.end()) - es.begin());
    size_t edge = peak;
    for (size_t k = peak; k + 1 < es.size(); ++k)
        if (es[k] - es[k + 1] > es[edge] - es[edge + 1]) edge = k;
    double cusp_found = 0.5 * (xs[edge] + xs[edge + 1]);
    std::printf(
        "nephroid: brightest at x = %.4f, cusp (steepest fall) at %.4f, expected %.4f "
        "(R / 2 from the centre: %.4f)\n",
        xs[peak], cusp_found, cusp_x, -R / 2);
    EXPECT_GT(es[peak], 5 * es.back());  // a real caustic, far brighter than the centre
    EXPECT_NEAR(cusp_found, cusp_x, 2 * texel);
    EXPECT_GT(tp.light.counts.convergence_events, 0u);
}

// Power through glass: every pencil that meets a glass ball inside a closed diffuse room
// leaves it again, reflected (F) or after two crossings that each multiply by the tint
// (internal reflections only delay it): F + (1 - F) tint^2 of its power reaches the walls.
// The expected total integrates this over the directions from the luminaire that meet the
// ball, with the exact entry angle of each.
TEST(Caustics, PowerThroughGlassIsConservedWithFresnelAndTint) {
    const double r = 0.5, d = 3, ior = 1.5, tint = 0.8;
    Scene s = testing::sphere_room(12);
    s.materials.push_back(glass(ior, Rgb(tint)));
    s.luminaires.push_back(SphereLuminaire{{0, d, 0}, 1e-3, Rgb(100.0)});
    s.shapes.push_back(Shape{SphereShape{{0, 0, 0}, r}, 1, "ball"});
    RenderSettings lps;
    lps.light_rays = 1 << 20;
    lps.bounces = 0;
    LightPassTuning tuning;
    tuning.min_weight = 1e-5;
    MapSettings ms;
    ms.max_log2 = 7;
    testing::TwoPass tp(s, lps, ms, tuning);

    const double phi = 100, psi_max = std::asin(r / d);
    double expected = 0;
    const int n = 20000;
    for (int i = 0; i < n; ++i) {
        double psi = (i + 0.5) / n * psi_max;
        double sin_i = d * std::sin(psi) / r;
        double cos_i = std::sqrt(std::max(0.0, 1 - sin_i * sin_i));
        double F = fresnel_dielectric(cos_i, 1 / ior);
        double domega = 2 * kPi * std::sin(psi) * psi_max / n;
        expected += phi / (4 * kPi) * domega * (F + (1 - F) * tint * tint);
    }
    double got = tp.light.counts.caustic_power.x;
    std::printf("caustic power %.6g W, expected %.6g W\n", got, expected);
    EXPECT_NEAR(got, expected, 0.01 * expected);
    // Without the tint the walls would get all of it: the test tells the two apart.
    EXPECT_LT(got, 0.9 * phi * (1 - std::cos(psi_max)) / 2);
    // What the maps hold is what was counted.
    EXPECT_NEAR(tp.indirect().total_power().x, got, 1e-6 * got);
}

// Light that reaches the diffuse surfaces only through glass shoots its interreflection rays
// within the luminaire's budget of diffuse rays, and their kernels are sized for the rays shot.
// A luminaire inside a glass ball at the centre of a diffuse spherical room: every first hit
// is the glass. The room is an integrating sphere, so the first bounce's irradiance is the
// same everywhere, rho times the mean of the light that came through the glass (less the
// little that the ball sends back to the luminaire). Before, the budget counted the cells
// whose first hit is diffuse alone: here none, so every landing pencil shot (78,108 rays for
// a budget of 4,096) and each ray's kernel was sized as if it were the only one. Now 5,018;
// over seeds 1-4 the first bounce read 0.510, 0.490, 0.488 and 0.507 of the light through the
// glass (rho 0.5), which is the noise of some 5,000 rays, and its spread 0.002-0.004.
TEST(Caustics, InterreflectionThroughGlassKeepsTheDiffuseBudget) {
    const double room = 6, rho = 0.5;
    Scene s = testing::sphere_room(room);
    s.materials.push_back(glass(1.5));
    s.luminaires.push_back(SphereLuminaire{{0.1, 0.05, 0}, 0.05, Rgb(100.0)});
    s.shapes.push_back(Shape{SphereShape{{0, 0, 0}, 0.4}, 1, "ball"});
    RenderSettings lps;
    lps.light_rays = 1 << 16;
    LightPassTuning tuning;
    tuning.diffuse_rays = 1 << 12;
    MapSettings ms;
    ms.max_log2 = 7;
    lps.bounces = 0;
    testing::TwoPass direct(s, lps, ms, tuning);
    lps.bounces = 1;
    testing::TwoPass bounced(s, lps, ms, tuning);
    const uint64_t rays = bounced.light.rays.diffuse;
    // Points over the room, by a Fibonacci lattice.
    const int n = 400;
    double mean_direct = 0, mean_bounce = 0, sq = 0;
    std::vector<double> bounce(n);
    for (int k = 0; k < n; ++k) {
        double z = 1 - (k + 0.5) * 2 / n, r = std::sqrt(1 - z * z), phi = k * 2.399963229728653;
        Vec3 p = Vec3(r * std::cos(phi), r * std::sin(phi), z) * room;
        double e0 = direct.indirect().irradiance(0, p).x;
        bounce[size_t(k)] = bounced.indirect().irradiance(0, p).x - e0;
        mean_direct += e0 / n;
        mean_bounce += bounce[size_t(k)] / n;
    }
    for (double b : bounce) sq += (b - mean_bounce) * (b - mean_bounce) / n;
    double spread = std::sqrt(sq) / mean_bounce;
    std::printf(
        "diffuse rays %llu for a budget of %lld; first bounce %.5g (%.4g of the light "
        "through the glass, %.5g), its spread over the room %.4f\n",
        (unsigned long long)rays, (long long)tuning.diffuse_rays, mean_bounce,
        mean_bounce / mean_direct, mean_direct, spread);
    EXPECT_LT(double(rays), 3.0 * double(tuning.diffuse_rays));
    EXPECT_GT(double(rays), 0.3 * double(tuning.diffuse_rays));
    EXPECT_NEAR(mean_bounce / mean_direct, rho, 0.05 * rho);
    EXPECT_LT(spread, 0.02);
}

}  // namespace
}  // namespace penumbra
