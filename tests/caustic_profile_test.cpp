// The caustic of a glass ball lens under a near-point luminaire on its axis, against exact
// rays (issue 12, items 3 and 6): the light on the receiver is rotationally symmetric, so its
// radial profile, binned in annuli, is a reference with little noise, and the two-pass map's
// variation around each ring is pattern, not physics. The same lens is set up twice, its axis
// along y (the luminaire above a floor) and along z (before a wall), where the light-pass
// grid's pole was until it was turned away from the geometry.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "core/parallel.h"
#include "core/rng.h"
#include "optics/bsdf.h"
#include "tests/exactness.h"
#include "tests/test_scenes.h"

namespace penumbra {
namespace {

using testing::TwoPass;

constexpr double kBin = 0.01;    // annulus width
constexpr int kBins = 66;        // out to r = 0.66, inside the ball's shadow (radius 0.67)
constexpr double kLensR = 0.5;   // ball radius
constexpr double kToBall = 3.0;  // luminaire to ball centre
constexpr double kToWall = 1.0;  // ball centre to receiver
constexpr double kPointLight = 0.01;

// The lens along `axis` (unit, from the receiver towards the luminaire), the receiver's
// centre at `foot`, under a luminaire of radius `light_radius` (near a point by default).
struct Lens {
    Vec3 foot, axis;
    double light_radius = 0.002;
    Vec3 ball() const { return foot + axis * kToWall; }
    Vec3 light() const { return foot + axis * (kToWall + kToBall); }
};

Scene lens_scene(const Lens& lens, Shape receiver) {
    Scene s = testing::lit_floor(0.5, lens.light(), lens.light_radius, Rgb(400.0), 64);
    s.shapes[0] = std::move(receiver);
    s.camera.position = lens.foot + lens.axis * 3;
    s.camera.look_at = lens.foot;
    s.camera.up = std::abs(lens.axis.y) > 0.5 ? Vec3(0, 0, -1) : Vec3(0, 1, 0);
    Material glass;
    glass.name = "glass";
    glass.type = MaterialType::Dielectric;
    glass.ior = 1.5;
    s.materials.push_back(glass);
    s.shapes.push_back(Shape{SphereShape{lens.ball(), kLensR}, 1, "ball"});
    return s;
}

// Exact caustic irradiance in annuli about the axis: stratified directions over the cone the
// ball subtends, every branch of every dielectric crossing followed with its Fresnel weight,
// counted where it lands on the receiver after at least one crossing.
//
// Luminaires up to kPointLight in radius are taken as points, the lines leaving the centre.
// A luminaire of radius R sends radiance L = power / (4 pi^2 R^2) along every line through it,
// and the lines of direction d crossing it fill a disc of area pi R^2 across d. So each
// direction of the cone the ball subtends as seen from anywhere on the luminaire is traced
// from a uniform point of that disc, and carries power / (4 pi) times its solid angle, as the
// line from the centre of a point luminaire does.
// Annuli of width `bin` about the axis, `count` of them from the axis out.
struct Annuli {
    double bin = kBin;
    int count = kBins;
};

std::vector<double> exact_profile(const TraceableScene& ts, const Lens& lens, Rgb power, int n,
                                  uint64_t seed, Annuli annuli = {}) {
    const double cos_max =
        std::sqrt(1 - std::pow(std::min(1.0, (kLensR + lens.light_radius) / kToBall), 2));
    const double omega = 2 * kPi * (1 - cos_max);
    const double per_ray = power.x / (4 * kPi) * omega / (double(n) * n);
    Frame f(-lens.axis);
    const int blocks = 64;
    std::vector<std::vector<double>> bins(blocks, std::vector<double>(size_t(annuli.count), 0));
    parallel_for(blocks, 0, [&](size_t b) {
        std::function<void(Ray, double, int)> follow = [&](Ray r, double w, int depth) {
            Hit h = ts.intersect(r, RayQuery{true});
            if (!h.hit_surface() || w < 1e-9) return;
            const Material& m = ts.material_of(h.surface);
            if (m.type == MaterialType::Dielectric) {
                if (depth >= 12) return;
                DielectricSplit split = split_dielectric(m, r.direction, h.ng);
                follow(ts.spawn_ray(h, split.reflected.direction), w * split.reflected.weight.x,
                       depth + 1);
                if (split.transmitted)
                    follow(ts.spawn_ray(h, split.transmitted->direction),
                           w * split.transmitted->weight.x, depth + 1);
                return;
            }
            if (depth == 0 || h.surface != 0) return;
            Vec3 q = h.p - lens.foot;
            double rr = length(q - lens.axis * dot(q, lens.axis));
            int k = int(rr / annuli.bin);
            if (k < annuli.count) bins[b][size_t(k)] += w * per_ray;
        };
        for (int i = int(b) * n / blocks; i < (int(b) + 1) * n / blocks; ++i)
            for (int j = 0; j < n; ++j) {
                Rng rng(seed, uint64_t(i), uint64_t(j));
                Vec2 x = rng.uniform2();
                double c = 1 - (1 - cos_max) * (i + x.x) / n, s = std::sqrt(1 - c * c);
                double phi = 2 * kPi * (j + x.y) / n;
                Vec3 d = f.to_world({s * std::cos(phi), s * std::sin(phi), c});
                Vec3 from = lens.light();
                if (lens.light_radius > kPointLight) {
                    Vec2 o = rng.uniform2();
                    double ro = lens.light_radius * std::sqrt(o.x), po = 2 * kPi * o.y;
                    Frame across(d);
                    from = from + (across.s * std::cos(po) + across.t * std::sin(po)) * ro;
                }
                follow(Ray{from, d, INFINITY}, 1.0, 0);
            }
    });
    std::vector<double> e(size_t(annuli.count), 0);
    for (int k = 0; k < annuli.count; ++k) {
        for (const auto& block : bins) e[size_t(k)] += block[size_t(k)];
        e[size_t(k)] /= kPi * annuli.bin * annuli.bin * (2 * k + 1);  // annulus area
    }
    return e;
}

constexpr int kRingFrom = 5;  // the variation around rings, from r = 0.05 out

struct ProfileErrors {
    double l1 = 0;    // area-weighted |two-pass - exact| / exact over the annuli
    double ring = 0;  // area-weighted mean RMS variation around the annuli, from r = 0.05
    double peak = 0;  // two-pass / exact in the innermost annulus (r < 0.01)
};

// The two-pass caustic map averaged over each annulus (12 radii x 360 angles), and its
// variation around the annulus's middle.
ProfileErrors two_pass_profile(const TwoPass& tp, const Lens& lens, const std::vector<double>& ex,
                               const char* name) {
    Frame f(lens.axis);
    ProfileErrors out;
    double err = 0, sum = 0, ring = 0, ring_weight = 0;
    for (int k = 0; k < kBins; ++k) {
        double mean = 0, mid_sq = 0, mid_mean = 0;
        const int nr = 12, na = 360;
        std::vector<double> mid(na);
        for (int a = 0; a < nr; ++a)
            for (int c = 0; c < na; ++c) {
                double r = kBin * (k + (a + 0.5) / nr), phi = 2 * kPi * (c + 0.5) / na;
                Vec3 p = lens.foot + (f.s * std::cos(phi) + f.t * std::sin(phi)) * r;
                double e = tp.indirect().irradiance(0, p).x;
                mean += e * r;  // area weight
                if (a == nr / 2) mid[size_t(c)] = e;
            }
        mean /= nr * na * kBin * (k + 0.5);
        for (double e : mid) mid_mean += e / na;
        for (double e : mid) mid_sq += (e - mid_mean) * (e - mid_mean) / na;
        double area = 2 * k + 1, rms = mid_mean > 0 ? std::sqrt(mid_sq) / mid_mean : 0.0;
        err += std::abs(mean - ex[size_t(k)]) * area;
        sum += ex[size_t(k)] * area;
        if (k >= kRingFrom) ring += rms * area, ring_weight += area;
        if (k == 0) out.peak = mean / ex[0];
        if (k % 5 == 0)
            std::printf("%s r %.3f  exact %8.4g  two-pass %8.4g  ring rms %.4f\n", name,
                        kBin * (k + 0.5), ex[size_t(k)], mean, rms);
    }
    out.l1 = err / sum;
    out.ring = ring / ring_weight;
    return out;
}

ProfileErrors measure(const Lens& lens, Shape receiver, const char* name, bool pieces = true,
                      int exact_rays = 1200) {
    Scene s = lens_scene(lens, std::move(receiver));
    RenderSettings options;
    options.caustic_pieces = pieces;
    options.light_rays = 1 << 18;
    options.bounces = 0;
    MapSettings ms;
    ms.map_density = 256;
    TwoPass tp(s, options, ms);
    // Two sets of exact rays: their average is the reference, their difference its noise.
    std::vector<double> a = exact_profile(*tp.scene, lens, Rgb(400.0), exact_rays, 11);
    std::vector<double> b = exact_profile(*tp.scene, lens, Rgb(400.0), exact_rays, 12);
    std::vector<double> ex(kBins);
    double noise = 0, level = 0;
    for (int k = 0; k < kBins; ++k) {
        ex[size_t(k)] = 0.5 * (a[size_t(k)] + b[size_t(k)]);
        noise += 0.5 * std::abs(a[size_t(k)] - b[size_t(k)]) * (2 * k + 1);
        level += ex[size_t(k)] * (2 * k + 1);
    }
    ProfileErrors e = two_pass_profile(tp, lens, ex, name);
    std::printf(
        "%s: caustic L1 %.4f (exact rays' own noise %.4f), ring rms %.4f, innermost annulus %.3f "
        "of exact\n",
        name, e.l1, noise / level, e.ring, e.peak);
    return e;
}

// Goals: the profile within 1% of the exact rays' (met on the point luminaire's lens since
// the fanned branches are split, below) and no pattern, RMS 0.3% around each ring, the map's
// own floor (on the grid's pole the inner rings read 0.1-0.4%), not met. The bounds below hold
// today's figures, about 10% above them, and catch a change for the worse.

// The lens on the grid's equator: the cells there are a lattice 1.6 times as long in azimuth
// as in polar angle (the grid is uniform in cos theta with twice as many columns as rows), which
// shows through as spokes around the rings (RMS 0.5-1.5% from ring to ring), and the kernels'
// smoothing, longer one way, as an ellipse (the second harmonic around the ring at r = 0.3:
// 1.2% before the split). Before the split of fanned branches (pencil_tracer.cpp,
// split_branch) the profile was 2-8% high from r = 0.45 to the shadow's edge, and L1 0.0105,
// ring RMS 0.0196, innermost annulus 0.994.
// Measured: caustic L1 0.0061 (exact rays' noise 0.0004), ring RMS 0.0094, innermost annulus
// 0.987.
TEST(CausticProfile, BallLensOnTheGridsEquator) {
    Lens lens{{0.13, 0, -0.07}, {0, 1, 0}};
    ProfileErrors e = measure(lens, Shape{testing::floor_quad(2.0), 0, "floor"}, "equator");
    EXPECT_LT(e.l1, 0.0067);
    EXPECT_NEAR(e.peak, 1, 0.03);
    EXPECT_LT(e.ring, 0.0105);  // missed (0.003)
}

// The same lens along z. Before the light pass turned its grid's pole away from the geometry
// (light_pass.cpp, grid_frame) this put the lens on the pole, where the grid (uniform in cos
// theta) has few wide rows: at 2^18 light rays the first spans 6 degrees, the ball's
// half-angle is 9.6. The inner rings came out round (RMS 0.1-0.4% out to r = 0.2) but the
// profile was a quarter off (L1 0.2441), the centre at 62% of its height, and the outer rings
// uneven (ring RMS 0.0441). Now the pole is x and the lens is on the equator again.
// Measured: caustic L1 0.0059, ring RMS 0.0094, innermost annulus 0.988 (before the split of
// fanned branches: 0.0102, 0.0196 and 0.995).
TEST(CausticProfile, BallLensAlongZIsNotOnTheGridsPole) {
    Lens lens{{0.13, -0.07, 0}, {0, 0, 1}};
    Shape wall{QuadShape{{Vec3(-2, -2, 0), Vec3(2, -2, 0), Vec3(2, 2, 0), Vec3(-2, 2, 0)}}, 0,
               "wall"};
    ProfileErrors e = measure(lens, wall, "along z");
    EXPECT_LT(e.l1, 0.0067);
    EXPECT_NEAR(e.peak, 1, 0.03);
    EXPECT_LT(e.ring, 0.0105);  // missed (0.003)
}

// Under a wide luminaire (R / d = 0.2, as lens-r050's 0.5 at 2.6) the luminaire's image through
// the ball is bent well past what its differentials carry. Laid as one first-order ellipse per
// pencil, the caustic's core comes out too bright (+10% at r = 0.15) and its skirt too dim
// (-12% to -19% from r = 0.5 out). Laid as four pieces, each carried about its own centroid
// (pencil_tracer.cpp, scatter_pieces), the core and the skirt follow the exact rays to 1-2%;
// what is left is at the core's edge (r = 0.2 to 0.35, +-4-8%), as sharp there as the pencils'
// own kernels allow.
// Measured: pieces L1 0.0249 (exact rays' noise 0.0037), ring RMS 0.0197, innermost annulus
// 0.991; the whole disc L1 0.0700, ring RMS 0.0166, innermost annulus 0.998. (Before the split
// of fanned branches, which takes no pieces: 0.0247, 0.0196 and 0.991; 0.0683, 0.0147 and
// 1.005. An earlier count of the pieces' ring RMS by radius: 0.1-0.5% inside r = 0.16, 1-3.6%
// beyond.)
TEST(CausticProfile, BallLensUnderAWideLuminaire) {
    Lens lens{{0.13, 0, -0.07}, {0, 1, 0}, 0.6};
    Shape floor{testing::floor_quad(2.0), 0, "floor"};
    ProfileErrors pieces = measure(lens, floor, "wide, pieces", true, 3200);
    ProfileErrors one = measure(lens, floor, "wide, whole disc", false, 1600);
    EXPECT_LT(pieces.l1, 0.0275);
    EXPECT_GT(one.l1, 2 * pieces.l1);
    EXPECT_NEAR(pieces.peak, 1, 0.02);
    EXPECT_LT(pieces.ring, 0.022);  // the goal of 0.003 is missed, as on the equator above
}

// A ball's outer reflection fans out towards its rim without bound, and so does its
// transmitted light there. Laid as one kernel per pencil, those fans were kernels of sigma up
// to 0.9 on the floor one unit below the ball (radius 0.5). The reflection's rays land only
// outside the ball's shadow (radius 0.67), where their light rises steeply; the kernels spread
// it over the whole floor under the ball and far beyond. Traced again as sub-pencils
// (pencil_tracer.cpp, split_branch), the fanned branches land where their rays do, but for
// the annulus just outside the shadow: the light of the grazing rim, sampled by a few cells.
// Measured (annuli 0.05 wide against 2 x 1200^2 exact rays; the worst annulus):
//
//   r               0.45-0.7   0.85-0.9   0.9-1.5
//   one kernel      6.6% high  13.1% low  10.7% low (0.925) to 2.9% high (1.225)
//   split, 4 x 4    1.0%       4.8% low   1.1%
TEST(CausticProfile, AFannedOutBranchLandsWhereItsRaysDo) {
    Lens lens{{0.13, 0, -0.07}, {0, 1, 0}};
    Scene s = lens_scene(lens, Shape{testing::floor_quad(2.0), 0, "floor"});
    RenderSettings options;
    options.light_rays = 1 << 18;
    options.bounces = 0;
    MapSettings ms;
    ms.map_density = 256;
    const Annuli annuli{0.05, 30};  // out to r = 1.5
    struct Worst {
        double under = 0, rim = 0, beyond = 0;  // r in [0.45, 0.7), [0.85, 0.9) and [0.9, 1.5)
    };
    std::vector<double> ex;
    auto worst = [&](int max_branch_split) {
        LightPassTuning tuning;
        tuning.max_branch_split = max_branch_split;
        TwoPass tp(s, options, ms, tuning);
        if (ex.empty()) {
            std::vector<double> a = exact_profile(*tp.scene, lens, Rgb(400.0), 1200, 11, annuli);
            std::vector<double> b = exact_profile(*tp.scene, lens, Rgb(400.0), 1200, 12, annuli);
            for (size_t k = 0; k < a.size(); ++k) ex.push_back(0.5 * (a[k] + b[k]));
        }
        Frame f(lens.axis);
        Worst w;
        for (int k = 9; k < annuli.count; ++k) {
            if (k >= 14 && k < 17) continue;  // r 0.7-0.85, where the reflection rises
            double mean = 0;
            const int nr = 8, na = 360;
            for (int a = 0; a < nr; ++a)
                for (int c = 0; c < na; ++c) {
                    double r = annuli.bin * (k + (a + 0.5) / nr), phi = 2 * kPi * (c + 0.5) / na;
                    Vec3 p = lens.foot + (f.s * std::cos(phi) + f.t * std::sin(phi)) * r;
                    mean += tp.indirect().irradiance(0, p).x * r;
                }
            mean /= nr * na * annuli.bin * (k + 0.5);
            double& worst_here = k < 14 ? w.under : k == 17 ? w.rim : w.beyond;
            worst_here = std::max(worst_here, std::abs(mean / ex[size_t(k)] - 1));
        }
        std::printf(
            "branches split up to %d x %d: worst annulus %.4f in r 0.45-0.7, %.4f in "
            "0.85-0.9, %.4f in 0.9-1.5\n",
            max_branch_split, max_branch_split, w.under, w.rim, w.beyond);
        return w;
    };
    Worst whole = worst(1), split = worst(LightPassTuning{}.max_branch_split);
    EXPECT_GT(whole.under, 0.04);  // the kernels' spread, which the split removes
    EXPECT_GT(whole.beyond, 0.08);
    EXPECT_LT(split.under, 0.015);
    EXPECT_LT(split.beyond, 0.015);
    EXPECT_LT(split.rim, 0.055);  // the grazing rim's light: not met (the 1% goal)
}

}  // namespace
}  // namespace penumbra
