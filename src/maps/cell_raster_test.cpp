#include "maps/cell_raster.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "core/rng.h"

namespace penumbra {
namespace {

// The reference: the polygon clipped to the cell by its four sides (Sutherland-Hodgman), then
// the area and first moments of what is left by the shoelace formulas.
struct Exact {
    double a = 0, x = 0, y = 0, xy = 0;
};
Exact clipped(std::vector<Vec2> p, double x0, double y0, double x1, double y1) {
    auto clip = [&](auto inside, auto cross) {
        std::vector<Vec2> out;
        for (size_t q = 0; q < p.size(); ++q) {
            Vec2 a = p[q], b = p[(q + 1) % p.size()];
            if (inside(a)) out.push_back(a);
            if (inside(a) != inside(b)) out.push_back(cross(a, b));
        }
        p = out;
    };
    auto at_x = [](double c) {
        return [c](Vec2 a, Vec2 b) { return Vec2{c, a.y + (b.y - a.y) * (c - a.x) / (b.x - a.x)}; };
    };
    auto at_y = [](double c) {
        return [c](Vec2 a, Vec2 b) { return Vec2{a.x + (b.x - a.x) * (c - a.y) / (b.y - a.y), c}; };
    };
    clip([&](Vec2 v) { return v.x >= x0; }, at_x(x0));
    clip([&](Vec2 v) { return v.x <= x1; }, at_x(x1));
    clip([&](Vec2 v) { return v.y >= y0; }, at_y(y0));
    clip([&](Vec2 v) { return v.y <= y1; }, at_y(y1));
    Exact e;
    for (size_t q = 0; q < p.size(); ++q) {
        Vec2 u = p[q], v = p[(q + 1) % p.size()];
        double c = u.x * v.y - v.x * u.y;
        e.a += c / 2;
        e.x += (u.x + v.x) * c / 6;
        e.y += (u.y + v.y) * c / 6;
        e.xy += (u.x * v.y + 2 * u.x * u.y + 2 * v.x * v.y + v.x * u.y) * c / 24;
    }
    double s = e.a < 0 ? -1 : 1;  // either winding
    return {s * e.a, s * e.x, s * e.y, s * e.xy};
}

std::vector<Vec2> random_triangle(Rng& rng, double lo, double hi) {
    std::vector<Vec2> t;
    for (int q = 0; q < 3; ++q)
        t.push_back({lo + (hi - lo) * rng.uniform(), lo + (hi - lo) * rng.uniform()});
    return t;
}

// Every cell's area is the polygon's area within it, for triangles of every size and place
// (partly or wholly off the grid on any side) and either winding, and a non-convex polygon.
TEST(CellRaster, AreasAreThePolygonsAreaInEachCell) {
    Rng rng(3);
    const int w = 7, h = 5;
    for (int trial = 0; trial < 400; ++trial) {
        std::vector<Vec2> p = random_triangle(rng, -2, 9);
        if (trial % 4 == 0) p = random_triangle(rng, 1, 1.6);  // inside one or two cells
        if (trial == 1) p = {{0.5, 0.5}, {6.5, 0.5}, {6.5, 4.5}, {3.5, 1.5}, {0.5, 4.5}};
        AreaRaster r(w, h);
        r.add_polygon(p.data(), int(p.size()), 3.0);
        std::vector<double> area, weighted;
        r.resolve(area, &weighted);
        for (int j = 0; j < h; ++j)
            for (int i = 0; i < w; ++i) {
                double want = trial == 1 ? 0 : clipped(p, i, j, i + 1, j + 1).a;
                if (trial == 1) {
                    // The non-convex pentagon is the rectangle less the notch in its top.
                    std::vector<Vec2> rect{{0.5, 0.5}, {6.5, 0.5}, {6.5, 4.5}, {0.5, 4.5}};
                    std::vector<Vec2> notch{{0.5, 4.5}, {3.5, 1.5}, {6.5, 4.5}};
                    want =
                        clipped(rect, i, j, i + 1, j + 1).a - clipped(notch, i, j, i + 1, j + 1).a;
                }
                ASSERT_NEAR(area[size_t(j * w + i)], want, 1e-12)
                    << "trial " << trial << " cell " << i << "," << j;
                ASSERT_NEAR(weighted[size_t(j * w + i)], 3 * want, 3e-12);
            }
    }
}

// Polygons that share edges tile: their sum is the union's area, whatever their windings.
TEST(CellRaster, SharedEdgesCancel) {
    const int w = 4, h = 4;
    AreaRaster r(w, h);
    Vec2 a{0.3, 0.2}, b{3.7, 0.4}, c{3.2, 3.9}, d{0.1, 3.3};
    std::vector<Vec2> t1{a, b, c}, t2{a, d, c};  // t2 is clockwise
    r.add_polygon(t1.data(), 3, 1);
    r.add_polygon(t2.data(), 3, 1);
    std::vector<double> area;
    r.resolve(area, nullptr);
    std::vector<Vec2> quad{a, b, c, d};
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i)
            EXPECT_NEAR(area[size_t(j * w + i)], clipped(quad, i, j, i + 1, j + 1).a, 1e-13);
}

// The moments are the integrals of 1, x, y and x y over the polygon's part in each cell.
TEST(CellRaster, MomentsAreExact) {
    Rng rng(5);
    constexpr int N = 8;
    for (int trial = 0; trial < 300; ++trial) {
        std::vector<Vec2> p = random_triangle(rng, -3, 11);
        if (trial % 3 == 0) p = random_triangle(rng, 2, 4);
        std::vector<Vec2> p2 = random_triangle(rng, -1, 9);
        MomentRaster<N> r;
        r.add_polygon(p.data(), 3, 1.5);
        r.add_polygon(p2.data(), 3, 0.5);
        auto cells = r.resolve();
        for (int j = 0; j < N; ++j)
            for (int k = 0; k < N; ++k) {
                Exact e = clipped(p, k, j, k + 1, j + 1), e2 = clipped(p2, k, j, k + 1, j + 1);
                const auto& c = cells[size_t(j)][size_t(k)];
                ASSERT_NEAR(c.a, 1.5 * e.a + 0.5 * e2.a, 1e-11) << trial;
                ASSERT_NEAR(c.x, 1.5 * e.x + 0.5 * e2.x, 1e-10) << trial;
                ASSERT_NEAR(c.y, 1.5 * e.y + 0.5 * e2.y, 1e-10) << trial;
                ASSERT_NEAR(c.xy, 1.5 * e.xy + 0.5 * e2.xy, 1e-9) << trial;
            }
    }
}

// The closed forms for a whole polygon, against a fine midpoint quadrature of x y.
TEST(CellRaster, PolygonMomentsMatchQuadrature) {
    std::vector<Vec2> p{{0.2, 0.1}, {0.9, 0.3}, {0.7, 0.95}, {0.1, 0.6}};
    std::vector<Vec2> cw(p.rbegin(), p.rend());
    Moments2 m = polygon_moments(cw.data(), 4, 2.0);
    Exact e = clipped(p, 0, 0, 1, 1);
    EXPECT_NEAR(m.a, 2 * e.a, 1e-14);
    EXPECT_NEAR(m.x, 2 * e.x, 1e-14);
    EXPECT_NEAR(m.y, 2 * e.y, 1e-14);
    double q = 0;
    const int n = 1000;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            double x = (i + 0.5) / n, y = (j + 0.5) / n;
            bool inside = true;  // p is convex and counter-clockwise
            for (size_t k = 0; k < p.size(); ++k) {
                Vec2 u = p[k], v = p[(k + 1) % p.size()];
                inside = inside && (v.x - u.x) * (y - u.y) - (v.y - u.y) * (x - u.x) >= 0;
            }
            if (inside) q += x * y / n / n;
        }
    EXPECT_NEAR(m.xy, 2 * q, 2e-3);
    EXPECT_NEAR(m.xy, 2 * e.xy, 1e-14);
}

}  // namespace
}  // namespace penumbra
