#include "maps/illumination_map.h"

#include <gtest/gtest.h>

#include "core/rng.h"
#include "tests/maps_test_util.h"

namespace penumbra {
namespace {

using namespace maps_test;

// A uniform flux (power proportional to area, placed by a sampling that knows nothing of the
// maps' parameterisations) reads back as uniform irradiance everywhere on every shape,
// right up to the borders, partially covered polygon texels, band seam and cube edges
// included. Point deposits (sub-texel kernels) so that nothing but the area accounting and
// the lookup is under test.
TEST(IlluminationMaps, UniformFluxReadsBackUniform) {
    auto surfaces = all_surfaces();
    IlluminationMaps maps = build_maps(surfaces, 4);
    for (int si = 0; si < int(surfaces.size()); ++si) {
        const Surface& s = surfaces[size_t(si)];
        for (const AreaSample& at : area_samples(s, 700)) {
            Splat sp;
            sp.surface = si;
            sp.prim = at.prim;
            sp.p = at.p;
            sp.power = Vec3(at.area);  // irradiance 1
            maps.splat(sp, SplatKernel::Elliptical);
        }
        EXPECT_NEAR(maps.surface_power(si).x, s.area, 1e-9 * s.area);
        double worst = 0;
        for (const AreaSample& at : random_points(s, 4000, 17)) {
            Vec3 e = maps.irradiance(si, at.p, at.prim);
            worst = std::max(worst, std::abs(e.x - 1));
        }
        EXPECT_LT(worst, 0.005) << s.name;
        RecordProperty("worst_" + s.name, std::to_string(worst));
    }
    EXPECT_EQ(maps.dropped_splats(), 0u);
}

// The same on every coarser level of the pyramids: each level is a complete map, and a flux
// deposited on it reads back uniform through the summed lookup (the other levels empty).
TEST(IlluminationMaps, UniformFluxReadsBackUniformOnEveryLevel) {
    auto surfaces = all_surfaces();
    IlluminationMaps maps = build_maps(surfaces, 5);
    for (int si = 0; si < int(surfaces.size()); ++si) {
        const Surface& s = surfaces[size_t(si)];
        ASSERT_GE(maps.levels(si), s.kind == SurfaceKind::Mesh ? 2 : 3) << s.name;
        for (int level = 1; level < maps.levels(si); ++level) {
            maps.clear();
            for (const AreaSample& at : area_samples(s, 400)) {
                Splat sp;
                sp.surface = si;
                sp.prim = at.prim;
                sp.p = at.p;
                sp.power = Vec3(at.area);
                maps.splat_at_level(sp, SplatKernel::Elliptical, level);
            }
            EXPECT_NEAR(maps.surface_power(si).x, s.area, 1e-9 * s.area);
            double worst = 0;
            for (const AreaSample& at : random_points(s, 2000, 17)) {
                EXPECT_EQ(maps.level_irradiance(si, 0, at.p, at.prim), Vec3(0.0));
                worst = std::max(worst, std::abs(maps.irradiance(si, at.p, at.prim).x - 1));
            }
            EXPECT_LT(worst, 0.005) << s.name << " level " << level;
        }
    }
    EXPECT_EQ(maps.dropped_splats(), 0u);
}

// A uniform field of splats of mixed sizes, sigma 2 to 14 texels, so that it lands on levels 0
// to 3 and is split between neighbouring ones, reads back uniform: on the quad, the band and
// the sphere everywhere, on the disc away from the rim the widest kernels reach (the rim is
// not straight), on the pyramid's base square (right-angled corners). (Narrower kernels would test
// the sample lattice more than the maps: at 10 samples per texel sigma = 0.7 splats ripple by 2%.)
TEST(IlluminationMaps, MixedFineAndCoarseSplatsReadBackUniform) {
    auto surfaces = all_surfaces();
    IlluminationMaps maps = build_maps(surfaces, 7);
    const std::vector<double> sigmas{2.0, 3.5, 7.0, 14.0};
    std::vector<int> levels_used(surfaces.size(), 0);
    for (int si = 0; si < int(surfaces.size()); ++si) {
        const Surface& s = surfaces[size_t(si)];
        if (s.name == "triangle") continue;  // too small for the margin of the widest kernels
        const SurfaceMap& m = *maps.map(si);
        double h = map_extent(s) / m.resolution;
        auto samples = area_samples(s, 150);
        for (size_t k = 0; k < sigmas.size(); ++k)
            for (const AreaSample& at : samples) {
                double aspect = s.kind == SurfaceKind::Sphere ? 1.0 : 0.8;
                Splat sp = tangent_splat(m, si, at, Vec3(at.area / double(sigmas.size())),
                                         sigmas[k] * h, sigmas[k] * h * aspect);
                maps.splat(sp, k % 2 ? SplatKernel::Circular : SplatKernel::Elliptical);
            }
        EXPECT_NEAR(maps.surface_power(si).x, s.area, 1e-9 * s.area);
        for (int l = 0; l < maps.levels(si); ++l) {
            double on_level = 0;
            for (size_t t = 0; t < maps.map(si, l)->texel_count(); ++t)
                on_level += maps.texel_power(si, l, t).x;
            levels_used[size_t(si)] += on_level > 1e-3 * s.area;
        }
        EXPECT_GE(levels_used[size_t(si)], s.kind == SurfaceKind::Mesh ? 2 : 4) << s.name;
        double margin = (3 * sigmas.back() + 1.5) * h, worst = 0;
        int tested = 0;
        for (const AreaSample& at : random_points(s, 3000, 29)) {
            bool inside = true;
            switch (s.kind) {
                case SurfaceKind::Disc:
                    inside = length(at.p - s.center) < s.radius - margin;
                    break;
                case SurfaceKind::Mesh:
                    inside = at.prim < 2;  // the base square: right-angled corners only
                    break;
                default:
                    break;
            }
            if (!inside) continue;
            ++tested;
            worst = std::max(worst, std::abs(maps.irradiance(si, at.p, at.prim).x - 1));
        }
        RecordProperty("worst_" + s.name, std::to_string(worst));
        EXPECT_GT(tested, 30) << s.name;
        EXPECT_LT(worst, 0.01) << s.name;
    }
}

// Folding the pyramids (for the eye pass) keeps what a lookup reads. Splats of mixed sizes and
// positions, on levels 0 to 3 of every kind of map, with a non-uniform power so that the field
// has structure at every scale: at level-0 texel centres the folded map is the level sum (up
// to float rounding), and at random points it differs only by the interpolation of the coarse
// levels inside a fine texel. A fold that dropped a level, misplaced one by a texel or lost a
// chart's edge would be off by the level's share, several percent.
TEST(IlluminationMaps, FoldedMapsReadWhatTheLevelsSum) {
    auto surfaces = all_surfaces();
    IlluminationMaps maps = build_maps(surfaces, 7);
    const std::vector<double> sigmas{0.3, 2.0, 3.5, 7.0, 14.0};
    for (int si = 0; si < int(surfaces.size()); ++si) {
        const Surface& s = surfaces[size_t(si)];
        const SurfaceMap& m = *maps.map(si);
        double h = map_extent(s) / m.resolution;
        auto samples = area_samples(s, 120);
        for (size_t k = 0; k < sigmas.size(); ++k)
            for (size_t q = 0; q < samples.size(); ++q) {
                const AreaSample& at = samples[q];
                Vec3 power(at.area * (1 + 0.9 * std::sin(0.37 * double(q * (k + 1)))),
                           at.area * double(k + 1), at.area * (q % 3));
                maps.splat(tangent_splat(m, si, at, power, sigmas[k] * h, sigmas[k] * h * 0.7),
                           SplatKernel::Elliptical);
            }
    }
    auto points = [&](int si) { return random_points(surfaces[size_t(si)], 1500, 41); };
    std::vector<std::vector<Vec3>> before(surfaces.size());
    for (int si = 0; si < int(surfaces.size()); ++si)
        for (const AreaSample& at : points(si))
            before[size_t(si)].push_back(maps.irradiance(si, at.p, at.prim));
    std::vector<MapImage> level_sum = maps.images();
    maps.fold();
    ASSERT_TRUE(maps.is_folded());
    for (int si = 0; si < int(surfaces.size()); ++si) {
        const Surface& s = surfaces[size_t(si)];
        double peak = 0;
        for (const Vec3& e : before[size_t(si)]) peak = std::max(peak, max_component(e));
        ASSERT_GT(peak, 0) << s.name;
        double worst = 0;
        auto pts = points(si);
        for (size_t k = 0; k < pts.size(); ++k) {
            Vec3 d = maps.irradiance(si, pts[k].p, pts[k].prim) - before[size_t(si)][k];
            worst = std::max({worst, std::abs(d.x), std::abs(d.y), std::abs(d.z)});
        }
        RecordProperty("folded_worst_" + s.name, std::to_string(worst / peak));
        EXPECT_LT(worst, 2e-3 * peak) << s.name;
    }
    // At level-0 texel centres, the images (drawn from the levels before the fold) and the
    // folded texels agree to float precision.
    std::vector<MapImage> folded = maps.images(
        [&](int surface, Vec3 p, int prim, Vec3) { return maps.irradiance(surface, p, prim); });
    ASSERT_EQ(folded.size(), level_sum.size());
    for (size_t k = 0; k < folded.size(); ++k) {
        const Image& a = level_sum[k].irradiance;
        const Image& b = folded[k].irradiance;
        double worst = 0, peak = 0;
        for (size_t t = 0; t < a.pixels.size(); ++t) {
            peak = std::max(peak, max_component(a.pixels[t]));
            worst = std::max(worst, max_abs_component(a.pixels[t] - b.pixels[t]));
        }
        EXPECT_LT(worst, 1e-5 * peak) << level_sum[k].name;
    }
    // Splatting again needs a new fold: clear() drops it.
    maps.clear();
    EXPECT_FALSE(maps.is_folded());
}

// A fold keeps the finest level written: kernels that reached only level 2 and coarser fold
// there, and read back as their level sum. And a set folded with a support (the ratio form's U
// with its O) reads the same as without it wherever the support is non-zero, and zero away
// from it.
TEST(IlluminationMaps, FoldsKeepTheFinestLevelWrittenAndFollowTheirSupport) {
    auto surfaces = all_surfaces();
    IlluminationMaps wide = build_maps(surfaces, 7);
    IlluminationMaps local = wide.empty_copy(), plain = wide.empty_copy();
    for (int si = 0; si < int(surfaces.size()); ++si) {
        const Surface& s = surfaces[size_t(si)];
        const SurfaceMap& m = *wide.map(si);
        double h = map_extent(s) / m.resolution;
        auto samples = area_samples(s, 150);
        for (size_t q = 0; q < samples.size(); ++q) {
            const AreaSample& at = samples[q];
            Splat sp = tangent_splat(
                m, si, at, Vec3(at.area * (1 + 0.5 * std::cos(0.21 * double(q)))), 12 * h, 9 * h);
            wide.splat(sp, SplatKernel::Elliptical);
            plain.splat(sp, SplatKernel::Elliptical);
            // A few point deposits, so that the set folds on level 0 as its support does.
            if (q % 10 == 5) {
                Splat point = sp;
                point.a = point.b = Vec3(0.0);
                point.power *= 0.01;
                wide.splat(point, SplatKernel::Elliptical);
            }
            // The support: narrow kernels in a patch around one sample.
            if (length(at.p - samples[samples.size() / 3].p) < 0.2 * map_extent(s) && q % 7 == 0) {
                local.splat(tangent_splat(m, si, at, sp.power, 1.5 * h, 1.5 * h),
                            SplatKernel::Elliptical);
            }
        }
    }
    std::vector<std::vector<Vec3>> before(surfaces.size()), before_plain(surfaces.size());
    auto points = [&](int si) { return random_points(surfaces[size_t(si)], 1500, 43); };
    for (int si = 0; si < int(surfaces.size()); ++si)
        for (const AreaSample& at : points(si)) {
            before[size_t(si)].push_back(wide.irradiance(si, at.p, at.prim));
            before_plain[size_t(si)].push_back(plain.irradiance(si, at.p, at.prim));
        }
    local.fold();
    wide.fold(&local);
    plain.fold();
    for (int si = 0; si < int(surfaces.size()); ++si) {
        const Surface& s = surfaces[size_t(si)];
        for (int l = 0; l < 2; ++l)
            for (size_t t = 0; t < plain.map(si, l)->texel_count(); ++t)
                ASSERT_EQ(plain.texel_power(si, l, t), Vec3(0.0)) << s.name;
        double peak = 0, worst_plain = 0, worst_support = 0;
        int in_support = 0, outside = 0;
        auto pts = points(si);
        for (size_t k = 0; k < pts.size(); ++k) {
            Vec3 b = before[size_t(si)][k];
            peak = std::max(peak, b.x);
            worst_plain = std::max(worst_plain,
                                   max_abs_component(plain.irradiance(si, pts[k].p, pts[k].prim) -
                                                     before_plain[size_t(si)][k]));
            Vec3 w = wide.irradiance(si, pts[k].p, pts[k].prim);
            if (local.irradiance(si, pts[k].p, pts[k].prim).x != 0) {
                ++in_support;
                worst_support = std::max(worst_support, max_abs_component(w - b));
            } else if (w.x == 0) {
                ++outside;
            }
        }
        ASSERT_GT(peak, 0) << s.name;
        // Folded onto level 2, a kernel of sigma 9 texels there is one of 1.1 to 1.5 texels
        // on level 3, and level 3's interpolant bends inside level 2's texels: 0.46% of the
        // peak on the pyramid's base chart, whose levels' grids do not nest (gutters), and
        // under 0.2% elsewhere.
        EXPECT_LT(worst_plain, (s.kind == SurfaceKind::Mesh ? 6e-3 : 2e-3) * peak) << s.name;
        EXPECT_LT(worst_support, 2e-3 * peak) << s.name;
        EXPECT_GT(in_support, 30) << s.name;
        EXPECT_GT(outside, 30) << s.name;  // away from the support nothing was kept
    }
}

// A field linear across a coarse level's grid folds exactly, right up to the grid's edges. The
// interpolant of a linear field is linear between texel centres, and past the outermost centres
// the renormalised taps carry the edge values flat to the edge: it bends only on the lines
// through those centres. The fold flags the fine texels whose lookups straddle such a line (they
// sum the levels) and reads the rest from the folded samples, which are exact there. A fold that
// flagged too little reads the bend as a straight line through it (off by up to a quarter of
// the slope over a fine texel: 2e-3 to 5e-3 of the peak here); one that flagged every texel near
// an edge reads the same values, by the slow path, and is caught only by the benchmarks.
TEST(IlluminationMaps, LinearFieldOnACoarseLevelFoldsExactlyUpToTheEdges) {
    std::vector<Surface> surfaces{make_quad(), make_disc(), make_band()};
    IlluminationMaps maps = build_maps(surfaces, 6);
    const int level = 2;
    for (int si = 0; si < int(surfaces.size()); ++si) {
        const SurfaceMap& m = *maps.map(si, level);
        ASSERT_LE(m.charts.size(), 1u);
        GridRect r = m.chart_rect(0);
        // Round the band the field must stay periodic: a ramp along its axis only.
        const double ax = surfaces[size_t(si)].kind == SurfaceKind::CylinderBand ? 0 : 0.15;
        for (int j = 0; j < r.h; ++j)
            for (int i = 0; i < r.w; ++i) {
                size_t index = m.texel_index(0, i, j);
                double e = 1 + ax * (i + 0.5) + 0.2 * (j + 0.5);
                maps.add_texel_power(si, level, index, Vec3(e * m.texel_area(0, index)));
            }
        // One deposit on level 0, so that the fold is kept there.
        maps.add_texel_power(si, 0, 0, Vec3(1e-3 * maps.map(si)->texel_area(0, 0)));
    }
    std::vector<std::vector<Vec3>> before(surfaces.size());
    auto points = [&](int si) { return random_points(surfaces[size_t(si)], 4000, 47); };
    for (int si = 0; si < int(surfaces.size()); ++si)
        for (const AreaSample& at : points(si))
            before[size_t(si)].push_back(maps.irradiance(si, at.p, at.prim));
    maps.fold();
    for (int si = 0; si < int(surfaces.size()); ++si) {
        double peak = 0, worst = 0;
        auto pts = points(si);
        for (size_t k = 0; k < pts.size(); ++k) {
            Vec3 b = before[size_t(si)][k];
            peak = std::max(peak, max_component(b));
            worst =
                std::max(worst, max_abs_component(maps.irradiance(si, pts[k].p, pts[k].prim) - b));
        }
        ASSERT_GT(peak, 1) << surfaces[size_t(si)].name;
        EXPECT_LT(worst, 1e-6 * peak) << surfaces[size_t(si)].name;
    }
}

// Up to the border: the part of a kernel that falls across a straight border is folded back
// (splat.h), so a uniform field of splats of sigma 2, 4 and 8 texels (levels 0, 1 and 2 of the
// pyramid) reads back uniform right up to a quad's edges and corners and the band's ends, and
// within ~1% at a disc's rim (the rim is taken as locally straight: the error grows as sigma /
// radius, here 1/16). Without the fold it read 0.81 at a quad's edge texel and 1.07 three
// texels in.
TEST(IlluminationMaps, UniformFieldReadsBackUniformUpToTheBorder) {
    std::vector<Surface> surfaces{make_quad(), make_disc(), make_band()};
    IlluminationMaps maps = build_maps(surfaces, 6);
    IlluminationMaps fine_disc = build_maps({make_disc()}, 8);
    const std::vector<double> depths{0, 0.5, 1, 1.5, 2, 3, 4, 6, 8, 12};
    for (double sigma : {2.0, 4.0, 8.0})
        for (SplatKernel kernel : {SplatKernel::Elliptical, SplatKernel::Circular}) {
            maps.clear();
            fine_disc.clear();
            for (int si = 0; si < 4; ++si) {
                IlluminationMaps& target = si == 3 ? fine_disc : maps;
                int index = si == 3 ? 0 : si;
                const Surface& s = surfaces[size_t(si == 3 ? 1 : si)];
                if (si == 1) continue;  // the disc on the finer map set
                const SurfaceMap& m = *target.map(index);
                double h = map_extent(s) / m.resolution;
                for (const AreaSample& at : area_samples(s, si == 3 ? 320 : 150)) {
                    TangentFrame f = tangent_frame(m, at.p, to_map(m, at.p, at.prim));
                    Splat sp;
                    sp.surface = index;
                    sp.p = at.p;
                    sp.power = Vec3(at.area);
                    sp.a = f.e1 * (sigma * h);
                    sp.b = f.e2 * (sigma * h * 0.7);
                    target.splat(sp, kernel);
                }
            }
            std::string what = std::to_string(int(sigma)) +
                               (kernel == SplatKernel::Circular ? " circular" : " elliptical");
            // Quad: along three edges and into a corner.
            const Surface& q = surfaces[0];
            Vec3 o = q.polygon[0], u = q.polygon[1] - o, v = q.polygon[3] - o;
            double hq = map_extent(q) / maps.map(0)->resolution;
            Vec3 du = normalize(u) * hq, dv = normalize(v) * hq;
            double worst_quad = 0, worst_disc = 0, worst_band = 0;
            for (double d : depths) {
                for (Vec3 p : {o + u * 0.37 + dv * d, o + v * 0.43 + du * d,
                               o + u + v * 0.61 - du * d, o + (du + dv) * d})
                    worst_quad = std::max(worst_quad, std::abs(maps.irradiance(0, p).x - 1));
                const Surface& disc = surfaces[1];
                double hd = map_extent(disc) / fine_disc.map(0)->resolution;
                for (double angle : {0.3, 1.2, 2.5, 4.0, 5.5}) {
                    Vec3 dir = disc.frame.s * std::cos(angle) + disc.frame.t * std::sin(angle);
                    Vec3 p = disc.center + dir * (disc.radius - d * hd);
                    worst_disc = std::max(worst_disc, std::abs(fine_disc.irradiance(0, p).x - 1));
                }
                const Surface& b = surfaces[2];
                double hb = map_extent(b) / maps.map(2)->resolution;
                for (double angle : {0.0, 2.0, 4.5}) {
                    Vec3 r = (b.frame.s * std::cos(angle) + b.frame.t * std::sin(angle)) * b.radius;
                    for (Vec3 p : {b.center + r + b.frame.n * (d * hb),
                                   b.center + r + b.frame.n * (b.height - d * hb)})
                        worst_band = std::max(worst_band, std::abs(maps.irradiance(2, p).x - 1));
                }
            }
            RecordProperty("worst_" + what, std::to_string(worst_quad) + " " +
                                                std::to_string(worst_disc) + " " +
                                                std::to_string(worst_band));
            EXPECT_LT(worst_quad, 0.005) << what;
            EXPECT_LT(worst_disc, 0.02) << what;
            EXPECT_LT(worst_band, 0.005) << what;
        }
}

// Gaussian kernels placed uniformly add up to a uniform field away from the borders (borders:
// the test above): on the sphere everywhere (faces, edges, corners), the band all the way
// round its seam, a disc, a quad and the pyramid's two-triangle base across its inner
// diagonal.
TEST(IlluminationMaps, UniformGaussianSplatsReadBackUniformInside) {
    auto surfaces = all_surfaces();
    IlluminationMaps maps = build_maps(surfaces, 6);
    const double sigma_texels = 2;
    for (int si = 0; si < int(surfaces.size()); ++si) {
        const Surface& s = surfaces[size_t(si)];
        const SurfaceMap& m = *maps.map(si);
        double h = map_extent(s) / m.resolution;
        for (SplatKernel kernel : {SplatKernel::Elliptical, SplatKernel::Circular}) {
            maps.clear();
            for (const AreaSample& at : area_samples(s, 150)) {
                // Anisotropic where the kernel field is the same everywhere in map space; on
                // the sphere the tangent frame turns from point to point, and a field of
                // turning ellipses is not uniform even in the continuum, so circles there.
                double aspect = s.kind == SurfaceKind::Sphere ? 1.0 : 0.7;
                maps.splat(tangent_splat(m, si, at, Vec3(at.area), sigma_texels * h,
                                         sigma_texels * h * aspect),
                           kernel);
            }
            double margin = (3 * sigma_texels + 1.5) * h, worst = 0;
            int tested = 0;
            for (const AreaSample& at : random_points(s, 3000, 23)) {
                bool inside = true;
                switch (s.kind) {
                    case SurfaceKind::Sphere:
                        break;
                    case SurfaceKind::CylinderBand: {
                        double y = dot(at.p - s.center, s.frame.n);
                        inside = y > margin && y < s.height - margin;
                        break;
                    }
                    case SurfaceKind::Disc:
                        inside = length(at.p - s.center) < s.radius - margin;
                        break;
                    case SurfaceKind::Polygon:
                        inside = nearest_distance(s, at.p) < 1e-9;
                        for (size_t e = 0; e < s.polygon.size() && inside; ++e) {
                            Vec3 a = s.polygon[e], b = s.polygon[(e + 1) % s.polygon.size()];
                            Vec3 d = normalize(b - a), q = at.p - a;
                            inside = length(q - d * dot(q, d)) > margin;
                        }
                        break;
                    case SurfaceKind::Mesh:
                        // The base square (y = 0), away from its outer edges.
                        inside = at.prim < 2 &&
                                 std::min({at.p.x, 1 - at.p.x, at.p.z, 1 - at.p.z}) > margin;
                        break;
                }
                if (!inside) continue;
                ++tested;
                worst = std::max(worst, std::abs(maps.irradiance(si, at.p, at.prim).x - 1));
            }
            RecordProperty("worst_" + s.name + (kernel == SplatKernel::Circular ? "_circular" : ""),
                           std::to_string(worst));
            EXPECT_GT(tested, 50) << s.name;
            EXPECT_LT(worst, 0.005)
                << s.name << (kernel == SplatKernel::Circular ? " circular" : "");
        }
    }
}

// Bilinear lookup is exact for a field linear in the map's coordinates, wherever all four
// taps are on the surface: planar charts (world-linear), a cube face, the band across its seam
// (linear along the axis).
TEST(IlluminationMaps, BilinearLookupIsExactForALinearField) {
    std::vector<Surface> surfaces{make_quad(), make_sphere(), make_band()};
    IlluminationMaps maps = build_maps(surfaces, 4);
    auto field_quad = [](Vec3 p) { return 2 + 0.3 * p.x - 0.7 * p.y + 0.2 * p.z; };
    const SurfaceMap& q = *maps.map(0);
    for (int j = 0; j < q.height; ++j)
        for (int i = 0; i < q.width; ++i) {
            size_t t = q.texel_index(0, i, j);
            maps.add_texel_power(
                0, t, Vec3(field_quad(from_map(q, {0, i + 0.5, j + 0.5})) * q.texel_area(0, t)));
        }
    const SurfaceMap& c = *maps.map(1);
    for (int f = 0; f < 6; ++f)
        for (int j = 0; j < c.resolution; ++j)
            for (int i = 0; i < c.resolution; ++i) {
                size_t t = c.texel_index(f, i, j);
                maps.add_texel_power(1, t, Vec3((1 + 0.1 * i - 0.05 * j + f) * c.texel_area(f, t)));
            }
    const SurfaceMap& b = *maps.map(2);
    for (int j = 0; j < b.height; ++j)
        for (int i = 0; i < b.width; ++i) {
            size_t t = b.texel_index(0, i, j);
            maps.add_texel_power(2, t, Vec3((3 + 0.25 * j) * b.texel_area(0, t)));
        }
    Rng rng(4);
    for (int k = 0; k < 500; ++k) {
        double x = 0.5 + rng.uniform() * (q.width - 1), y = 0.5 + rng.uniform() * (q.height - 1);
        Vec3 p = from_map(q, {0, x, y});
        EXPECT_NEAR(maps.irradiance(0, p).x, field_quad(p), 1e-9);
        int f = k % 6;
        double u = 0.5 + rng.uniform() * (c.resolution - 1),
               v = 0.5 + rng.uniform() * (c.resolution - 1);
        EXPECT_NEAR(maps.irradiance(1, from_map(c, {f, u, v})).x,
                    1 + 0.1 * (u - 0.5) - 0.05 * (v - 0.5) + f, 1e-6);
        double bx = rng.uniform() * b.width, by = 0.5 + rng.uniform() * (b.height - 1);
        EXPECT_NEAR(maps.irradiance(2, from_map(b, {0, bx, by})).x, 3 + 0.25 * (by - 0.5), 1e-9);
    }
}

TEST(IlluminationMaps, AbsurdRequestsStopWithAClearError) {
    std::vector<Surface> surfaces{make_quad(), make_sphere()};
    MapSettings settings;
    settings.map_density = 1e5;  // 2e5 x 1e5 texels on the quad
    IlluminationMaps maps;
    try {
        maps.build(surfaces, {true, true}, Camera{}, settings);
        FAIL() << "no error";
    } catch (const std::runtime_error& e) {
        std::string what = e.what();
        EXPECT_NE(what.find("'sphere'"), std::string::npos) << what;
        EXPECT_NE(what.find("(--map-memory, render.map_memory_mb)"), std::string::npos) << what;
    }
    // View-dependent: coarsened to fit, and reported.
    MapSettings view;
    view.min_log2 = view.max_log2 = 11;
    view.min_log2 = 3;
    view.memory_cap_bytes = 8 << 20;
    Camera close;
    close.position = Vec3(1, 0, 0.2);  // almost on the quad: asks for 2^11
    maps.build(surfaces, {true, true}, close, view);
    EXPECT_LE(maps.memory_bytes(), view.memory_cap_bytes);
    EXPECT_GT(maps.info()[0].reduced_by, 0);
    EXPECT_EQ(maps.info()[0].log2_resolution + maps.info()[0].reduced_by, 11);
    // Even the coarsest maps do not fit: an error.
    view.memory_cap_bytes = 1000;
    EXPECT_THROW(maps.build(surfaces, {true, true}, close, view), std::runtime_error);
}

TEST(IlluminationMaps, SiblingSetsShareTheLayoutOnly) {
    auto surfaces = all_surfaces();
    IlluminationMaps o = build_maps(surfaces, 3);
    IlluminationMaps u = o.empty_copy();
    Splat sp;
    sp.surface = 2;
    sp.p = surfaces[2].center;
    sp.power = Vec3(-1);
    o.splat(sp, SplatKernel::Circular);
    EXPECT_NEAR(o.total_power().x, -1, 1e-12);
    EXPECT_EQ(u.total_power(), Vec3(0.0));
    EXPECT_EQ(o.info().size(), u.info().size());
    o.clear();
    EXPECT_EQ(o.total_power(), Vec3(0.0));
    EXPECT_EQ(o.splats(), 0u);
}

TEST(IlluminationMaps, SurfacesWithoutMapsAreSkipped) {
    auto surfaces = all_surfaces();
    IlluminationMaps maps;
    MapSettings settings;
    settings.min_log2 = settings.max_log2 = 3;
    maps.build(surfaces, {true, false, true, false, true, false}, Camera{}, settings);
    EXPECT_TRUE(maps.has_map(0));
    EXPECT_FALSE(maps.has_map(1));
    EXPECT_EQ(maps.info().size(), 3u);
    Splat sp;
    sp.surface = 1;
    sp.p = surfaces[1].polygon[0];
    sp.power = Vec3(1);
    maps.splat(sp, SplatKernel::Elliptical);
    EXPECT_EQ(maps.dropped_splats(), 1u);
    EXPECT_EQ(maps.irradiance(1, sp.p), Vec3(0.0));
}

// Inspection images: the stored layout (cube maps as 3 x 2 faces), irradiance per texel.
TEST(IlluminationMaps, ImagesShowTexelIrradiance) {
    auto surfaces = all_surfaces();
    IlluminationMaps maps = build_maps(surfaces, 3);
    const SurfaceMap& c = *maps.map(4);
    size_t t = c.texel_index(4, 2, 5);  // face +Z
    maps.add_texel_power(4, t, Vec3(c.texel_area(4, t) * 7));
    auto images = maps.images();
    ASSERT_EQ(images.size(), surfaces.size());
    EXPECT_EQ(images[4].name, "sphere");
    EXPECT_EQ(images[4].irradiance.width, 3 * 8);
    EXPECT_EQ(images[4].irradiance.height, 2 * 8);
    EXPECT_NEAR(images[4].irradiance.at(1 * 8 + 2, 8 + 5).x, 7, 1e-9);
    EXPECT_EQ(images[0].irradiance.width, maps.map(0)->width);
    size_t bytes = 0;
    for (const MapInfo& i : maps.info()) bytes += i.bytes;
    EXPECT_EQ(bytes, maps.memory_bytes());
}

}  // namespace
}  // namespace penumbra
