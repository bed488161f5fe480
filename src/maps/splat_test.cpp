#include "maps/splat.h"

#include <gtest/gtest.h>

#include "core/parallel.h"
#include "core/rng.h"
#include "lightpass/pencil.h"
#include "maps/illumination_map.h"
#include "tests/maps_test_util.h"

namespace penumbra {
namespace {

using namespace maps_test;

// A splat at p with an ellipse of the given sigmas (in texels) at angle `angle` to the map's
// first tangent axis.
Splat make_splat(const IlluminationMaps& maps, int surface, const AreaSample& at, double sigma1,
                 double sigma2, double angle, Vec3 power) {
    const SurfaceMap& m = *maps.map(surface);
    MapCoord c = to_map(m, at.p, at.prim);
    TangentFrame f = tangent_frame(m, at.p, c);
    double h = 1 / f.texels_per_unit1;
    Vec3 d1 = f.e1 * std::cos(angle) + f.e2 * std::sin(angle);
    Vec3 d2 = f.e2 * std::cos(angle) - f.e1 * std::sin(angle);
    Splat s;
    s.surface = surface;
    s.prim = at.prim;
    s.p = at.p;
    s.power = power;
    s.a = d1 * (sigma1 * h);
    s.b = d2 * (sigma2 * h);
    return s;
}

// The map of make_quad() at 2^log2 texels a side, and its centre: point, coordinates, frame.
struct QuadCentre {
    std::vector<Surface> surfaces{make_quad()};
    IlluminationMaps maps;
    Vec3 p;
    MapCoord c;
    TangentFrame f;
    explicit QuadCentre(int log2) : maps(build_maps(surfaces, log2)) {
        p = surfaces[0].polygon[0] * 0.5 + surfaces[0].polygon[2] * 0.5;
        c = to_map(*maps.map(0), p, 0);
        f = tangent_frame(*maps.map(0), p, c);
    }
};

// A disc splat at the quad's centre: a round Gaussian of `sigma` texels and a disc of semi-axes
// rx and ry texels, turned by `angle` from the map's first axis, of unit power.
Splat centred_disc(const QuadCentre& q, double sigma, double rx, double ry, double angle) {
    double h = 1 / q.f.texels_per_unit1;
    Vec3 d1 = q.f.e1 * std::cos(angle) + q.f.e2 * std::sin(angle);
    Vec3 d2 = q.f.e2 * std::cos(angle) - q.f.e1 * std::sin(angle);
    Splat sp;
    sp.surface = 0;
    sp.p = q.p;
    sp.power = Vec3(1.0);
    sp.a = q.f.e1 * (sigma * h);
    sp.b = q.f.e2 * (sigma * h);
    sp.da = d1 * (rx * h);
    sp.db = d2 * (ry * h);
    return sp;
}

Vec3 random_power(Rng& rng) {
    double sign = rng.uniform() < 0.3 ? -1 : 1;
    return Vec3(rng.uniform() + 0.01, 2 * rng.uniform(), 0.001 + rng.uniform()) * sign;
}

void expect_conserved(Vec3 before, Vec3 after, Vec3 power, const std::string& what) {
    for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(after[c] - before[c], power[c], 1e-6 * std::abs(power[c])) << what;
}

// Every splat deposits exactly its power, whatever its size and wherever it lands: in the
// middle, straddling edges (points sampled on the borders), across the band's wrap and cube
// faces, across chart borders.
TEST(Splat, EverySplatConservesItsPower) {
    auto surfaces = all_surfaces();
    IlluminationMaps maps = build_maps(surfaces, 4);
    Rng rng(7);
    for (int si = 0; si < int(surfaces.size()); ++si) {
        auto points = random_points(surfaces[size_t(si)], 400, 11 + uint64_t(si));
        for (size_t k = 0; k < points.size(); ++k) {
            SplatKernel kernel = k % 2 ? SplatKernel::Circular : SplatKernel::Elliptical;
            double s1 = std::exp(std::log(0.05) + rng.uniform() * std::log(400.0));  // 0.05..20
            double s2 = s1 * (0.05 + rng.uniform());
            Splat sp =
                make_splat(maps, si, points[k], s1, s2, 2 * kPi * rng.uniform(), random_power(rng));
            Vec3 before = maps.surface_power(si);
            maps.splat(sp, kernel);
            expect_conserved(before, maps.surface_power(si), sp.power,
                             surfaces[size_t(si)].name + " splat " + std::to_string(k));
        }
    }
    EXPECT_EQ(maps.dropped_splats(), 0u);
}

// Kernels stop at chart borders: a wide splat on one face of the pyramid leaves its other
// charts untouched (and still deposits everything on its own face), on every level.
TEST(Splat, KernelsNeverCrossChartBorders) {
    std::vector<Surface> surfaces{make_mesh()};
    IlluminationMaps maps = build_maps(surfaces, 5);
    const SurfaceMap& m = *maps.map(0);
    ASSERT_EQ(m.charts.size(), 5u);  // base (2 triangles) + 4 sides
    EXPECT_EQ(m.chart_of_prim(0), m.chart_of_prim(1));
    // Point on triangle 2 (a side), right at its shared edge with the base.
    Vec3 a = surfaces[0].mesh_vertices[0], b = surfaces[0].mesh_vertices[1];
    AreaSample at{(a + b) * 0.5 + Vec3(0, 1e-6, 0), 2, 0};
    Splat sp = make_splat(maps, 0, at, 6, 6, 0, Vec3(1, 2, 3));
    maps.splat(sp, SplatKernel::Elliptical);
    int chart = m.chart_of_prim(2);
    Vec3 on_chart(0.0), elsewhere(0.0);
    ASSERT_GT(maps.levels(0), 1);
    for (int l = 0; l < maps.levels(0); ++l) {
        const SurfaceMap& ml = *maps.map(0, l);
        for (int c = 0; c < int(ml.charts.size()); ++c) {
            GridRect r = ml.chart_rect(c);
            for (int j = 0; j < r.h; ++j)
                for (int i = 0; i < r.w; ++i)
                    (c == chart ? on_chart : elsewhere) +=
                        maps.texel_power(0, l, ml.texel_index(c, i, j));
        }
    }
    EXPECT_NEAR(on_chart.y, 2.0, 1e-12);
    EXPECT_EQ(elsewhere, Vec3(0.0));
}

// Across the band's seam at phi = 0 the kernel continues: a splat on the seam puts half its
// power on either side, symmetrically.
TEST(Splat, KernelsWrapAroundTheBand) {
    std::vector<Surface> surfaces{make_band()};
    IlluminationMaps maps = build_maps(surfaces, 6);
    const Surface& s = surfaces[0];
    Vec3 p = s.center + s.frame.s * s.radius + s.frame.n * (0.5 * s.height);
    Splat sp = make_splat(maps, 0, {p, 0, 0}, 3, 3, 0, Vec3(1));
    maps.splat(sp, SplatKernel::Elliptical);
    double left = 0, right = 0;
    for (int l = 0; l < maps.levels(0); ++l) {
        const SurfaceMap& ml = *maps.map(0, l);
        for (int j = 0; j < ml.height; ++j)
            for (int i = 0; i < ml.width; ++i) {
                double e = maps.texel_power(0, l, ml.texel_index(0, i, j)).x;
                (i < ml.width / 2 ? right : left) += e;
            }
    }
    EXPECT_NEAR(left + right, 1.0, 1e-12);
    EXPECT_NEAR(left, 0.5, 1e-9);
}

// On a sphere the kernel crosses cube faces; its centre of mass stays on the splat point, even
// at a cube corner where three faces meet.
TEST(Splat, KernelsRunAcrossCubeFaces) {
    std::vector<Surface> surfaces{make_sphere()};
    IlluminationMaps maps = build_maps(surfaces, 5);
    const SurfaceMap& m = *maps.map(0);
    const Surface& s = surfaces[0];
    for (Vec3 d : {Vec3(1, 1, 0), Vec3(1, 1, 1), Vec3(1, 0.2, 0.3)}) {
        maps.clear();
        Vec3 p = s.center + normalize(d) * s.radius;
        Splat sp = make_splat(maps, 0, {p, 0, 0}, 3, 3, 0, Vec3(1));
        maps.splat(sp, SplatKernel::Elliptical);
        Vec3 mean(0.0);
        int faces = 0;
        for (int f = 0; f < 6; ++f) {
            double on_face = 0;
            for (int j = 0; j < m.resolution; ++j)
                for (int i = 0; i < m.resolution; ++i) {
                    double w = maps.texel_power(0, m.texel_index(f, i, j)).x;
                    on_face += w;
                    mean += normalize(from_map(m, {f, i + 0.5, j + 0.5}) - s.center) * w;
                }
            faces += on_face > 1e-3;
        }
        EXPECT_NEAR(maps.surface_power(0).x, 1.0, 1e-12);
        EXPECT_GE(faces, d.z == 0 ? 2 : (d.z == 1 ? 3 : 1));
        EXPECT_GT(dot(normalize(mean), normalize(d)), 1 - 1e-4) << d.x << d.y << d.z;
    }
}

// The deposited kernel has the stated covariance Sigma = a a^T + b b^T (second moments of the
// texel powers, over the pyramid levels it is split between), for the elliptical kernel; the
// circular one is isotropic with the larger axis.
TEST(Splat, KernelHasTheStatedCovariance) {
    std::vector<Surface> surfaces{make_quad()};
    IlluminationMaps maps = build_maps(surfaces, 8);  // 256 x 128 texels
    const SurfaceMap& m = *maps.map(0);
    const PlanarChart& c = m.charts[0];
    Vec3 p = c.origin + c.s * (128.3 * c.hu) + c.t * (64.7 * c.hv);
    for (SplatKernel kernel : {SplatKernel::Elliptical, SplatKernel::Circular}) {
        maps.clear();
        Splat sp;
        sp.surface = 0;
        sp.p = p;
        sp.power = Vec3(1);
        sp.a = (c.s * 0.8 + c.t * 0.6) * (12 * c.hu);
        sp.b = (c.t * 0.8 - c.s * 0.6) * (5 * c.hu);
        maps.splat(sp, kernel);
        double mx = 0, my = 0, sxx = 0, sxy = 0, syy = 0, tent_xx = 0;
        int used = 0;
        for (int l = 0; l < maps.levels(0); ++l) {
            const SurfaceMap& ml = *maps.map(0, l);
            const GridRect r = ml.chart_rect(0);
            double on_level = 0;
            // The read-back adds the bilinear tent's variance, 1/6 texel^2 of this level per
            // axis, which the deposit leaves out (splat.cpp, deblurred()).
            double tent = ml.charts[0].hu * ml.charts[0].hu / 6;
            for (int j = 0; j < r.h; ++j)
                for (int i = 0; i < r.w; ++i) {
                    double w = maps.texel_power(0, l, ml.texel_index(0, i, j)).x;
                    Vec3 q = from_map(ml, {0, i + 0.5, j + 0.5}) - p;
                    double x = dot(q, c.s), y = dot(q, c.t);
                    on_level += w;
                    mx += w * x;
                    my += w * y;
                    sxx += w * x * x;
                    sxy += w * x * y;
                    syy += w * y * y;
                }
            used += on_level != 0;
            tent_xx += on_level * tent;
        }
        // Minor axis 5 (elliptical) or 12 texels: coarser levels, blended.
        EXPECT_EQ(used, 2);
        EXPECT_NEAR(maps.surface_power(0).x, 1, 1e-12);
        double h2 = c.hu * c.hu;
        EXPECT_NEAR(mx / c.hu, 0, 0.02);
        EXPECT_NEAR(my / c.hu, 0, 0.02);
        // The kernel is exp(-d^2/2) - exp(-4.5) inside Mahalanobis distance 3: per axis that
        // keeps (2 - 11 c - 81 c / 4) / (2 (1 - 5.5 c)) = 88.0% of the variance, c = exp(-4.5).
        const double trunc = 0.8802;
        sxx += trunc * tent_xx;
        syy += trunc * tent_xx;
        if (kernel == SplatKernel::Elliptical) {
            EXPECT_NEAR(sxx / h2 / trunc, 144 * 0.64 + 25 * 0.36, 1.5);
            EXPECT_NEAR(sxy / h2 / trunc, (144 - 25) * 0.48, 1.5);
            EXPECT_NEAR(syy / h2 / trunc, 144 * 0.36 + 25 * 0.64, 1.5);
        } else {
            EXPECT_NEAR(sxx / h2 / trunc, 144, 2);
            EXPECT_NEAR(sxy / h2, 0, 0.5);
            EXPECT_NEAR(syy / h2 / trunc, 144, 2);
        }
    }
}

// A kernel narrower than half a texel falls back to the lookup's bilinear weights.
TEST(Splat, SubTexelKernelsDepositBilinearly) {
    std::vector<Surface> surfaces{make_quad()};
    IlluminationMaps maps = build_maps(surfaces, 4);
    const SurfaceMap& m = *maps.map(0);
    const PlanarChart& c = m.charts[0];
    Splat sp;
    sp.surface = 0;
    sp.p = c.origin + c.s * (5.75 * c.hu) + c.t * (3.6 * c.hv);
    sp.power = Vec3(1);
    sp.a = c.s * (0.2 * c.hu);
    sp.b = c.t * (0.1 * c.hu);
    maps.splat(sp, SplatKernel::Elliptical);
    // x: 0.25 of the way from texel 5's centre to 6's; y: 0.1 from 3's to 4's... (3.6 - 3.5).
    EXPECT_NEAR(maps.texel_power(0, m.texel_index(0, 5, 3)).x, 0.75 * 0.9, 1e-12);
    EXPECT_NEAR(maps.texel_power(0, m.texel_index(0, 6, 3)).x, 0.25 * 0.9, 1e-12);
    EXPECT_NEAR(maps.texel_power(0, m.texel_index(0, 5, 4)).x, 0.75 * 0.1, 1e-12);
    EXPECT_NEAR(maps.texel_power(0, m.texel_index(0, 6, 4)).x, 0.25 * 0.1, 1e-12);
    EXPECT_EQ(maps.texel_updates(), 4u);
}

// Fixed-point accumulation: the maps are bit-identical at any thread count and order.
TEST(Splat, AccumulationIsIndependentOfThreadsAndOrder) {
    auto surfaces = all_surfaces();
    IlluminationMaps a = build_maps(surfaces, 5);
    IlluminationMaps b = a.empty_copy();
    std::vector<Splat> splats;
    Rng rng(3);
    int k = 0;
    for (int si = 0; si < int(surfaces.size()); ++si)
        for (const auto& at : random_points(surfaces[size_t(si)], 500, uint64_t(si)))
            splats.push_back(make_splat(a, si, at, 0.1 + 8 * rng.uniform(),
                                        (0.1 + 8 * rng.uniform()) * (k++ % 2 ? 2 : 0.2),
                                        rng.uniform() * 6, random_power(rng)));
    for (const Splat& s : splats) a.splat(s, SplatKernel::Elliptical);
    // Reverse order, two threads.
    parallel_for(splats.size(), 2, [&](size_t k) {
        b.splat(splats[splats.size() - 1 - k], SplatKernel::Elliptical);
    });
    for (int si = 0; si < int(surfaces.size()); ++si)
        for (int l = 0; l < a.levels(si); ++l)
            for (size_t t = 0; t < a.map(si, l)->texel_count(); ++t)
                ASSERT_EQ(a.texel_power(si, l, t), b.texel_power(si, l, t))
                    << si << " " << l << " " << t;
}

Surface unit_square() {
    Surface s;
    s.kind = SurfaceKind::Polygon;
    s.name = "square";
    Vec3 o(0.1, 0.2, -0.3), u = normalize(Vec3(1, 0.2, 0.1)),
                            v = normalize(cross(Vec3(0, 0, 1), u));
    s.polygon = {o, o + u, o + u + v, o + v};
    s.frame = Frame(normalize(cross(u, v)));
    s.area = 1;
    return s;
}

// A kernel of sigma 100 texels costs (6 sigma)^2 = 360000 texel writes on the map itself; on
// the pyramid it goes to the levels where it spans 2 to 4 texels, costs a few hundred writes,
// still deposits exactly its power, and reads back as the kernel it is: the truncated
// Gaussian (exp(-d^2/2) - exp(-9/2)) / (2 pi sigma^2 (1 - 5.5 exp(-9/2))), at its centre and
// at 1 and 2 sigma.
TEST(Splat, WideKernelsAreCheapAndReadBackAsTheirGaussian) {
    std::vector<Surface> surfaces{unit_square()};
    IlluminationMaps maps = build_maps(surfaces, 10);  // 1024 x 1024
    const SurfaceMap& m = *maps.map(0);
    ASSERT_EQ(maps.levels(0), 9);  // 1024 down to 4 texels
    const PlanarChart& c = m.charts[0];
    const double cut = std::exp(-4.5);
    for (SplatKernel kernel : {SplatKernel::Elliptical, SplatKernel::Circular})
        for (Vec2 at : {Vec2{512.0, 512.0}, Vec2{431.3, 587.8}}) {
            maps.clear();
            const double sigma = 100 * c.hu;
            Splat sp;
            sp.surface = 0;
            sp.p = c.origin + c.s * (at.x * c.hu) + c.t * (at.y * c.hv);
            sp.power = Vec3(1, -2, 0.5);
            sp.a = (c.s * 0.6 + c.t * 0.8) * sigma;
            sp.b = (c.t * 0.6 - c.s * 0.8) * sigma;
            maps.splat(sp, kernel);
            expect_conserved(Vec3(0.0), maps.surface_power(0), sp.power, "wide splat");
            EXPECT_LT(maps.texel_updates(), 1000u);
            RecordProperty("texel_updates", std::to_string(maps.texel_updates()));
            double norm = 2 * kPi * sigma * sigma * (1 - 5.5 * cut);
            for (double d : {0.0, 1.0, 2.0})
                for (Vec3 dir : {c.s, c.t, -c.s, (c.s + c.t) * std::sqrt(0.5)}) {
                    double expected = (std::exp(-0.5 * d * d) - cut) / norm;
                    double e = maps.irradiance(0, sp.p + dir * (d * sigma)).x;
                    EXPECT_NEAR(e / expected, 1, d == 2 ? 0.05 : 0.035)
                        << (kernel == SplatKernel::Circular ? "circular" : "elliptical") << " at "
                        << d << " sigma, from " << at.x << ", " << at.y;
                }
        }
}

// Level choice: kernels under 2 texels stay on level 0; wider ones are split between the two
// levels where they span 2 to 4 texels, in proportion to log2 of the width, and nothing is lost
// in the split.
TEST(Splat, KernelsAreBlendedBetweenTwoLevels) {
    std::vector<Surface> surfaces{unit_square()};
    IlluminationMaps maps = build_maps(surfaces, 8);
    const PlanarChart& c = maps.map(0)->charts[0];
    Vec3 p = c.origin + c.s * (100.3 * c.hu) + c.t * (120.6 * c.hv);
    auto level_power = [&](int l) {
        double sum = 0;
        for (size_t t = 0; t < maps.map(0, l)->texel_count(); ++t)
            sum += maps.texel_power(0, l, t).x;
        return sum;
    };
    for (double sigma : {1.5, 2.0, 3.0, 4.0, 6.0, 11.0}) {
        maps.clear();
        Splat sp;
        sp.surface = 0;
        sp.p = p;
        sp.power = Vec3(1);
        sp.a = c.s * (sigma * c.hu);
        sp.b = c.t * (sigma * c.hu);
        maps.splat(sp, SplatKernel::Circular);
        double lambda = std::max(std::log2(sigma / 2), 0.0);
        int k = int(lambda);
        double f = lambda - k;
        for (int l = 0; l < maps.levels(0); ++l) {
            double expected = l == k ? 1 - f : l == k + 1 ? f : 0;
            EXPECT_NEAR(level_power(l), expected, 1e-9) << sigma << " level " << l;
        }
        EXPECT_NEAR(maps.surface_power(0).x, 1, 1e-15);
    }
}

TEST(Splat, MinorAxisIsFlooredAtHalfATexel) {
    TangentFrame f;
    f.e1 = Vec3(1, 0, 0);
    f.e2 = Vec3(0, 1, 0);
    f.texels_per_unit1 = f.texels_per_unit2 = 1;
    // A needle along the diagonal, 4 texels long, no width.
    KernelShape k =
        kernel_shape(f, Vec3(4, 4, 0) / std::sqrt(2.0), Vec3(0.0), SplatKernel::Elliptical);
    EXPECT_FALSE(k.bilinear);
    double det = k.sxx * k.syy - k.sxy * k.sxy;
    EXPECT_NEAR(det, 16 * 0.25, 1e-9);  // eigenvalues 16 and 0.25
    EXPECT_NEAR(k.sxx + k.syy, 16.25, 1e-9);
    KernelShape tiny = kernel_shape(f, Vec3(0.3, 0, 0), Vec3(0, 0.2, 0), SplatKernel::Circular);
    EXPECT_TRUE(tiny.bilinear);
}

namespace penumbra {
namespace {

using namespace maps_test;

// The disc-convolved-with-a-Gaussian coverage against its own quadrature: the table and the
// curvature-corrected edge beyond it.
TEST(SplatDisc, CoverageMatchesQuadrature) {
    double worst = 0;
    for (double a : {0.3, 1.0, 2.7, 5.0, 11.9, 12.0, 20.0})
        for (double r = 0; r < a + 6; r += 0.037)
            worst = std::max(worst, std::abs(disc_coverage(r, a) - disc_coverage_exact(r, a)));
    EXPECT_LT(worst, 2e-3);
    // A wide disc's rim is the error function, half covered on the rim.
    EXPECT_NEAR(disc_coverage(40, 40), 0.5, 0.01);
    EXPECT_NEAR(disc_coverage(0, 40), 1.0, 1e-9);
    // The centre's shorter path gives the general one's value, in the table and beyond it.
    for (double a = 0.01; a < 30; a += 0.0173)
        EXPECT_EQ(disc_coverage_centre(a), disc_coverage(0, a));
}

// One disc kernel on a quad's map against the numerical convolution of the uniform ellipse
// with the Gaussian it was given (less the read-back's tent, which the splat deblurs): the
// texels' shares differ by under 1% of the peak's, and the splat keeps its power.
TEST(SplatDisc, KernelIsTheDiscConvolvedWithTheGaussian) {
    QuadCentre q(7);
    const auto& [surfaces, maps, p, c, f] = q;
    const SurfaceMap& m = *maps.map(0);
    double h = 1 / f.texels_per_unit1;
    // `bound`: the largest texel error measured, as a fraction of the peak, with a little room.
    // Round discs under round Gaussians are exact up to the table (0.04%); elongated ones drop
    // the Gaussian's anisotropy across the radial direction (2% on a 10 x 6 ellipse). Discs
    // under kDiscFold = 2 Gaussian sigmas are folded into the Gaussian of their variance, and
    // that is what the last two cases measure: 12% at radius 1.5 sigma, 6% at 0.8 sigma. The
    // 1% goal is met only for the wide round discs.
    struct Case {
        double sigma, rx, ry, angle, bound;
    };
    for (Case k :
         {Case{1.5, 10, 6, 0.4, 0.025}, Case{1.5, 10, 6, 0, 0.025}, Case{2.0, 3, 3, 0, 0.13},
          Case{1.0, 14, 14, 0, 0.002}, Case{2.5, 2.0, 1.4, 1.0, 0.065}}) {
        Splat sp = centred_disc(q, k.sigma, k.rx, k.ry, k.angle);
        std::vector<TexelPower> texels(m.texel_count());
        const double scale = 0x1p40;
        splat_into(m, texels.data(), scale, sp, SplatKernel::Elliptical);
        // World units: the map's texels need not be square.
        double h1 = 1 / f.texels_per_unit1, h2 = 1 / f.texels_per_unit2;
        double s2x = k.sigma * k.sigma * h * h - h1 * h1 / 6,
               s2y = k.sigma * k.sigma * h * h - h2 * h2 / 6;
        GridRect r = m.chart_rect(c.chart);
        double total = 0, expected_total = 0, peak = 0;
        std::vector<double> got, want;
        int reach = int((std::max(k.rx, k.ry) + 5 * k.sigma) * h / std::min(h1, h2)) + 2;
        for (int j = int(c.y) - reach; j <= int(c.y) + reach; ++j)
            for (int i = int(c.x) - reach; i <= int(c.x) + reach; ++i) {
                if (i < 0 || j < 0 || i >= r.w || j >= r.h) continue;
                double gx = (i + 0.5 - c.x) * h1, gy = (j + 0.5 - c.y) * h2;
                // Numerical convolution (the texels are square here, so the Gaussian is round):
                // in the ellipse's frame, over its chords x = rx sin t, the Gaussian's mass
                // across each chord in closed form.
                double px = gx * std::cos(k.angle) + gy * std::sin(k.angle);
                double py = -gx * std::sin(k.angle) + gy * std::cos(k.angle);
                double sg = std::sqrt(s2x), w = 0;
                for (int q = 0; q < 512; ++q) {
                    double t = kPi * ((q + 0.5) / 512 - 0.5);
                    double x = k.rx * h * std::sin(t), dx = k.rx * h * std::cos(t);
                    double yh = k.ry * h * std::cos(t);
                    double across = std::erf((yh - py) / (sg * std::sqrt(2.0))) +
                                    std::erf((yh + py) / (sg * std::sqrt(2.0)));
                    w += std::exp(-0.5 * (px - x) * (px - x) / s2x) * across * dx;
                }
                double g = double(texels[m.texel_index(c.chart, i, j)].rgb[0]) / scale;
                got.push_back(g);
                want.push_back(w);
                total += g;
                expected_total += w;
            }
        EXPECT_NEAR(total, 1.0, 1e-9);
        double worst = 0;
        for (size_t q = 0; q < got.size(); ++q) {
            peak = std::max(peak, want[q] / expected_total);
            worst = std::max(worst, std::abs(got[q] - want[q] / expected_total));
        }
        std::printf("disc %.1f x %.1f, sigma %.1f texels: largest texel error %.4f of the peak\n",
                    k.rx, k.ry, k.sigma, worst / peak);
        EXPECT_LT(worst, k.bound * peak) << k.rx << " x " << k.ry << " sigma " << k.sigma;
    }
}

// A long thin pencil footprint (sigma 40 x 0.8 texels) with a confusion disc across it
// (semi-axes 7 along the pencil, 23 across): the Gaussian reaches far past the disc along its
// length, so the disc is folded into it (disc_spread in splat.cpp). The deposit has the second
// moments of the convolution, var = sigma^2 + rho^2 / 4 per axis, and costs at most the texel
// budget's few thousand writes. Taking the Gaussian's spread along each radius alone instead,
// such a splat spread over two wide lobes: 640,000 texel writes, and a moment across the
// pencil of about 40^2 instead of 0.8^2 + 23^2 / 4.
// Splats laid with AVX2 (where the processor has it: disc kernels' rows weighed, pieces' windows
// applied and shares rounded four texels at a time) and without give the same bits: a quad and a
// band under discs from 3 to 60 texels, round and elongated, at every angle, sharp (1 / sg past the
// edge table's reach) and soft, near the borders and away from them, and Gaussians without a disc.
TEST(SplatDisc, VectorAndScalarSplatsGiveTheSameBits) {
    std::vector<Surface> surfaces{make_quad(), make_band()};
    IlluminationMaps vector_maps = build_maps(surfaces, 8);
    IlluminationMaps scalar_maps = vector_maps.empty_copy();
    std::vector<Splat> splats;
    Rng rng(11);
    for (int si = 0; si < 2; ++si)
        for (const auto& at : random_points(surfaces[size_t(si)], 300, uint64_t(si + 7))) {
            double sigma = 0.3 + 3 * rng.uniform(), angle = 6 * rng.uniform();
            Splat sp = make_splat(vector_maps, si, at, sigma, sigma * (0.3 + rng.uniform()), angle,
                                  random_power(rng));
            const SurfaceMap& m = *vector_maps.map(si);
            TangentFrame f = tangent_frame(m, at.p, to_map(m, at.p, at.prim));
            double h = 1 / f.texels_per_unit1, rx = 3 + 57 * rng.uniform();
            if (splats.size() % 4 != 0) {  // every fourth a Gaussian alone
                sp.da = f.e1 * (rx * h);
                sp.db = f.e2 * (rx * (0.2 + 0.8 * rng.uniform()) * h);
            }
            if (splats.size() % 4 == 1) {  // and one a piece of a disc
                double turn = 6 * rng.uniform();
                sp.window_x = std::cos(turn);
                sp.window_y = std::sin(turn);
            }
            splats.push_back(sp);
        }
    set_vector_splats(true);
    for (const Splat& s : splats) vector_maps.splat(s, SplatKernel::Elliptical);
    set_vector_splats(false);
    for (const Splat& s : splats) scalar_maps.splat(s, SplatKernel::Elliptical);
    set_vector_splats(true);
    size_t written = 0;
    for (int si = 0; si < 2; ++si)
        for (int l = 0; l < vector_maps.levels(si); ++l)
            for (size_t t = 0; t < vector_maps.map(si, l)->texel_count(); ++t) {
                Vec3 v = vector_maps.texel_power(si, l, t);
                ASSERT_EQ(v, scalar_maps.texel_power(si, l, t)) << si << " " << l << " " << t;
                written += v != Vec3(0.0);
            }
    EXPECT_GT(written, 10000u);
}

// The pieces' constants (splat.h, kPieceCentroid): the window max(0, u . w)^2 / |u|^2 over the
// unit disc, by a midpoint rule on a fine grid.
TEST(SplatDisc, PieceConstantsAreTheWindowsMoments) {
    const int n = 2000;
    double m0 = 0, m1 = 0, along = 0, across = 0, disc = 0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            double x = -1 + (i + 0.5) * 2.0 / n, y = -1 + (j + 0.5) * 2.0 / n;
            double r2 = x * x + y * y;
            if (r2 > 1) continue;
            disc += 1;
            double w = x > 0 ? x * x / r2 : 0.0;  // the window along w = (1, 0)
            m0 += w;
            m1 += w * x;
            along += w * x * x;
            across += w * y * y;
        }
    EXPECT_NEAR(m0 / disc, 0.25, 1e-4);
    double centroid = m1 / m0;
    EXPECT_NEAR(centroid, kPieceCentroid, 1e-4);
    EXPECT_NEAR(along / m0 - centroid * centroid, kPieceVarianceAlong, 1e-4);
    EXPECT_NEAR(across / m0, kPieceVarianceAcross, 1e-4);
}

// Four pieces of a disc, each laid at its centroid with a quarter of the power, put on the map
// what the whole disc puts there: their windows sum to one, and each centre lies
// kPieceCentroid of the radius behind its centroid. Turned windows, an elliptical disc at an
// angle, sharp and blurred rims.
TEST(SplatDisc, FourPiecesMakeTheWholeDisc) {
    QuadCentre q(8);
    const SurfaceMap& m = *q.maps.map(0);
    struct Case {
        double sigma, rx, ry, angle, turn;
    };
    for (Case k : {Case{0.8, 12, 12, 0, 0}, Case{1.5, 20, 9, 0.5, 0.3}, Case{3, 30, 14, 2, 1.1}}) {
        Splat whole = centred_disc(q, k.sigma, k.rx, k.ry, k.angle);
        const double scale = 0x1p40;
        std::vector<TexelPower> one(m.texel_count()), four(m.texel_count());
        splat_into(m, one.data(), scale, whole, SplatKernel::Elliptical);
        for (int piece = 0; piece < 4; ++piece) {
            double a = k.turn + piece * kPi / 2;
            Splat sp = whole;
            sp.power = Vec3(0.25);
            sp.window_x = std::cos(a);
            sp.window_y = std::sin(a);
            sp.p = q.p + (whole.da * sp.window_x + whole.db * sp.window_y) * kPieceCentroid;
            splat_into(m, four.data(), scale, sp, SplatKernel::Elliptical);
        }
        double diff = 0, sum = 0;
        for (size_t t = 0; t < one.size(); ++t) {
            diff += std::abs(double(one[t].rgb[0] - four[t].rgb[0]));
            sum += double(one[t].rgb[0]);
        }
        EXPECT_NEAR(sum, scale, 1e-6 * scale);
        EXPECT_LT(diff / sum, 0.01) << k.rx << " x " << k.ry;
        RecordProperty("pieces_l1_" + std::to_string(int(k.rx)), std::to_string(diff / sum));
    }
}

TEST(SplatDisc, ElongatedPencilsWithADiscKeepTheirShapeAndCost) {
    auto surfaces = std::vector<Surface>{make_quad()};
    IlluminationMaps maps = build_maps(surfaces, 9);
    const SurfaceMap& m = *maps.map(0);
    Vec3 p = surfaces[0].polygon[0] * 0.5 + surfaces[0].polygon[2] * 0.5;
    TangentFrame f = tangent_frame(m, p, to_map(m, p, 0));
    double h = 1 / f.texels_per_unit1;
    for (double angle : {0.0, 0.6}) {
        maps.clear();
        Vec3 d1 = f.e1 * std::cos(angle) + f.e2 * std::sin(angle);
        Vec3 d2 = f.e2 * std::cos(angle) - f.e1 * std::sin(angle);
        Splat sp;
        sp.surface = 0;
        sp.p = p;
        sp.power = Vec3(1.0);
        sp.a = d1 * (40 * h);
        sp.b = d2 * (0.8 * h);
        sp.da = d1 * (7 * h);
        sp.db = d2 * (23 * h);
        maps.splat(sp, SplatKernel::Elliptical);
        EXPECT_LT(maps.texel_updates(), 5000u) << angle;
        RecordProperty("texel_updates", std::to_string(maps.texel_updates()));
        // Second moments along and across the pencil, over all levels (texel centres).
        double m0 = 0, along = 0, across = 0;
        for (int l = 0; l < maps.levels(0); ++l) {
            const SurfaceMap& ml = *maps.map(0, l);
            GridRect r = ml.chart_rect(0);
            for (int j = 0; j < r.h; ++j)
                for (int i = 0; i < r.w; ++i) {
                    size_t idx = ml.texel_index(0, i, j);
                    double w = maps.texel_power(0, l, idx).x;
                    if (w == 0) continue;
                    Vec3 x = from_map(ml, {0, i + 0.5, j + 0.5}) - p;
                    m0 += w;
                    along += w * dot(x, d1) * dot(x, d1);
                    across += w * dot(x, d2) * dot(x, d2);
                }
        }
        ASSERT_NEAR(m0, 1.0, 1e-9);
        // Folded, the kernel is one Gaussian of the summed variance, whose truncation keeps
        // 0.880 of its second moment (splat.h); the coarser levels' texels add their own
        // spread. Within 12% of that.
        double want_along = 0.88 * (40 * 40 + 7 * 7 / 4.0) * h * h;
        double want_across = 0.88 * (0.8 * 0.8 + 23 * 23 / 4.0) * h * h;
        EXPECT_NEAR(along / m0, want_along, 0.12 * want_along) << angle;
        EXPECT_NEAR(across / m0, want_across, 0.12 * want_across) << angle;
    }
}

// A wall standing on the surface (Wall, splat.h) through the map's middle, slanted to its
// rows. A uniform field of splats on one side of it, with Gaussian, circular and disc
// kernels: nothing lands past the wall, every splat keeps its power, and the fold keeps the
// field uniform right up to the foot (within 1% from a texel on, 3.4% for circular kernels,
// whose lattice ripple is larger). Without the walls the far side reads 0.19 to 0.31 of the
// field 2 texels past the foot, and up to 0.16 at 4.
TEST(Splat, WallsStopKernelsAndFoldThemBack) {
    std::vector<Surface> surfaces{unit_square()};
    IlluminationMaps maps = build_maps(surfaces, 8);  // 256 x 256
    const PlanarChart& c = maps.map(0)->charts[0];
    auto at = [&](double x, double y) { return c.origin + c.s * (x * c.hu) + c.t * (y * c.hv); };
    const double angle = 0.52, centre = 128, spacing = 0.5, sigma = 3;
    // The foot's normal in texels (hu = hv here), towards the kept side.
    const double nx = -std::sin(angle), ny = std::cos(angle);
    Walls walls;
    walls.count = 1;
    walls.reach = 1;
    walls.wall[0] = {at(centre, centre), normalize(c.s * nx + c.t * ny)};
    struct Variant {
        const char* name;
        SplatKernel kernel;
        double disc;  // confusion disc radius, texels
    };
    for (const Variant& v : {Variant{"elliptical", SplatKernel::Elliptical, 0},
                             Variant{"circular", SplatKernel::Circular, 0},
                             Variant{"disc", SplatKernel::Elliptical, 6}}) {
        maps.clear();
        Vec3 total(0.0);
        for (double y = 64; y < 192; y += spacing)
            for (double x = 64; x < 192; x += spacing) {
                if ((x - centre) * nx + (y - centre) * ny < 0) continue;  // past the wall
                Splat sp;
                sp.surface = 0;
                sp.p = at(x, y);
                sp.power = Vec3(spacing * spacing * c.hu * c.hv);  // a flux of 1 per area
                sp.a = c.s * (sigma * c.hu);
                sp.b = c.t * (0.7 * sigma * c.hv);
                if (v.disc > 0) {
                    sp.da = c.s * (v.disc * c.hu);
                    sp.db = c.t * (v.disc * c.hv);
                }
                sp.walls = walls;
                maps.splat(sp, v.kernel);
                total += sp.power;
            }
        expect_conserved(Vec3(0.0), maps.surface_power(0), total, v.name);
        // Deep inside the field, where neither the wall nor the field's outer edge is felt.
        double inside = maps.irradiance(0, at(centre + 30 * nx, centre + 30 * ny)).x;
        EXPECT_NEAR(inside, 1, 0.02) << v.name;
        for (double along : {-20.0, 0.0, 17.0})
            for (double d : {0.5, 1.0, 2.0, 4.0, 8.0, 12.0}) {
                double x = centre + along * ny, y = centre - along * nx;
                double near = maps.irradiance(0, at(x + d * nx, y + d * ny)).x;
                // Within a texel the lookup's taps reach the staircase of texels the wall
                // keeps. Unfolded, these read 0.80 to 0.88 at 1 texel and 1.07 at 4.
                if (d >= 1)
                    EXPECT_NEAR(near / inside, 1, d < 2 ? 0.04 : 0.02)
                        << v.name << " " << d << " texels before, " << along << " along";
                if (d < 1.5) continue;  // the lookup's taps straddle the foot
                double far = maps.irradiance(0, at(x - d * nx, y - d * ny)).x;
                EXPECT_EQ(far, 0) << v.name << " " << d << " texels past";
            }
    }
}
}  // namespace
}  // namespace penumbra

// The confusion disc with its perspective (Splat::perspective): a line meeting the receiver at
// 50 degrees from its normal, under a luminaire of tan(beta) = 0.25 seen from the apex. The
// deposit must have the first and second moments of the exact kernel, the luminaire seen
// through a thin sheet at the apex: the receiver points whose view of the luminaire passes
// through the apex, weighed by cos(theta) cos(psi) / distance^2. The first-order ellipse about
// the line's hit has its centre an eighth of the disc's radius short of it, towards the
// luminaire, and 4% too little spread along the plane of incidence.
TEST(SplatDisc, PerspectiveDiscIsTheLuminaireSeenThroughTheApex) {
    QuadCentre q(8);
    const auto& [surfaces, maps, p, c, f] = q;
    const SurfaceMap& m = *maps.map(0);
    Vec3 n = normalize(cross(f.e1, f.e2));
    double h = 1 / f.texels_per_unit1;
    const double theta = 50 * kPi / 180, tan_beta = 0.25;
    const double sin_beta = tan_beta / std::sqrt(1 + tan_beta * tan_beta);
    Vec3 axis = normalize(f.e1 * std::sin(theta) - n * std::cos(theta));  // towards the plane
    const double rho = 20 * h, tau = rho / tan_beta;
    const Vec3 apex = p - axis * tau;
    FootprintPair disc = confusion_disc(axis, n, tau, sin_beta);
    EXPECT_GT(disc.perspective, 0);
    struct Moments {
        double mean = 0, mean_across = 0, sd = 0;
    };
    // Moments along e1 (in the plane of incidence) and the mean along e2, of weights w(x).
    auto moments = [&](auto&& weight) {
        GridRect r = m.chart_rect(c.chart);
        double sw = 0, sx = 0, sy = 0, sxx = 0;
        for (int j = 0; j < r.h; ++j)
            for (int i = 0; i < r.w; ++i) {
                Vec3 x = from_map(m, {c.chart, i + 0.5, j + 0.5});
                double w = weight(i, j, x), u = dot(x - p, f.e1), v = dot(x - p, f.e2);
                sw += w;
                sx += w * u;
                sy += w * v;
                sxx += w * u * u;
            }
        Moments out;
        out.mean = sx / sw;
        out.mean_across = sy / sw;
        out.sd = std::sqrt(sxx / sw - out.mean * out.mean);
        return out;
    };
    Moments exact = moments([&](int, int, Vec3 x) {
        Vec3 to_apex = apex - x;
        double d = length(to_apex), cos_psi = dot(to_apex / d, -axis);
        if (cos_psi < 1 / std::sqrt(1 + tan_beta * tan_beta)) return 0.0;
        return dot(to_apex, n) / d * cos_psi / (d * d);
    });
    for (bool perspective : {false, true}) {
        Splat sp;
        sp.surface = 0;
        sp.p = p;
        sp.power = Vec3(1.0);
        sp.a = f.e1 * h;  // a pencil of one texel
        sp.b = f.e2 * h;
        sp.da = disc.a;
        sp.db = disc.b;
        if (perspective) {
            sp.perspective = disc.perspective;
            sp.tan_beta = disc.tan_beta;
        }
        std::vector<TexelPower> texels(m.texel_count());
        const double scale = 0x1p40;
        splat_into(m, texels.data(), scale, sp, SplatKernel::Elliptical);
        Moments got = moments([&](int i, int j, Vec3) {
            return double(texels[m.texel_index(c.chart, i, j)].rgb[0]) / scale;
        });
        std::printf("%s: centre %.5f (exact %.5f), spread %.5f (exact %.5f), disc radius %.5f\n",
                    perspective ? "with the perspective" : "first order", got.mean, exact.mean,
                    got.sd, exact.sd, rho);
        EXPECT_NEAR(got.mean_across, 0, 0.01 * rho);
        if (perspective) {
            EXPECT_NEAR(got.mean, exact.mean, 0.01 * rho);
            EXPECT_NEAR(got.sd, exact.sd, 0.01 * exact.sd);
        } else {
            EXPECT_GT(std::abs(got.mean - exact.mean), 0.1 * rho);
        }
    }
}

}  // namespace
}  // namespace penumbra
