// Charts that follow a curved mesh's surface (parameterisation.h, segment_mesh): how it is cut,
// that areas stay exact, and that kernels run across the seams between charts.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>

#include "maps/illumination_map.h"
#include "tests/maps_test_util.h"

namespace penumbra {
namespace {

using namespace maps_test;

// A round Gaussian splat of sigma `sigma` (world units) in the plane of the sample's facet.
Splat facet_splat(const Surface& s, const AreaSample& at, Vec3 power, double sigma) {
    const auto& tri = s.mesh_triangles[size_t(at.prim)];
    Vec3 n = cross(s.mesh_vertices[size_t(tri[1])] - s.mesh_vertices[size_t(tri[0])],
                   s.mesh_vertices[size_t(tri[2])] - s.mesh_vertices[size_t(tri[0])]);
    Frame f(normalize(n));
    Splat sp;
    sp.surface = 0;
    sp.prim = at.prim;
    sp.p = at.p;
    sp.power = power;
    sp.a = f.s * sigma;
    sp.b = f.t * sigma;
    return sp;
}

Vec3 normal_of(const Surface& s, int t) {
    const auto& tri = s.mesh_triangles[size_t(t)];
    return normalize(cross(s.mesh_vertices[size_t(tri[1])] - s.mesh_vertices[size_t(tri[0])],
                           s.mesh_vertices[size_t(tri[2])] - s.mesh_vertices[size_t(tri[0])]));
}

// A sphere of 6240 triangles becomes a few dozen charts, each within the cone about its axis
// (but for the few triangles of small charts merged into a neighbour, within the merge cone),
// every triangle in one, a chart's triangles listed in index order.
TEST(MeshCharts, ATessellatedSphereIsCutIntoFewChartsWithinTheCone) {
    Surface s = make_sphere_mesh(40);
    ASSERT_EQ(s.mesh_triangles.size(), 6240u);
    auto mc = segment_mesh(s);
    RecordProperty("charts", mc->count());
    EXPECT_GE(mc->count(), 14);  // a 30-degree cap is 6.7% of the sphere
    EXPECT_LE(mc->count(), 60);
    const double cos_cone = std::cos(kChartConeDegrees * kPi / 180);
    const double cos_merge = std::cos(kMergeConeDegrees * kPi / 180);
    std::vector<int> seen(s.mesh_triangles.size(), 0);
    int merged = 0, smallest = int(s.mesh_triangles.size());
    for (int c = 0; c < mc->count(); ++c) {
        smallest = std::min(smallest, mc->start[size_t(c) + 1] - mc->start[size_t(c)]);
        for (int q = mc->start[size_t(c)]; q < mc->start[size_t(c) + 1]; ++q) {
            int t = mc->tris[size_t(q)];
            if (q > mc->start[size_t(c)]) EXPECT_LT(mc->tris[size_t(q) - 1], t);
            EXPECT_EQ(mc->chart_of[size_t(t)], c);
            double cosine = dot(normal_of(s, t), mc->axis[size_t(c)]);
            EXPECT_GE(cosine, cos_merge - 1e-12);
            merged += cosine < cos_cone - 1e-12;
            ++seen[size_t(t)];
        }
    }
    RecordProperty("merged", merged);
    RecordProperty("smallest", smallest);
    EXPECT_GT(smallest, 4);  // no chart of a few triangles is left
    EXPECT_LE(merged, 62);   // the merged ones are few: under 1% of the triangles
    for (size_t t = 0; t < seen.size(); ++t) EXPECT_EQ(seen[t], 1) << t;
    // A closed surface: every outline edge is a seam (neighbouring facets differ by 4.5
    // degrees at most), and the outline loops close.
    int open = 0;
    for (int a : mc->loop_across) open += a < 0;
    EXPECT_EQ(open, 0);
    EXPECT_EQ(mc->loop_start.back(), int(mc->loop_vertices.size()));
}

// The uniform-flux test of the other shapes on the curved charts: point deposits of power
// equal to the area they stand for (placed on the triangles, knowing nothing of the charts)
// read back as irradiance 1 everywhere, chart borders and partly covered texels included.
// The charts' texels hold up to 1 / cos(30 degrees) = 1.15 times their projected area, so
// a map that counted projected area would read up to 15% high.
TEST(MeshCharts, UniformFluxReadsBackUniformOnACurvedMesh) {
    std::vector<Surface> surfaces{make_sphere_mesh(40)};
    const Surface& s = surfaces[0];
    // 144 points per triangle, a triangle about 1.8 texels (R = 2^6) or 0.45 texel (2^5):
    // enough points per texel that the lattice reads as uniform.
    auto samples = area_samples(s, 32);
    for (int log2 : {5, 6}) {
        IlluminationMaps maps = build_maps(surfaces, log2);
        for (const AreaSample& at : samples) {
            Splat sp;
            sp.surface = 0;
            sp.prim = at.prim;
            sp.p = at.p;
            sp.power = Vec3(at.area);
            maps.splat(sp, SplatKernel::Elliptical);
        }
        EXPECT_NEAR(maps.surface_power(0).x, s.area, 1e-9 * s.area);
        double worst = 0, sum = 0;
        auto points = random_points(s, 4000, 23);
        for (const AreaSample& at : points) {
            double e = maps.irradiance(0, at.p, at.prim).x;
            worst = std::max(worst, std::abs(e - 1));
            sum += std::abs(e - 1);
        }
        RecordProperty("worst_" + std::to_string(log2), std::to_string(worst));
        EXPECT_LT(worst, 0.005) << "R = 2^" << log2;
        EXPECT_LT(sum / double(points.size()), 0.001) << "R = 2^" << log2;
        EXPECT_EQ(maps.dropped_splats(), 0u);
    }
}

// Irradiance on either side of the edges of a sphere mesh, from Gaussian kernels of sigma 3
// texels laying down a smooth field (1 + 0.6 x / r). Across the seams between charts the
// jump is under 1% on average: kernels continue into the next charts, their weights in world
// areas. (Kernels folded back at the seams, as at a mesh's open edges, jump by 18% on
// average here.)
TEST(MeshCharts, KernelsCrossSeamsWithoutAJump) {
    std::vector<Surface> surfaces{make_sphere_mesh(40)};
    const Surface& s = surfaces[0];
    IlluminationMaps maps = build_maps(surfaces, 7);
    const SurfaceMap& m = *maps.map(0);
    auto mc = m.mesh;
    const double r = 0.6, sigma = 3 * std::sqrt(m.charts[0].texel_area());
    const Vec3 centre(0.2, 0.4, -0.1);
    auto field = [&](Vec3 p) { return 1 + 0.6 * (p.x - centre.x) / r; };
    for (const AreaSample& at : area_samples(s, 2))
        maps.splat(facet_splat(s, at, Vec3(at.area * field(at.p)), sigma), SplatKernel::Elliptical);
    // Every edge shared by two triangles, by its vertex pair.
    std::map<std::pair<int, int>, std::vector<int>> edges;
    for (int t = 0; t < int(s.mesh_triangles.size()); ++t)
        for (int k = 0; k < 3; ++k) {
            int a = s.mesh_triangles[size_t(t)][size_t(k)];
            int b = s.mesh_triangles[size_t(t)][size_t((k + 1) % 3)];
            edges[{std::min(a, b), std::max(a, b)}].push_back(t);
        }
    double seam_sum = 0, seam_max = 0, inner_sum = 0, inner_max = 0;
    int seams = 0, inner = 0;
    for (const auto& [e, tris] : edges) {
        if (tris.size() != 2) continue;
        Vec3 mid = (s.mesh_vertices[size_t(e.first)] + s.mesh_vertices[size_t(e.second)]) * 0.5;
        double side[2];
        for (int q = 0; q < 2; ++q) {
            const auto& tri = s.mesh_triangles[size_t(tris[size_t(q)])];
            Vec3 c = (s.mesh_vertices[size_t(tri[0])] + s.mesh_vertices[size_t(tri[1])] +
                      s.mesh_vertices[size_t(tri[2])]) *
                     (1.0 / 3);
            side[q] = maps.irradiance(0, mid + (c - mid) * 1e-3, tris[size_t(q)]).x;
        }
        double jump = std::abs(side[0] - side[1]) / field(mid);
        if (mc->chart_of[size_t(tris[0])] != mc->chart_of[size_t(tris[1])]) {
            seam_sum += jump;
            seam_max = std::max(seam_max, jump);
            ++seams;
        } else {
            inner_sum += jump;
            inner_max = std::max(inner_max, jump);
            ++inner;
        }
    }
    ASSERT_GT(seams, 100);
    double seam_mean = seam_sum / seams, inner_mean = inner_sum / inner;
    RecordProperty("seam_mean", std::to_string(seam_mean));
    RecordProperty("seam_max", std::to_string(seam_max));
    RecordProperty("inner_mean", std::to_string(inner_mean));
    RecordProperty("inner_max", std::to_string(inner_max));
    // Measured: mean 0.0083, largest 0.041, at seams near the equator where one side's facet
    // is at the edge of its chart's cone (30 degrees) and the other's near its chart's axis;
    // inner edges 2e-5 and 9e-5. Before the charts of a few triangles at the poles were merged
    // into their neighbours: mean 0.0086, largest 0.047 there. Kernels folded back at the
    // seams instead: mean 0.18, largest 0.52. The two points lie 1e-3 of the way from the edge
    // to each triangle's centroid, where the field itself differs by under 1e-4.
    EXPECT_LT(seam_mean, 0.0095);
    EXPECT_LT(seam_max, 0.045);
    EXPECT_LT(inner_max, 0.001);
}

// A ramp winding about the y axis (a helicoid strip of radii 0.4 to 0.8 rising 0.05 a radian:
// every normal within 7 degrees of +y, so one chart), over `turns` turns.
Surface ramp(double turns) {
    Surface s;
    s.kind = SurfaceKind::Mesh;
    s.name = "ramp";
    const int steps = int(std::lround(64 * turns));
    for (int k = 0; k <= steps; ++k) {
        double th = 2 * kPi * turns * k / steps, y = 0.05 * th;
        s.mesh_vertices.push_back(Vec3(0.4 * std::cos(th), y, 0.4 * std::sin(th)));
        s.mesh_vertices.push_back(Vec3(0.8 * std::cos(th), y, 0.8 * std::sin(th)));
    }
    for (int k = 0; k < steps; ++k) {
        int a = 2 * k, b = a + 1, c = a + 2, d = a + 3;
        s.mesh_triangles.push_back({a, c, b});
        s.mesh_triangles.push_back({b, c, d});
    }
    s.area = 0;
    for (size_t t = 0; t < s.mesh_triangles.size(); ++t) {
        EXPECT_GT(normal_of(s, int(t)).y, std::cos(7.5 * kPi / 180));  // facing up
        const auto& tri = s.mesh_triangles[t];
        s.area +=
            0.5 * length(cross(s.mesh_vertices[size_t(tri[1])] - s.mesh_vertices[size_t(tri[0])],
                               s.mesh_vertices[size_t(tri[2])] - s.mesh_vertices[size_t(tri[0])]));
    }
    return s;
}

// A chart whose projection would overlap itself is split until no part does: the ramp past a
// full turn becomes several charts, none covering a texel twice, and the uniform flux still
// reads back uniform over it. Short of a whole turn it is one chart, as before.
TEST(MeshCharts, AChartThatWouldOverlapItselfIsSplit) {
    for (double turns : {0.8, 1.3, 2.6}) {
        Surface s = ramp(turns);
        SurfaceMap m = plan_surface_map(s, 0, 64);
        build_tables(m, s);
        int overlapping = 0;
        for (const PlanarChart& c : m.charts) overlapping += c.overlapping;
        std::printf("%.1f turns: %zu charts, %d texels covered twice\n", turns, m.charts.size(),
                    overlapping);
        EXPECT_EQ(overlapping, 0) << turns;
        if (turns < 1)
            EXPECT_EQ(m.charts.size(), 1u);
        else
            EXPECT_GE(m.charts.size(), size_t(std::ceil(turns))) << turns;
        // Every triangle is in a chart: the texels' areas add up to the surface's.
        double area = 0;
        for (int c = 0; c < int(m.charts.size()); ++c)
            for (int j = 0; j < m.charts[size_t(c)].rect.h; ++j)
                for (int i = 0; i < m.charts[size_t(c)].rect.w; ++i)
                    area += m.texel_area(c, m.texel_index(c, i, j));
        EXPECT_NEAR(area, s.area, 1e-6 * s.area) << turns;
    }
}

}  // namespace
}  // namespace penumbra
