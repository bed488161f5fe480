#include "maps/parameterisation.h"

#include <gtest/gtest.h>

#include "core/rng.h"
#include "tests/maps_test_util.h"

namespace penumbra {
namespace {

using namespace maps_test;

TEST(Parameterisation, ConcentricMapIsInvertibleAndAreaPreserving) {
    Rng rng(1);
    for (int k = 0; k < 2000; ++k) {
        Vec2 q{2 * rng.uniform() - 1, 2 * rng.uniform() - 1};
        Vec2 back = disc_to_square(square_to_disc(q));
        EXPECT_NEAR(back.x, q.x, 1e-12);
        EXPECT_NEAR(back.y, q.y, 1e-12);
        // Jacobian determinant by central differences: pi/4 everywhere off the diagonals.
        if (std::abs(std::abs(q.x) - std::abs(q.y)) < 1e-3) continue;
        const double e = 1e-6;
        Vec2 dx = square_to_disc({q.x + e, q.y}) - square_to_disc({q.x - e, q.y});
        Vec2 dy = square_to_disc({q.x, q.y + e}) - square_to_disc({q.x, q.y - e});
        double det = (dx.x * dy.y - dx.y * dy.x) / (4 * e * e);
        EXPECT_NEAR(det, kPi / 4, 1e-6);
    }
}

// The cube map's area table is exact: it sums to the sphere's area and each entry matches a
// brute-force quadrature of the solid angle, (1 + u^2 + v^2)^(-3/2) du dv.
TEST(Parameterisation, CubeTexelAreasAreExact) {
    Surface s = make_sphere();
    SurfaceMap m = plan_surface_map(s, 0, 16);
    build_tables(m, s);
    double sum = 0;
    for (double a : m.face_area) sum += a;
    EXPECT_NEAR(6 * sum, s.area, 1e-12 * s.area);
    for (int t : {0, 7, 15 * 16 + 3, 255}) {
        int i = t % 16, j = t / 16;
        double u0 = 2.0 * i / 16 - 1, v0 = 2.0 * j / 16 - 1, d = 2.0 / 16;
        const int n = 400;
        double q = 0;
        for (int b = 0; b < n; ++b)
            for (int a = 0; a < n; ++a) {
                double u = u0 + (a + 0.5) * d / n, v = v0 + (b + 0.5) * d / n;
                q += std::pow(1 + u * u + v * v, -1.5);
            }
        q *= (d / n) * (d / n) * s.radius * s.radius;
        EXPECT_NEAR(m.face_area[size_t(t)], q, 1e-6 * q);
    }
    // A corner texel holds far less area than a central one: 3^1.5 in the limit.
    EXPECT_GT(m.face_area[8 * 16 + 8] / m.face_area[0], 4.0);
}

// Planar effective areas add up to the surface's area: no area lost or double-counted in
// partially covered texels or at chart borders.
TEST(Parameterisation, PlanarAreasSumToTheSurfaceArea) {
    for (const Surface& s : {make_quad(), make_triangle(), make_mesh()}) {
        for (int r : {4, 16, 64}) {
            SurfaceMap m = plan_surface_map(s, 0, r);
            build_tables(m, s);
            double sum = 0;
            for (int c = 0; c < int(m.charts.size()); ++c) {
                GridRect g = m.chart_rect(c);
                for (int j = 0; j < g.h; ++j)
                    for (int i = 0; i < g.w; ++i) sum += m.texel_area(c, m.texel_index(c, i, j));
            }
            EXPECT_NEAR(sum, s.area, 1e-6 * s.area) << s.name << " R=" << r;
        }
    }
}

// The rectangle's grid is fitted to its sides: no partial texels, all areas equal.
TEST(Parameterisation, RectanglesHaveNoPartialTexels) {
    Surface s = make_quad();
    SurfaceMap m = plan_surface_map(s, 0, 32);
    build_tables(m, s);
    EXPECT_EQ(m.width, 32);
    EXPECT_EQ(m.height, 16);
    for (float a : m.area_rel) EXPECT_NEAR(a, 1.0, 1e-6);
    EXPECT_NEAR(m.charts[0].hu, m.charts[0].hv, 1e-12);
}

// Mesh charts: coplanar neighbours share a chart, charts do not overlap in the atlas and are
// separated by gutters (no texel on the surface touches another chart's rectangle).
TEST(Parameterisation, MeshChartsArePackedWithGutters) {
    Surface s = make_mesh();
    SurfaceMap m = plan_surface_map(s, 0, 16);
    build_tables(m, s);
    ASSERT_EQ(m.charts.size(), 5u);
    EXPECT_EQ(m.chart_of_prim(0), m.chart_of_prim(1));
    for (size_t a = 0; a < m.charts.size(); ++a) {
        GridRect r = m.charts[a].rect;
        EXPECT_LE(r.x0 + r.w, m.width);
        EXPECT_LE(r.y0 + r.h, m.height);
        for (size_t b = a + 1; b < m.charts.size(); ++b) {
            GridRect q = m.charts[b].rect;
            bool overlap =
                r.x0 < q.x0 + q.w && q.x0 < r.x0 + r.w && r.y0 < q.y0 + q.h && q.y0 < r.y0 + r.h;
            EXPECT_FALSE(overlap) << a << " " << b;
        }
        // Gutter: the outer ring of every chart is off the surface.
        for (int i = 0; i < r.w; ++i) {
            EXPECT_EQ(m.area_rel[m.texel_index(int(a), i, 0)], 0.0f);
            EXPECT_EQ(m.area_rel[m.texel_index(int(a), i, r.h - 1)], 0.0f);
        }
    }
}

// to_map and from_map are inverse on the surface, for every kind.
TEST(Parameterisation, ToMapAndFromMapRoundTrip) {
    for (const Surface& s : all_surfaces()) {
        SurfaceMap m = plan_surface_map(s, 0, 16);
        build_tables(m, s);
        for (const AreaSample& at : random_points(s, 300, 5)) {
            MapCoord c = to_map(m, at.p, at.prim);
            ASSERT_GE(c.chart, 0);
            Vec3 back = from_map(m, c);
            EXPECT_LT(length(back - at.p), 1e-9) << s.name;
        }
    }
}

// Cube seams: a texel just past a face edge resolves to the adjacent texel of the next face.
TEST(Parameterisation, CubeTexelsPastAnEdgeResolveToTheNeighbouringFace) {
    Surface s = make_sphere();
    SurfaceMap m = plan_surface_map(s, 0, 8);
    build_tables(m, s);
    Rng rng(2);
    for (int f = 0; f < 6; ++f)
        for (int j = 0; j < 8; ++j) {
            size_t index;
            ASSERT_TRUE(resolve_texel(m, f, 8, j, &index));  // one past the +u edge
            int face = int(index / 64), ti = int(index % 8), tj = int(index / 8 % 8);
            EXPECT_NE(face, f);
            Vec3 here = from_map(m, {f, 7.5, j + 0.5}) - s.center;
            Vec3 there = from_map(m, {face, ti + 0.5, tj + 0.5}) - s.center;
            // Neighbours: about one texel apart (a texel spans ~2r/8 at most).
            EXPECT_LT(length(here - there), 2 * s.radius / 8 * 1.5);
        }
}

}  // namespace
}  // namespace penumbra
