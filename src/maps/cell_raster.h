// Exact areas, and moments up to x y, of polygons in the cells of a grid, from their edges.
//
// By Green's theorem a closed polygon's area in a cell is the sum over its edges of the signed
// area between each edge and the row's right end (signed by the edge's direction in y). Every
// edge is walked row by row and, within a row, cell by cell: what lies right of it within its
// own cell is added to that cell, and the full height of the row it spans to every cell further
// right, by a running sum along the row. This costs a few operations per cell an edge crosses,
// where cutting each polygon into cells costs a clip per cell it covers, and edges shared by
// two polygons of the same weight cancel. The result does not depend on orientation: a
// polygon's weight is signed by its winding.
//
// Parts of an edge left of the grid count as if on its left side (x = 0), parts right of it
// or above or below it add nothing: each cell gets exactly the polygon's area within it.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <vector>

#include "core/math.h"

namespace penumbra {

// Calls fn(j, k, x0, y0, x1, y1, sign) for the pieces of the edge a -> b in row j and column
// k of a grid of w x h unit cells (cell (k, j) covers [k, k + 1] x [j, j + 1]); each piece
// runs from (x0, y0) to (x1, y1) with y0 < y1, and sign is -1 where the edge runs down.
template <typename Fn>
void walk_edge(Vec2 a, Vec2 b, int w, int h, const Fn& fn) {
    if (!(a.y != b.y)) return;  // horizontal (or not a number): no area right of it
    double sign = 1;
    if (a.y > b.y) {
        std::swap(a, b);
        sign = -1;
    }
    const double y_lo = std::max(a.y, 0.0), y_hi = std::min(b.y, double(h));
    if (!(y_hi > y_lo)) return;
    const double dxdy = (b.x - a.x) / (b.y - a.y);
    auto x_at = [&](double y) { return y == b.y ? b.x : a.x + (y - a.y) * dxdy; };
    for (int j = int(std::floor(y_lo)); j < h && double(j) < y_hi; ++j) {
        const double ya = std::max(y_lo, double(j)), yb = std::min(y_hi, double(j + 1));
        if (!(yb > ya)) continue;
        const double xa = x_at(ya), xb = x_at(yb);
        auto piece = [&](double x0, double y0, double x1, double y1) {
            double mid = 0.5 * (x0 + x1);
            if (mid >= w) return;
            if (mid <= 0)
                fn(j, 0, 0.0, y0, 0.0, y1, sign);  // left of the grid: on its left side
            else
                fn(j, std::min(w - 1, int(mid)), x0, y0, x1, y1, sign);
        };
        if (xa == xb) {
            piece(xa, ya, xb, yb);
            continue;
        }
        // Cut at the column lines between xa and xb, in the edge's order; beyond the grid's
        // sides the edge is one piece.
        auto y_of = [&](double x) { return ya + (yb - ya) * ((x - xa) / (xb - xa)); };
        const bool right = xb > xa;
        double x = xa, y = ya;
        while (true) {
            double next;
            if (right)
                next = x < 0 ? 0.0 : x >= w ? INFINITY : std::floor(x) + 1;
            else
                next = x > w ? double(w) : x <= 0 ? -INFINITY : std::ceil(x) - 1;
            const bool last = right ? next >= xb : next <= xb;
            const double nx = last ? xb : next, ny = last ? yb : y_of(nx);
            piece(x, y, nx, ny);
            if (last) break;
            x = nx;
            y = ny;
        }
    }
}

// The signed area of polygon p (positive counter-clockwise).
inline double signed_area(const Vec2* p, int n) {
    double a = 0;
    for (int q = 0; q < n; ++q) {
        const Vec2 u = p[q], v = p[(q + 1) % n];
        a += u.x * v.y - v.x * u.y;
    }
    return 0.5 * a;
}

// Covered area per cell of a w x h grid, summed over polygons, twice: as it is, and with
// each polygon's weight (a mesh chart's coverage and the surface area it stands for).
class AreaRaster {
  public:
    AreaRaster(int w, int h) : w_(w), h_(h), acc_(2 * size_t(w + 1) * size_t(h), 0.0) {}
    // Adds polygon p's area in each cell (either winding), and weight times it.
    void add_polygon(const Vec2* p, int n, double weight) {
        const double area = signed_area(p, n);
        if (area == 0) return;
        // Walked as below, a counter-clockwise polygon adds minus its area.
        const double sign = area > 0 ? -1 : 1;
        for (int q = 0; q < n; ++q)
            walk_edge(p[q], p[(q + 1) % n], w_, h_,
                      [&](int j, int k, double x0, double y0, double x1, double y1, double s) {
                          const double dy = s * sign * (y1 - y0);
                          const double own = dy * (k + 1 - 0.5 * (x0 + x1));
                          double* cell = &acc_[2 * (size_t(j) * size_t(w_ + 1) + size_t(k))];
                          cell[0] += own;
                          cell[1] += weight * own;
                          cell[2] += dy - own;
                          cell[3] += weight * (dy - own);
                      });
    }
    // Adds `area`, and weight times it, to cell (i, j) alone.
    void add_to_cell(int i, int j, double area, double weight) {
        double* cell = &acc_[2 * (size_t(j) * size_t(w_ + 1) + size_t(i))];
        cell[0] += area;
        cell[1] += weight * area;
        cell[2] -= area;
        cell[3] -= weight * area;
    }
    // Each cell's totals, row-major (index j * w + i): the area, and the weighted area if
    // asked for.
    void resolve(std::vector<double>& area, std::vector<double>* weighted) const {
        area.assign(size_t(w_) * size_t(h_), 0.0);
        if (weighted) weighted->assign(area.size(), 0.0);
        for (int j = 0; j < h_; ++j) {
            const double* row = &acc_[2 * size_t(j) * size_t(w_ + 1)];
            double run = 0, run_w = 0;
            for (int i = 0; i < w_; ++i) {
                const size_t at = size_t(j) * size_t(w_) + size_t(i);
                run += row[2 * i];
                run_w += row[2 * i + 1];
                area[at] = run;
                if (weighted) (*weighted)[at] = run_w;
            }
        }
    }

  private:
    int w_, h_;
    std::vector<double> acc_;  // per cell (w + 1 per row): area, weighted area
};

// A polygon's (or a cell's) area and moments: the integrals of 1, x, y and x y over it.
struct Moments2 {
    double a = 0, x = 0, y = 0, xy = 0;
    Moments2& operator+=(const Moments2& o) {
        a += o.a;
        x += o.x;
        y += o.y;
        xy += o.xy;
        return *this;
    }
};

// The moments of polygon p, times weight (either winding).
inline Moments2 polygon_moments(const Vec2* p, int n, double weight) {
    Moments2 m;
    for (int q = 0; q < n; ++q) {
        const Vec2 u = p[q], v = p[(q + 1) % n];
        const double c = u.x * v.y - v.x * u.y;
        m.a += c;
        m.x += c * (u.x + v.x);
        m.y += c * (u.y + v.y);
        m.xy += c * (u.x * v.y + 2 * u.x * u.y + 2 * v.x * v.y + v.x * u.y);
    }
    const double s = (m.a < 0 ? -1 : 1) * weight;
    return {s * m.a / 2, s * m.x / 6, s * m.y / 6, s * m.xy / 24};
}

// Moments2 per cell of an N x N grid, summed over polygons with weights.
template <int N>
class MomentRaster {
  public:
    void add_polygon(const Vec2* p, int n, double weight) {
        const double area = signed_area(p, n);
        if (area == 0) return;
        const double wgt = area > 0 ? -weight : weight;
        for (int q = 0; q < n; ++q)
            walk_edge(p[q], p[(q + 1) % n], N, N,
                      [&](int j, int k, double x0, double y0, double x1, double y1, double s) {
                          // The region right of the piece within its cell, and the row's
                          // height it spans in every cell further right (whose x moments
                          // follow from its others: the cell's full width is there).
                          const double c = s * wgt, dy = y1 - y0, dx = x1 - x0, r = k + 1;
                          // Integrals over the piece of y x(y), and of y x(y)^2.
                          const double yx =
                              dy * (y0 * x0 + 0.5 * (y0 * dx + x0 * dy) + dy * dx / 3);
                          const double yxx =
                              dy * (x0 * x0 * (y0 + 0.5 * dy) + 2 * x0 * dx * (0.5 * y0 + dy / 3) +
                                    dx * dx * (y0 / 3 + 0.25 * dy));
                          const double ym = dy * 0.5 * (y0 + y1);  // the integral of y
                          Moments2& own = own_[size_t(j)][size_t(k)];
                          own.a += c * dy * (r - 0.5 * (x0 + x1));
                          own.x += c * 0.5 * dy * (r * r - (x0 * x0 + x0 * x1 + x1 * x1) / 3);
                          own.y += c * (r * ym - yx);
                          own.xy += c * 0.5 * (r * r * ym - yxx);
                          Strip& right = right_[size_t(j)][size_t(k + 1)];
                          right.a += c * dy;
                          right.y += c * ym;
                      });
    }
    // Adds moments m to cell (k, j) alone (a piece known to lie in it).
    void add_to_cell(int k, int j, const Moments2& m) { own_[size_t(j)][size_t(k)] += m; }
    // Cell (k, j)'s moments, at [j][k].
    std::array<std::array<Moments2, N>, N> resolve() const {
        std::array<std::array<Moments2, N>, N> out{};
        for (int j = 0; j < N; ++j) {
            double run_a = 0, run_y = 0;
            for (int k = 0; k < N; ++k) {
                run_a += right_[size_t(j)][size_t(k)].a;
                run_y += right_[size_t(j)][size_t(k)].y;
                const Moments2& o = own_[size_t(j)][size_t(k)];
                const double xc = k + 0.5;
                out[size_t(j)][size_t(k)] = {o.a + run_a, o.x + run_a * xc, o.y + run_y,
                                             o.xy + run_y * xc};
            }
        }
        return out;
    }

  private:
    struct Strip {
        double a = 0, y = 0;
    };
    std::array<std::array<Moments2, N>, N> own_{};
    std::array<std::array<Strip, N + 1>, N> right_{};
};

}  // namespace penumbra
