#include "maps/parameterisation.h"

#include <algorithm>
#include <bit>
#include <cassert>
#include <functional>
#include <numeric>
#include <span>

#include "core/parallel.h"
#include "maps/cell_raster.h"
#include "maps/resolution.h"

namespace penumbra {

namespace {

// Charts of a mesh atlas are separated by a ring of unused texels (ALGORITHM.md section 5) so
// that nothing reading the atlas image with a filter mixes unrelated triangles; splats and
// lookups never leave their chart anyway.
constexpr int kGutter = 1;
// Border texels' effective areas are integrated on kSubcells^2 sub-cells (an even count, so the
// sub-cell edges include the texel-centre lines where the bilinear basis has its kinks).
constexpr int kSubcells = 8;
// Plans beyond this many texels are not built at all; the memory cap reports them.
constexpr double kMaxPlannedTexels = 0x1p36;
constexpr double kMaxSide = 0x1p26;

// --- Convex polygons cut along the grid lines ---------------------------------

constexpr int kMaxClipCorners = 72;

template <int N>
struct ClipPoly {
    int n = 0;
    std::array<Vec2, N> p;
};

// Area and centroid of a convex polygon (a piece that needs no clipping).
double polygon_area(const Vec2* pts, int count, Vec2* centroid) {
    double area2 = 0, cx = 0, cy = 0;
    for (int i = 0; i < count; ++i) {
        Vec2 p = pts[i], q = pts[(i + 1) % count];
        double c = p.x * q.y - q.x * p.y;
        area2 += c;
        cx += (p.x + q.x) * c;
        cy += (p.y + q.y) * c;
    }
    if (area2 == 0) return 0;
    if (centroid) *centroid = {cx / (3 * area2), cy / (3 * area2)};
    return std::abs(area2) * 0.5;
}

// Where the horizontal line at height y crosses a convex polygon: [lo, hi], empty (lo > hi)
// if it misses.
void row_span(const Vec2* pts, int count, double y, double& lo, double& hi) {
    lo = INFINITY;
    hi = -INFINITY;
    for (int i = 0; i < count; ++i) {
        Vec2 a = pts[i], b = pts[(i + 1) % count];
        if ((a.y - y) * (b.y - y) > 0) continue;
        if (a.y == b.y) {
            lo = std::min({lo, a.x, b.x});
            hi = std::max({hi, a.x, b.x});
            continue;
        }
        double x = a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x);
        lo = std::min(lo, x);
        hi = std::max(hi, x);
    }
}

// --- Planar charts ---------------------------------------------------------------------------

// The grid of a chart whose (s, t) bounds about o are [umin, umax] x [vmin, vmax]: whole
// texels of nominal size h stretched to fit the bounds exactly, plus `gutter` texels all round.
// `texels` receives the planned count; false (and c's grid unset) where a side would exceed
// kMaxSide.
bool fit_grid(PlanarChart& c, Vec3 o, double umin, double umax, double vmin, double vmax, double h,
              int gutter, double* texels) {
    double lu = umax - umin, lv = vmax - vmin;
    double w = std::max(1.0, std::ceil(lu / h - 1e-9));
    double hh = std::max(1.0, std::ceil(lv / h - 1e-9));
    *texels = (w + 2 * gutter) * (hh + 2 * gutter);
    if (w > kMaxSide || hh > kMaxSide) return false;
    c.hu = lu > 0 ? lu / w : h;
    c.hv = lv > 0 ? lv / hh : h;
    c.rect = {0, 0, int(w) + 2 * gutter, int(hh) + 2 * gutter};
    c.origin = o + c.s * (umin - gutter * c.hu) + c.t * (vmin - gutter * c.hv);
    return true;
}

// Builds a chart for convex pieces (world corners, flattened with `starts`) in the plane with
// normal n, x axis along `s_dir`. Texels are h x h nominally; the grid is stretched to fit the
// domain's bounding box exactly (hu = Lu / W, hv = Lv / H, so texels are square to within a
// factor 1 + 1/min(W, H)), which leaves rectangles with no partially covered texels at all.
PlanarChart make_chart(const std::vector<Vec3>& points, const std::vector<int>& starts, Vec3 n,
                       Vec3 s_dir, double h, int gutter, double* texels) {
    PlanarChart c;
    c.n = n;
    c.s = normalize(s_dir - n * dot(s_dir, n));
    c.t = cross(n, c.s);
    Vec3 o = points[0];
    double umin = INFINITY, umax = -INFINITY, vmin = INFINITY, vmax = -INFINITY;
    std::vector<Vec2> uv(points.size());
    for (size_t k = 0; k < points.size(); ++k) {
        uv[k] = {dot(points[k] - o, c.s), dot(points[k] - o, c.t)};
        umin = std::min(umin, uv[k].x);
        umax = std::max(umax, uv[k].x);
        vmin = std::min(vmin, uv[k].y);
        vmax = std::max(vmax, uv[k].y);
    }
    if (!fit_grid(c, o, umin, umax, vmin, vmax, h, gutter, texels)) return c;
    c.piece_points.resize(points.size());
    for (size_t k = 0; k < points.size(); ++k)
        c.piece_points[k] = {(uv[k].x - umin) / c.hu + gutter, (uv[k].y - vmin) / c.hv + gutter};
    c.piece_start = starts;
    return c;
}

// Records piece edge q (from corner q to the next corner of its piece) as a chart border,
// oriented with the piece on its left. Scaling by hu, hv > 0 keeps the orientation, so "left"
// holds in texel and in world coordinates alike.
void add_border(PlanarChart& c, int piece, int q) {
    int first = c.piece_start[size_t(piece)], end = c.piece_start[size_t(piece + 1)];
    Vec2 a = c.piece_points[size_t(q)], b = c.piece_points[size_t(q + 1 < end ? q + 1 : first)];
    Vec2 centroid{0, 0};
    for (int k = first; k < end; ++k) centroid = centroid + c.piece_points[size_t(k)];
    centroid = centroid * (1.0 / (end - first));
    double side = (b.x - a.x) * (centroid.y - a.y) - (b.y - a.y) * (centroid.x - a.x);
    c.borders.push_back(side >= 0 ? ChartBorder{a, b} : ChartBorder{b, a});
}

void plan_polygon(SurfaceMap& m, const Surface& s, double h) {
    const std::vector<Vec3>& poly = s.polygon;
    // The longest edge as the x axis: a rectangle's grid then matches its sides.
    size_t best = 0;
    for (size_t k = 0; k < poly.size(); ++k)
        if (length_squared(poly[(k + 1) % poly.size()] - poly[k]) >
            length_squared(poly[(best + 1) % poly.size()] - poly[best]))
            best = k;
    Vec3 n = normalize(cross(poly[1] - poly[0], poly[2] - poly[0]));
    double texels = 0;
    PlanarChart c = make_chart(poly, {0, int(poly.size())}, n,
                               poly[(best + 1) % poly.size()] - poly[best], h, 0, &texels);
    m.planned_texels = texels;
    if (c.rect.w == 0) return;
    for (int q = 0; q < int(poly.size()); ++q) add_border(c, 0, q);
    m.width = c.rect.w;
    m.height = c.rect.h;
    m.charts.push_back(std::move(c));
}

// --- Mesh charts -----------------------------------------------------------------------------

// A triangle whose doubled area is under 1e-14 L^2 (L the mesh's extent, map_extent) is
// degenerate (no chart, no texels): a sliver far below any texel, its normal noise.
constexpr double kDegenerateArea = 1e-14;
// A triangle within this of its chart's plane in cosine projects at exactly its own area:
// flat meshes written with float coordinates keep the flat charts' exact texel areas.
constexpr double kFlatCos = 1 - 1e-9;
// Chart outlines are simplified (Douglas-Peucker) to within this many texels: a dense
// mesh's outline is a staircase of edges far shorter than a texel, and a kernel near it
// should fold back across the line the staircase follows, once, not across each step.
constexpr double kOutlineTolerance = 0.25;
// Triangles are handed out to threads in blocks of this many.
constexpr size_t kBlock = 1 << 16;

void for_blocks(size_t count, const std::function<void(size_t, size_t)>& body) {
    parallel_for((count + kBlock - 1) / kBlock, 0,
                 [&](size_t b) { body(b * kBlock, std::min(count, (b + 1) * kBlock)); });
}

struct MeshNormals {
    std::vector<Vec3> normal;
    std::vector<uint8_t> degenerate;
};

MeshNormals triangle_normals(const Surface& s, double extent) {
    const auto& tris = s.mesh_triangles;
    const auto& verts = s.mesh_vertices;
    MeshNormals out{std::vector<Vec3>(tris.size()), std::vector<uint8_t>(tris.size())};
    for_blocks(tris.size(), [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) {
            Vec3 c = cross(verts[size_t(tris[i][1])] - verts[size_t(tris[i][0])],
                           verts[size_t(tris[i][2])] - verts[size_t(tris[i][0])]);
            double len = length(c);
            out.degenerate[i] = !(len > kDegenerateArea * extent * extent);
            out.normal[i] = out.degenerate[i] ? Vec3(0, 0, 1) : c / len;
        }
    });
    return out;
}

// The triangle across each edge (edge k from corner k to corner k + 1), or -1 where the edge
// is used by one triangle only or by more than two (those edges are chart borders).
std::vector<int> triangle_neighbours(const Surface& s, const MeshNormals& mn) {
    const auto& tris = s.mesh_triangles;
    size_t nv = s.mesh_vertices.size(), nt = tris.size();
    // Triangles around each vertex, in index order.
    std::vector<uint32_t> first(nv + 1, 0);
    for (size_t t = 0; t < nt; ++t)
        if (!mn.degenerate[t])
            for (int k = 0; k < 3; ++k) ++first[size_t(tris[t][size_t(k)]) + 1];
    for (size_t v = 0; v < nv; ++v) first[v + 1] += first[v];
    std::vector<uint32_t> around(first[nv]);
    {
        std::vector<uint32_t> fill(first.begin(), first.end() - 1);
        for (size_t t = 0; t < nt; ++t)
            if (!mn.degenerate[t])
                for (int k = 0; k < 3; ++k)
                    around[fill[size_t(tris[t][size_t(k)])]++] = uint32_t(t);
    }
    std::vector<int> nb(3 * nt, -1);
    for_blocks(nt, [&](size_t b, size_t e) {
        for (size_t t = b; t < e; ++t) {
            if (mn.degenerate[t]) continue;
            for (int k = 0; k < 3; ++k) {
                int a = tris[t][size_t(k)], c = tris[t][size_t((k + 1) % 3)];
                int found = -1, count = 0;
                for (uint32_t q = first[size_t(a)]; q < first[size_t(a) + 1]; ++q) {
                    uint32_t u = around[q];
                    if (u == t) continue;
                    const auto& tu = tris[u];
                    if (tu[0] == c || tu[1] == c || tu[2] == c) {
                        found = int(u);
                        ++count;
                    }
                }
                if (count == 1) nb[3 * t + size_t(k)] = found;
            }
        }
    });
    return nb;
}

// A chart's outline as loops of vertex indices with the chart on their left: its triangles'
// edges (in their own direction: the triangles wind counter-clockwise about the axis, which
// their normals are within 90 degrees of) that have no neighbour in the chart, chained.
struct Loop {
    std::vector<int> vertices, across;
};

void chart_loops(const Surface& s, const MeshCharts& mc, const MeshNormals& mn,
                 const std::vector<int>& nb, int c, std::vector<Loop>& loops) {
    const auto& tris = s.mesh_triangles;
    const double seam_cos = std::cos(kSeamDegrees * kPi / 180);
    struct Edge {
        int from, to, across;
        bool operator<(const Edge& o) const {
            return from != o.from ? from < o.from : to != o.to ? to < o.to : across < o.across;
        }
    };
    std::vector<Edge> edges;  // sorted by `from`
    for (int q = mc.start[size_t(c)]; q < mc.start[size_t(c) + 1]; ++q) {
        int t = mc.tris[size_t(q)];
        for (int k = 0; k < 3; ++k) {
            int u = nb[3 * size_t(t) + size_t(k)];
            if (u >= 0 && mc.chart_of[size_t(u)] == c) continue;
            int across = u >= 0 && dot(mn.normal[size_t(t)], mn.normal[size_t(u)]) >= seam_cos
                             ? mc.chart_of[size_t(u)]
                             : -1;
            edges.push_back(
                {tris[size_t(t)][size_t(k)], tris[size_t(t)][size_t((k + 1) % 3)], across});
        }
    }
    std::sort(edges.begin(), edges.end());
    std::vector<uint8_t> used(edges.size(), 0);
    for (size_t e0 = 0; e0 < edges.size(); ++e0) {
        if (used[e0]) continue;
        Loop loop;
        size_t e = e0;
        while (true) {
            used[e] = 1;
            loop.vertices.push_back(edges[e].from);
            loop.across.push_back(edges[e].across);
            int to = edges[e].to;
            // The next unused edge from `to` (at a pinch vertex, the first in order).
            auto it = std::lower_bound(edges.begin(), edges.end(), Edge{to, INT32_MIN, INT32_MIN});
            size_t next = edges.size();
            for (; it != edges.end() && it->from == to; ++it)
                if (!used[size_t(it - edges.begin())]) {
                    next = size_t(it - edges.begin());
                    break;
                }
            if (next == edges.size()) break;  // back at the start (or an open chain)
            e = next;
        }
        loops.push_back(std::move(loop));
    }
}

// Charts of at most kSmallChart triangles (the growth leaves them where the cone runs out, at
// a latitude-longitude sphere's poles, say) join the neighbouring chart, of more triangles,
// whose axis is nearest their normals, if all are within kMergeConeDegrees of it: a seam
// around a chart of a few triangles costs more (kernels cross it at a steep angle between
// grids stretched differently) than the projection's larger tilt, whose area is exact anyway.
// Linear; the remaining charts keep their order.
constexpr int kSmallChart = 4;

void merge_small_charts(MeshCharts& mc, const MeshNormals& mn, const std::vector<int>& nb) {
    size_t nt = mc.chart_of.size(), charts = mc.axis.size();
    std::vector<int> size(charts, 0);
    for (size_t t = 0; t < nt; ++t)
        if (mc.chart_of[t] >= 0) ++size[size_t(mc.chart_of[t])];
    std::vector<std::vector<int>> members(charts);
    for (size_t t = 0; t < nt; ++t)
        if (mc.chart_of[t] >= 0 && size[size_t(mc.chart_of[t])] <= kSmallChart)
            members[size_t(mc.chart_of[t])].push_back(int(t));
    const double cos_merge = std::cos(kMergeConeDegrees * kPi / 180);
    std::vector<int> into(charts);
    std::iota(into.begin(), into.end(), 0);
    for (size_t c = 0; c < charts; ++c) {
        if (members[c].empty()) continue;
        int best = -1;
        double best_cos = cos_merge;
        for (int t : members[c])
            for (int k = 0; k < 3; ++k) {
                int u = nb[3 * size_t(t) + size_t(k)];
                if (u < 0) continue;
                int d = mc.chart_of[size_t(u)];
                if (d < 0 || d == int(c) || size[size_t(d)] <= kSmallChart) continue;
                double worst = 1;
                for (int v : members[c])
                    worst = std::min(worst, dot(mn.normal[size_t(v)], mc.axis[size_t(d)]));
                if (worst > best_cos || (worst == best_cos && best >= 0 && d < best)) {
                    best = d;
                    best_cos = worst;
                }
            }
        if (best >= 0) into[c] = best;
    }
    // Renumber the charts left, in order.
    std::vector<int> id(charts, -1);
    std::vector<Vec3> axis;
    for (size_t c = 0; c < charts; ++c)
        if (into[c] == int(c)) {
            id[c] = int(axis.size());
            axis.push_back(mc.axis[c]);
        }
    for (size_t t = 0; t < nt; ++t)
        if (mc.chart_of[t] >= 0) mc.chart_of[t] = id[size_t(into[size_t(mc.chart_of[t])])];
    mc.axis = std::move(axis);
}

// Whether a chart's triangles, projected along its axis, cover some point twice: rasterised
// on a grid of cells about a triangle's size (cell_raster.h), a cell with more than its own
// area. A chart grown within its cone is a height field over its plane unless it winds round
// (a ramp past a full turn), and then its layers would share texels.
bool overlaps_itself(const Surface& s, const std::vector<int>& tris, Vec3 axis) {
    if (tris.size() < 2) return false;
    const Frame f(axis);
    std::vector<std::array<Vec2, 3>> p(tris.size());
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY, area = 0;
    for (size_t k = 0; k < tris.size(); ++k) {
        const auto& tri = s.mesh_triangles[size_t(tris[k])];
        for (int q = 0; q < 3; ++q) {
            Vec3 v = s.mesh_vertices[size_t(tri[size_t(q)])];
            p[k][size_t(q)] = {dot(v, f.s), dot(v, f.t)};
            x0 = std::min(x0, p[k][size_t(q)].x);
            y0 = std::min(y0, p[k][size_t(q)].y);
            x1 = std::max(x1, p[k][size_t(q)].x);
            y1 = std::max(y1, p[k][size_t(q)].y);
        }
        area += std::abs(signed_area(p[k].data(), 3));
    }
    // Cells of about one triangle's projected area, at most four per triangle.
    const double box = std::max((x1 - x0) * (y1 - y0), 1e-300);
    const double cells = std::clamp(box / std::max(area / double(tris.size()), 1e-300), 1.0,
                                    4.0 * double(tris.size()) + 64);
    const double cell = std::sqrt(box / cells);
    const int w = std::max(1, int(std::ceil((x1 - x0) / cell))),
              h = std::max(1, int(std::ceil((y1 - y0) / cell)));
    AreaRaster raster(w, h);
    for (auto& t : p) {
        for (Vec2& v : t) v = {(v.x - x0) / cell, (v.y - y0) / cell};
        raster.add_polygon(t.data(), 3, 1);
    }
    std::vector<double> cov;
    raster.resolve(cov, nullptr);
    return std::any_of(cov.begin(), cov.end(), [](double a) { return a > 1 + 1e-6; });
}

// Splits every chart that overlaps itself, until none does: the first half of its triangles
// in breadth-first order from its first one stays, and each edge-connected part of the rest
// becomes a chart of its own, with the same axis. New charts are numbered after the others.
void split_overlapping_charts(MeshCharts& mc, const Surface& s, const std::vector<int>& nb) {
    size_t nt = mc.chart_of.size();
    std::vector<std::vector<int>> members(mc.axis.size());
    for (size_t t = 0; t < nt; ++t)
        if (mc.chart_of[t] >= 0) members[size_t(mc.chart_of[t])].push_back(int(t));
    std::vector<int> work(members.size());
    std::iota(work.begin(), work.end(), 0);
    std::vector<uint8_t> overlapping(members.size(), 0);
    std::vector<int> queue, rest;
    while (!work.empty()) {
        overlapping.assign(mc.axis.size(), 0);
        parallel_for(work.size(), 0, [&](size_t k) {
            int c = work[k];
            overlapping[size_t(c)] = overlaps_itself(s, members[size_t(c)], mc.axis[size_t(c)]);
        });
        std::vector<int> next;
        for (int c : work) {
            if (!overlapping[size_t(c)]) continue;
            // Breadth-first from the chart's first triangle, within the chart.
            std::vector<int>& m = members[size_t(c)];
            const int half = int(m.size() / 2);
            queue.assign(1, m[0]);
            mc.chart_of[size_t(m[0])] = -2;  // visiting
            for (size_t head = 0; head < queue.size() && int(queue.size()) < half; ++head)
                for (int q = 0; q < 3 && int(queue.size()) < half; ++q) {
                    int u = nb[3 * size_t(queue[head]) + size_t(q)];
                    if (u < 0 || mc.chart_of[size_t(u)] != c) continue;
                    mc.chart_of[size_t(u)] = -2;
                    queue.push_back(u);
                }
            for (int t : queue) mc.chart_of[size_t(t)] = c;
            rest.clear();
            std::sort(queue.begin(), queue.end());
            for (int t : m)
                if (!std::binary_search(queue.begin(), queue.end(), t)) rest.push_back(t);
            m = queue;
            next.push_back(c);
            // The rest, part by part: marked -3 until a part takes it.
            for (int t : rest) mc.chart_of[size_t(t)] = -3;
            for (int seed : rest) {
                if (mc.chart_of[size_t(seed)] != -3) continue;
                int d = int(mc.axis.size());
                mc.axis.push_back(mc.axis[size_t(c)]);
                members.emplace_back();
                std::vector<int> part(1, seed);
                mc.chart_of[size_t(seed)] = d;
                for (size_t head = 0; head < part.size(); ++head)
                    for (int q = 0; q < 3; ++q) {
                        int u = nb[3 * size_t(part[head]) + size_t(q)];
                        if (u < 0 || mc.chart_of[size_t(u)] != -3) continue;
                        mc.chart_of[size_t(u)] = d;
                        part.push_back(u);
                    }
                std::sort(part.begin(), part.end());
                members.back() = std::move(part);
                next.push_back(d);
            }
        }
        work = std::move(next);
    }
}

PlanarChart chart_axes(const Surface& s, const MeshCharts& mc, int ci, Vec3* o,
                       std::array<double, 4>* bounds);

MeshCharts grow_charts(const Surface& s) {
    const auto& tris = s.mesh_triangles;
    const auto& verts = s.mesh_vertices;
    size_t nt = tris.size();
    double extent = std::max(map_extent(s), 1e-300);
    MeshNormals mn = triangle_normals(s, extent);
    std::vector<int> nb = triangle_neighbours(s, mn);
    MeshCharts mc;
    mc.chart_of.assign(nt, -1);
    const double cos_cone = std::cos(kChartConeDegrees * kPi / 180);
    std::vector<int> queue;
    for (size_t seed = 0; seed < nt; ++seed) {
        if (mn.degenerate[seed] || mc.chart_of[seed] >= 0) continue;
        int c = mc.count();
        Vec3 axis = mn.normal[seed];
        mc.axis.push_back(axis);
        mc.chart_of[seed] = c;
        queue.assign(1, int(seed));
        for (size_t head = 0; head < queue.size(); ++head) {
            size_t t = size_t(queue[head]);
            for (int k = 0; k < 3; ++k) {
                int u = nb[3 * t + size_t(k)];
                if (u < 0 || mc.chart_of[size_t(u)] >= 0) continue;
                if (dot(mn.normal[size_t(u)], axis) < cos_cone) continue;
                mc.chart_of[size_t(u)] = c;
                queue.push_back(u);
            }
        }
    }
    merge_small_charts(mc, mn, nb);
    split_overlapping_charts(mc, s, nb);
    // Each chart's triangles in index order.
    size_t charts = size_t(mc.count());
    mc.start.assign(charts + 1, 0);
    for (size_t t = 0; t < nt; ++t)
        if (mc.chart_of[t] >= 0) ++mc.start[size_t(mc.chart_of[t]) + 1];
    for (size_t c = 0; c < charts; ++c) mc.start[c + 1] += mc.start[c];
    mc.tris.resize(size_t(mc.start[charts]));
    {
        std::vector<int> fill(mc.start.begin(), mc.start.end() - 1);
        for (size_t t = 0; t < nt; ++t)
            if (mc.chart_of[t] >= 0) mc.tris[size_t(fill[size_t(mc.chart_of[t])]++)] = int(t);
    }
    // The x axis: the longest outline edge (the lowest vertex pair among equals), from its
    // lower vertex index to its higher; a rectangle's grid then matches its sides.
    mc.x_dir.assign(charts, Vec3(0.0));
    std::vector<std::vector<Loop>> loops(charts);
    parallel_for(charts, 0, [&](size_t c) {
        chart_loops(s, mc, mn, nb, int(c), loops[c]);
        double best = -1;
        uint64_t best_key = 0;
        for (const Loop& loop : loops[c])
            for (size_t q = 0; q < loop.vertices.size(); ++q) {
                int a = loop.vertices[q], b = loop.vertices[(q + 1) % loop.vertices.size()];
                int lo = std::min(a, b), hi = std::max(a, b);
                Vec3 e = verts[size_t(hi)] - verts[size_t(lo)];
                double l2 = length_squared(e);
                uint64_t key = uint64_t(uint32_t(lo)) << 32 | uint32_t(hi);
                if (l2 > best || (l2 == best && key < best_key)) {
                    best = l2;
                    best_key = key;
                    mc.x_dir[c] = e;
                }
            }
        if (!(best > 0)) mc.x_dir[c] = Frame(mc.axis[c]).s;
    });
    mc.bounds.resize(charts);
    parallel_for(charts, 0, [&](size_t c) {
        Vec3 o;
        chart_axes(s, mc, int(c), &o, &mc.bounds[c]);
    });
    for (size_t c = 0; c < charts; ++c) {
        for (const Loop& loop : loops[c]) {
            mc.loop_vertices.insert(mc.loop_vertices.end(), loop.vertices.begin(),
                                    loop.vertices.end());
            mc.loop_across.insert(mc.loop_across.end(), loop.across.begin(), loop.across.end());
            mc.loop_start.push_back(int(mc.loop_vertices.size()));
        }
        mc.chart_loops.push_back(int(mc.loop_start.size()) - 1);
    }
    return mc;
}

// Douglas-Peucker on the closed polygon `p`: the indices of the corners kept, the outline
// within `tol` of them. Corners where `tag` (of the edge leaving each corner) changes are
// kept, so every simplified edge stands for edges of one tag.
std::vector<size_t> simplify_loop(const std::vector<Vec2>& p, const std::vector<int>& tag,
                                  double tol) {
    size_t n = p.size();
    std::vector<size_t> all(n);
    std::iota(all.begin(), all.end(), size_t(0));
    if (n <= 3) return all;
    // Corner 0, the corner farthest from it, and the tag changes.
    size_t far = 0;
    double best = -1;
    for (size_t k = 1; k < n; ++k) {
        Vec2 d = p[k] - p[0];
        double d2 = d.x * d.x + d.y * d.y;
        if (d2 > best) {
            best = d2;
            far = k;
        }
    }
    std::vector<uint8_t> keep(n, 0);
    keep[0] = keep[far] = 1;
    for (size_t k = 0; k < n; ++k)
        if (tag[k] != tag[(k + n - 1) % n]) keep[k] = 1;
    std::vector<std::pair<size_t, size_t>> stack;
    for (size_t a = 0; a < n;) {
        size_t b = a + 1;
        while (b < n && !keep[b]) ++b;
        stack.push_back({a, b});  // b == n stands for corner 0
        a = b;
    }
    while (!stack.empty()) {
        auto [a, b] = stack.back();
        stack.pop_back();
        if (b - a < 2) continue;
        Vec2 pa = p[a], pb = p[b % n], e = pb - pa;
        double len = std::sqrt(e.x * e.x + e.y * e.y);
        size_t worst = a;
        double dmax = -1;
        for (size_t k = a + 1; k < b; ++k) {
            Vec2 d = p[k] - pa;
            double dist =
                len > 0 ? std::abs(e.x * d.y - e.y * d.x) / len : std::sqrt(d.x * d.x + d.y * d.y);
            if (dist > dmax) {
                dmax = dist;
                worst = k;
            }
        }
        if (dmax > tol) {
            keep[worst] = 1;
            stack.push_back({a, worst});
            stack.push_back({worst, b});
        }
    }
    std::vector<size_t> out;
    for (size_t k = 0; k < n; ++k)
        if (keep[k]) out.push_back(k);
    return out.size() >= 3 ? out : all;
}

// Chart c of a mesh at texel size h: the bounding rectangle of its triangles projected along
// its axis (x along x_dir), stretched to whole texels as make_chart does, with a gutter; the
// outline simplified in texel coordinates. `texels` receives its planned texel count.
// Chart c's plane axes (x along x_dir), its origin (its first triangle's first vertex), and,
// with `bounds`, its triangles' bounds along those axes.
PlanarChart chart_axes(const Surface& s, const MeshCharts& mc, int ci, Vec3* o,
                       std::array<double, 4>* bounds) {
    const auto& tris = s.mesh_triangles;
    const auto& verts = s.mesh_vertices;
    PlanarChart c;
    c.n = mc.axis[size_t(ci)];
    Vec3 sd = mc.x_dir[size_t(ci)];
    c.s = normalize(sd - c.n * dot(sd, c.n));
    c.t = cross(c.n, c.s);
    const int first = mc.tris[size_t(mc.start[size_t(ci)])];
    *o = verts[size_t(tris[size_t(first)][0])];
    if (!bounds) return c;
    double umin = INFINITY, umax = -INFINITY, vmin = INFINITY, vmax = -INFINITY;
    for (int q = mc.start[size_t(ci)]; q < mc.start[size_t(ci) + 1]; ++q)
        for (int k = 0; k < 3; ++k) {
            Vec3 d = verts[size_t(tris[size_t(mc.tris[size_t(q)])][size_t(k)])] - *o;
            double u = dot(d, c.s), v = dot(d, c.t);
            umin = std::min(umin, u);
            umax = std::max(umax, u);
            vmin = std::min(vmin, v);
            vmax = std::max(vmax, v);
        }
    *bounds = {umin, umax, vmin, vmax};
    return c;
}

PlanarChart mesh_chart(const Surface& s, const MeshCharts& mc, int ci, double h, double* texels) {
    const auto& verts = s.mesh_vertices;
    Vec3 o;
    PlanarChart c = chart_axes(s, mc, ci, &o, nullptr);
    const auto& [umin, umax, vmin, vmax] = mc.bounds[size_t(ci)];
    if (!fit_grid(c, o, umin, umax, vmin, vmax, h, kGutter, texels)) return c;
    std::vector<Vec2> pts;
    std::vector<int> across;
    for (int l = mc.chart_loops[size_t(ci)]; l < mc.chart_loops[size_t(ci) + 1]; ++l) {
        pts.clear();
        across.clear();
        for (int q = mc.loop_start[size_t(l)]; q < mc.loop_start[size_t(l) + 1]; ++q) {
            Vec3 d = verts[size_t(mc.loop_vertices[size_t(q)])] - c.origin;
            pts.push_back({dot(d, c.s) / c.hu, dot(d, c.t) / c.hv});
            across.push_back(mc.loop_across[size_t(q)]);
        }
        std::vector<size_t> kept = simplify_loop(pts, across, kOutlineTolerance);
        for (size_t q = 0; q < kept.size(); ++q)
            if (kept.size() > 2 || q == 0)
                c.borders.push_back(
                    {pts[kept[q]], pts[kept[(q + 1) % kept.size()]], across[kept[q]]});
    }
    return c;
}

// Shelf packing of a mesh's charts into one atlas, tallest charts first.
void pack_charts(SurfaceMap& m, double total_texels) {
    std::vector<int> order(m.charts.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) {
        const GridRect &ra = m.charts[size_t(a)].rect, &rb = m.charts[size_t(b)].rect;
        if (ra.h != rb.h) return ra.h > rb.h;
        if (ra.w != rb.w) return ra.w > rb.w;
        return a < b;
    });
    int max_w = 1;
    for (const auto& c : m.charts) max_w = std::max(max_w, c.rect.w);
    // 15% over the charts' area leaves room for the shelves' ragged ends.
    double atlas_w = std::max(double(max_w), std::ceil(std::sqrt(total_texels * 1.15)));
    int x = 0, y = 0, shelf = 0;
    for (int ci : order) {
        GridRect& r = m.charts[size_t(ci)].rect;
        if (x + r.w > atlas_w) {
            y += shelf;
            x = 0;
            shelf = 0;
        }
        r.x0 = x;
        r.y0 = y;
        x += r.w;
        shelf = std::max(shelf, r.h);
    }
    m.width = int(atlas_w);
    m.height = std::max(1, y + shelf);
    m.planned_texels = double(m.width) * double(m.height);
}

// Plans a mesh's map: its charts (segmenting it unless the segmentation is given), packed.
void plan_mesh(SurfaceMap& m, const Surface& s, double h, std::shared_ptr<const MeshCharts> mc) {
    m.mesh = mc ? std::move(mc) : segment_mesh(s);
    int count = m.mesh->count();
    m.charts.resize(size_t(count));
    std::vector<double> texels(size_t(count), 0.0);
    parallel_for(size_t(count), 0,
                 [&](size_t c) { m.charts[c] = mesh_chart(s, *m.mesh, int(c), h, &texels[c]); });
    double total = 0;
    bool unbuilt = false;
    for (int c = 0; c < count; ++c) {
        total += texels[size_t(c)];
        unbuilt = unbuilt || m.charts[size_t(c)].rect.w == 0;
    }
    if (unbuilt || total > kMaxPlannedTexels) {
        m.planned_texels = std::max(total, kMaxPlannedTexels + 1);
        return;
    }
    m.planned_texels = total;
    pack_charts(m, total);
}

// The pieces of a chart's domain in chart texel coordinates, each with its surface area per
// unit of chart area: a polygon's convex pieces (1), or a mesh chart's triangles projected
// along the axis (1 / cos of the angle between the triangle's normal and the axis).
// A mesh chart's triangles projected once for all the levels of its map: corners on the
// chart's plane relative to level 0's chart origin, and the area scale.
struct ProjectedTriangle {
    std::array<Vec2, 3> p;
    double scale;
};

struct ChartPieces {
    const SurfaceMap& m;
    const PlanarChart& c;
    const Surface& s;
    int ci;
    // If given: the chart's triangles (ProjectedTriangle), and where level 0's chart origin
    // lies in this level's chart texel coordinates.
    const std::vector<ProjectedTriangle>* projected = nullptr;
    Vec2 offset{0, 0};
    int count() const {
        return m.mesh ? m.mesh->start[size_t(ci) + 1] - m.mesh->start[size_t(ci)] : c.piece_count();
    }
    // Piece k's corners into `out` (count returned) and its area scale.
    int get(int k, Vec2* out, double* scale) const {
        if (!m.mesh) {
            int first = c.piece_start[size_t(k)], n = c.piece_start[size_t(k + 1)] - first;
            std::copy(c.piece_points.begin() + first, c.piece_points.begin() + first + n, out);
            *scale = 1;
            return n;
        }
        if (projected) {
            const ProjectedTriangle& t = (*projected)[size_t(k)];
            for (int q = 0; q < 3; ++q)
                out[q] = {t.p[size_t(q)].x / c.hu + offset.x, t.p[size_t(q)].y / c.hv + offset.y};
            *scale = t.scale;
            return 3;
        }
        const auto& tri =
            s.mesh_triangles[size_t(m.mesh->tris[size_t(m.mesh->start[size_t(ci)] + k)])];
        Vec3 v[3];
        for (int q = 0; q < 3; ++q) {
            v[q] = s.mesh_vertices[size_t(tri[size_t(q)])];
            Vec3 d = v[q] - c.origin;
            out[q] = {dot(d, c.s) / c.hu, dot(d, c.t) / c.hv};
        }
        Vec3 nrm = cross(v[1] - v[0], v[2] - v[0]);
        double cosine = dot(nrm, c.n) / length(nrm);
        *scale = cosine > kFlatCos ? 1.0 : 1 / std::max(cosine, 1e-3);
        return 3;
    }
};

// Splits a convex polygon along the line coordinate = value into the parts below and above it.
template <int N>
void split_plane(const ClipPoly<N>& in, ClipPoly<N>& below, ClipPoly<N>& above, bool y_axis,
                 double value) {
    below.n = above.n = 0;
    for (int i = 0; i < in.n; ++i) {
        Vec2 a = in.p[size_t(i)], b = in.p[size_t((i + 1) % in.n)];
        double fa = (y_axis ? a.y : a.x) - value, fb = (y_axis ? b.y : b.x) - value;
        if (fa <= 0) below.p[size_t(below.n++)] = a;
        if (fa >= 0) above.p[size_t(above.n++)] = a;
        if ((fa < 0 && fb > 0) || (fa > 0 && fb < 0)) {
            Vec2 x = a + (b - a) * (fa / (fa - fb));
            below.p[size_t(below.n++)] = x;
            above.p[size_t(above.n++)] = x;
        }
    }
}

// The cells [a0, a1] x [b0, b1] of the grid of square cells of side `step` with cell (0, 0)'s
// corner at o that convex polygon p (n corners, n + 4 <= N) reaches, each handed to
// fn(a, b, area, centroid). The polygon is cut into rows and each row into cells, one line at
// a time; cells wholly inside it (between its spans at the row's top and bottom) are not cut.
template <int N, typename Fn>
void slice_cells(const Vec2* p, int n, Vec2 o, double step, int a0, int a1, int b0, int b1,
                 const Fn& fn) {
    assert(n + 4 <= N);
    ClipPoly<N> rest, row, tmp, cell;
    rest.n = n;
    std::copy(p, p + n, rest.p.begin());
    split_plane(rest, tmp, row, true, o.y + b0 * step);
    rest = row;
    for (int b = b0; b <= b1 && rest.n >= 3; ++b) {
        double y0 = o.y + b * step, y1 = y0 + step;
        split_plane(rest, row, tmp, true, y1);
        rest = tmp;
        if (row.n < 3) continue;
        double lo0, hi0, lo1, hi1;
        row_span(p, n, y0, lo0, hi0);
        row_span(p, n, y1, lo1, hi1);
        double lo = std::max(lo0, lo1) + 1e-9, hi = std::min(hi0, hi1) - 1e-9;
        double cut = -INFINITY;  // row holds the part right of x = cut
        for (int a = a0; a <= a1 && row.n >= 3; ++a) {
            double x0 = o.x + a * step, x1 = x0 + step;
            if (x0 >= lo && x1 <= hi) {
                fn(a, b, step * step, Vec2{x0 + 0.5 * step, y0 + 0.5 * step});
                continue;
            }
            if (cut < x0) {
                split_plane(row, tmp, cell, false, x0);
                row = cell;
            }
            split_plane(row, cell, tmp, false, x1);
            row = tmp;
            cut = x1;
            if (cell.n < 3) continue;
            Vec2 centroid;
            double area = polygon_area(cell.p.data(), cell.n, &centroid);
            if (area > 0) fn(a, b, area, centroid);
        }
    }
}

// A chart's texels from here on are local: (i, j) of its rect, index j * w + i.
struct LocalGrid {
    int w, h;
    size_t at(int i, int j) const { return size_t(j) * size_t(w) + size_t(i); }
    size_t size() const { return size_t(w) * size_t(h); }
};

// Runs body(j) for the rows of a chart, in parallel when the chart is large enough to pay for
// it (one chart's rows, while other charts and maps run beside it).
void for_rows(const LocalGrid& g, const std::function<void(int)>& body) {
    constexpr size_t kParallelTexels = 1 << 16;
    if (g.size() < kParallelTexels) {
        for (int j = 0; j < g.h; ++j) body(j);
        return;
    }
    parallel_for(size_t(g.h), 0, [&](size_t j) { body(int(j)); });
}

// bilinear_taps within one chart, on its local validity (cov > 0): the same weights, without
// looking the texels up in the map. The point lies in a valid texel, so the sum is positive.
int local_taps(const LocalGrid& g, const std::vector<double>& cov, double x, double y,
               size_t* index, double* weight) {
    double fx = x - 0.5, fy = y - 0.5;
    int i0 = int(std::floor(fx)), j0 = int(std::floor(fy));
    fx -= i0;
    fy -= j0;
    double sum = 0;
    int count = 0;
    for (int k = 0; k < 4; ++k) {
        int di = k & 1, dj = k >> 1, i = i0 + di, j = j0 + dj;
        double w = (di ? fx : 1 - fx) * (dj ? fy : 1 - fy);
        if (w <= 0 || i < 0 || j < 0 || i >= g.w || j >= g.h || cov[g.at(i, j)] <= 1e-12) continue;
        index[count] = g.at(i, j);
        weight[count] = w;
        ++count;
        sum += w;
    }
    assert(sum > 0);
    for (int k = 0; k < count; ++k) weight[k] /= sum;
    return count;
}

// Integrates each texel's effective area (see build_tables) over one chart; true if the chart
// is curved (some piece's area scale is not 1).
bool build_planar_chart(SurfaceMap& m, const Surface& s, int ci,
                        const std::vector<ProjectedTriangle>* projected = nullptr,
                        const PlanarChart* level0 = nullptr) {
    PlanarChart& c = m.charts[size_t(ci)];
    const GridRect r = c.rect;
    const LocalGrid g{r.w, r.h};
    ChartPieces pieces{m, c, s, ci, projected};
    if (projected)
        pieces.offset = {dot(level0->origin - c.origin, c.s) / c.hu,
                         dot(level0->origin - c.origin, c.t) / c.hv};
    Vec2 pts[kMaxClipCorners];
    if (pieces.count() == 1) {
        // A rectangle fitted to its grid (make_chart) covers every texel whole, and the
        // renormalised tent basis integrates to exactly one texel per texel on a whole
        // rectangle (per axis, 1/2 + 3/8 + 1/8 at its ends): nothing to integrate.
        double scale = 1;
        int n = pieces.get(0, pts, &scale);
        if (scale == 1 &&
            std::abs(polygon_area(pts, n, nullptr) - double(g.size())) < 1e-9 * double(g.size())) {
            for_rows(g, [&](int j) {
                for (int i = 0; i < r.w; ++i) m.area_rel[m.texel_index(ci, i, j)] = 1.0f;
            });
            return false;
        }
    }
    // Coverage (the fraction of each texel's square on the surface, as projected) and the
    // surface area in it, in units of the chart's texel area (kept apart only once a piece is
    // tilted against the chart's plane).
    std::vector<double> cov, surf_curved;
    bool curved = false;
    struct Box {
        double x0, y0, x1, y1;
        int i0, j0, i1, j1;
    };
    auto box_of = [&](const Vec2* p, int n) {
        Box b{INFINITY, INFINITY, -INFINITY, -INFINITY, 0, 0, 0, 0};
        for (int q = 0; q < n; ++q) {
            b.x0 = std::min(b.x0, p[q].x);
            b.y0 = std::min(b.y0, p[q].y);
            b.x1 = std::max(b.x1, p[q].x);
            b.y1 = std::max(b.y1, p[q].y);
        }
        b.i0 = std::clamp(int(std::floor(b.x0)), 0, r.w - 1);
        b.j0 = std::clamp(int(std::floor(b.y0)), 0, r.h - 1);
        b.i1 = std::clamp(int(std::ceil(b.x1)) - 1, 0, r.w - 1);
        b.j1 = std::clamp(int(std::ceil(b.y1)) - 1, 0, r.h - 1);
        return b;
    };
    // A mesh chart's triangles in chart coordinates, kept for the second pass below (reading
    // them from the mesh again costs more than the passes), unless there are very many.
    struct Triangle {
        std::array<Vec2, 3> p;
        double scale;
    };
    constexpr int kCachedPieces = 1 << 18;
    const bool cached =
        m.mesh && !projected && pieces.count() > 1 && pieces.count() <= kCachedPieces;
    std::vector<Triangle> cache(cached ? size_t(pieces.count()) : 0);
    if (pieces.count() == 1) {
        // One piece (a polygon): its rows are independent.
        cov.assign(g.size(), 0.0);
        double scale = 1;
        int n = pieces.get(0, pts, &scale);
        Box b = box_of(pts, n);
        auto fn = [&](int i, int j, double a, Vec2) { cov[g.at(i, j)] += a; };
        for_rows(g, [&](int j) {
            if (j < b.j0 || j > b.j1) return;
            if (n <= 4)
                slice_cells<8>(pts, n, {0, 0}, 1.0, b.i0, b.i1, j, j, fn);
            else
                slice_cells<kMaxClipCorners>(pts, n, {0, 0}, 1.0, b.i0, b.i1, j, j, fn);
        });
    } else {
        // Many pieces (a mesh's triangles): rasterised by their edges (cell_raster.h).
        AreaRaster raster(r.w, r.h);
        for (int k = 0; k < pieces.count(); ++k) {
            double scale = 1;
            int n = pieces.get(k, pts, &scale);
            if (cached) {
                std::copy(pts, pts + 3, cache[size_t(k)].p.begin());
                cache[size_t(k)].scale = scale;
            }
            curved = curved || scale != 1;
            Box b = box_of(pts, n);
            if (b.i0 == b.i1 && b.j0 == b.j1)
                // Within one texel (a dense mesh's triangles): its own area.
                raster.add_to_cell(b.i0, b.j0, polygon_area(pts, n, nullptr), scale);
            else
                raster.add_polygon(pts, n, scale);
        }
        raster.resolve(cov, curved ? &surf_curved : nullptr);
        c.overlapping =
            int(std::count_if(cov.begin(), cov.end(), [](double a) { return a > 1 + 1e-6; }));
    }
    const std::vector<double>& surf = curved ? surf_curved : cov;
    // Validity.
    for_rows(g, [&](int j) {
        for (int i = 0; i < r.w; ++i)
            m.area_rel[m.texel_index(ci, i, j)] = cov[g.at(i, j)] > 1e-12 ? 1.0f : 0.0f;
    });
    auto full = [&](int i, int j) {
        return i >= 0 && j >= 0 && i < r.w && j < r.h && cov[g.at(i, j)] > 1 - 1e-9;
    };
    // Where a texel and its 8 neighbours are wholly on the surface, every point in it has all
    // four bilinear taps valid, so its area spreads by the fixed integrals of the tent basis:
    // 3/4 and 1/8 per axis. (With a surface density that varies across the texel, a curved
    // chart's, the error is of second order: a linear variation cancels between the
    // neighbours on either side.)
    std::vector<char> simple(g.size(), 0);
    for_rows(g, [&](int j) {
        for (int i = 0; i < r.w; ++i) {
            bool ok = true;
            for (int dj = -1; dj <= 1 && ok; ++dj)
                for (int di = -1; di <= 1 && ok; ++di) ok = full(i + di, j + dj);
            simple[g.at(i, j)] = ok;
        }
    });
    static constexpr double kSpread[3] = {0.125, 0.75, 0.125};
    std::vector<double> eff(g.size(), 0.0);
    // Gathered from the simple neighbours, in row-major order of the sources.
    for_rows(g, [&](int j) {
        for (int i = 0; i < r.w; ++i) {
            double e = 0;
            for (int sj = std::max(0, j - 1); sj <= std::min(r.h - 1, j + 1); ++sj)
                for (int si = std::max(0, i - 1); si <= std::min(r.w - 1, i + 1); ++si)
                    if (simple[g.at(si, sj)])
                        e += kSpread[i - si + 1] * kSpread[j - sj + 1] * surf[g.at(si, sj)];
            eff[g.at(i, j)] = e;
        }
    });
    // Elsewhere integrate the renormalised taps over the part of each texel on the surface.
    // A texel's four quadrants (split at its centre lines, where the bilinear basis has its
    // kinks) each take their taps from one 2 x 2 block of texels. Where a quadrant's valid taps
    // are all four, one, or two side by side, the renormalised weights are polynomials in
    // (fx, fy) of degree at most 1 in each, so their integrals follow exactly from the
    // quadrant's moments (area, x, y, x y). Elsewhere (three taps, or two across a diagonal)
    // the texel is integrated on kSubcells^2 sub-cells instead: the taps at the centroid of what
    // is in each sub-cell.
    std::vector<int> slot(g.size(), -1);
    int slots = 0;
    for (size_t t = 0; t < g.size(); ++t)
        if (!simple[t] && cov[t] > 1e-12) slot[t] = slots++;
    auto valid = [&](int i, int j) {
        return i >= 0 && j >= 0 && i < r.w && j < r.h && cov[g.at(i, j)] > 1e-12;
    };
    // Which taps of the 2 x 2 block at (i0, j0) are on the surface: bit di + 2 dj.
    auto block_taps = [&](int i0, int j0) {
        return valid(i0, j0) | valid(i0 + 1, j0) << 1 | valid(i0, j0 + 1) << 2 |
               valid(i0 + 1, j0 + 1) << 3;
    };
    // Taps whose renormalised weights are not polynomial: three, or two across a diagonal.
    auto needs_subcells = [](int taps) {
        return std::popcount(unsigned(taps)) == 3 || taps == 0b1001 || taps == 0b0110;
    };
    // Per slot: fine (sub-cells) or not, and where its cells' moments start.
    std::vector<uint8_t> fine(size_t(slots), 0);
    std::vector<size_t> at(size_t(slots) + 1, 0);
    constexpr int kCells = kSubcells * kSubcells;
    for (size_t t = 0; t < g.size(); ++t) {
        const int sl = slot[t];
        if (sl < 0) continue;
        const int i = int(t % size_t(r.w)), j = int(t / size_t(r.w));
        for (int q = 0; q < 4 && !fine[size_t(sl)]; ++q)
            fine[size_t(sl)] = needs_subcells(block_taps(i - 1 + (q & 1), j - 1 + (q >> 1)));
        at[size_t(sl) + 1] = at[size_t(sl)] + (fine[size_t(sl)] ? kCells : 4);
    }
    // Each slot's pieces on its cells, in cell units from the texel's corner: a piece within
    // one cell (a dense mesh's triangles, mostly) adds its own moments; the others reach their
    // texels' lists (slot, piece), in piece order, and are rasterised there (cell_raster.h).
    std::vector<Moments2> direct(at.back());
    std::vector<std::pair<int, int>> reach;
    auto piece = [&](int k, Vec2* p, double* scale) {
        if (!cached) return pieces.get(k, p, scale);
        std::copy(cache[size_t(k)].p.begin(), cache[size_t(k)].p.end(), p);
        *scale = cache[size_t(k)].scale;
        return 3;
    };
    Vec2 sub[kMaxClipCorners];
    auto to_cells = [&](const Vec2* p, int n, int i, int j, int cells) {
        for (int q = 0; q < n; ++q) sub[q] = {(p[q].x - i) * cells, (p[q].y - j) * cells};
    };
    for (int k = 0; k < pieces.count(); ++k) {
        double scale = 1;
        const int n = piece(k, pts, &scale);
        const Box b = box_of(pts, n);
        if (b.i0 == b.i1 && b.j0 == b.j1) {
            const int sl = slot[g.at(b.i0, b.j0)];
            if (sl < 0) continue;
            const int cells = fine[size_t(sl)] ? kSubcells : 2;
            const double sx0 = (b.x0 - b.i0) * cells, sy0 = (b.y0 - b.j0) * cells;
            const int sa = int(sx0), sb = int(sy0);
            if (sx0 >= 0 && sy0 >= 0 && (b.x1 - b.i0) * cells <= sa + 1 &&
                (b.y1 - b.j0) * cells <= sb + 1) {
                to_cells(pts, n, b.i0, b.j0, cells);
                direct[at[size_t(sl)] + size_t(sb * cells + sa)] += polygon_moments(sub, n, scale);
                continue;
            }
        }
        for (int j = b.j0; j <= b.j1; ++j)
            for (int i = b.i0; i <= b.i1; ++i)
                if (int sl = slot[g.at(i, j)]; sl >= 0) reach.emplace_back(sl, k);
    }
    std::vector<int> first(size_t(slots) + 1, 0), order(reach.size());
    for (const auto& e : reach) ++first[size_t(e.first) + 1];
    std::partial_sum(first.begin(), first.end(), first.begin());
    {
        std::vector<int> fill(first.begin(), first.end() - 1);
        for (const auto& e : reach) order[size_t(fill[size_t(e.first)]++)] = e.second;
    }
    reach = {};
    auto raster = [&]<int N>(int sl, int i, int j) {
        Moments2* cell = &direct[at[size_t(sl)]];
        if (first[size_t(sl)] == first[size_t(sl) + 1]) return;
        MomentRaster<N> cells;
        for (int e = first[size_t(sl)]; e < first[size_t(sl) + 1]; ++e) {
            double scale = 1;
            const int n = piece(order[size_t(e)], pts, &scale);
            to_cells(pts, n, i, j, N);
            cells.add_polygon(sub, n, scale);
        }
        const auto rastered = cells.resolve();
        for (int q = 0; q < N * N; ++q) cell[q] += rastered[size_t(q / N)][size_t(q % N)];
    };
    for (size_t t = 0; t < g.size(); ++t) {
        const int sl = slot[t];
        if (sl < 0) continue;
        const int i = int(t % size_t(r.w)), j = int(t / size_t(r.w));
        const Moments2* cell = &direct[at[size_t(sl)]];
        if (fine[size_t(sl)]) {
            raster.template operator()<kSubcells>(sl, i, j);
            constexpr double d = 1.0 / kSubcells;
            for (int q = 0; q < kCells; ++q) {
                const Moments2& mo = cell[q];
                if (mo.a <= 1e-12) continue;
                size_t index[4];
                double weight[4];
                // The centroid, kept in its sub-cell (rounding in slivers could move it out).
                const int sa = q % kSubcells, sb = q / kSubcells;
                double x = std::clamp(mo.x / mo.a * d, sa * d, (sa + 1) * d);
                double y = std::clamp(mo.y / mo.a * d, sb * d, (sb + 1) * d);
                int count = local_taps(g, cov, i + x, j + y, index, weight);
                for (int k = 0; k < count; ++k) eff[index[k]] += mo.a * d * d * weight[k];
            }
            continue;
        }
        raster.template operator()<2>(sl, i, j);
        for (int q = 0; q < 4; ++q) {
            // The quadrant's moments in texel units about its taps' block: fx = x - ox.
            const Moments2& c = cell[q];
            if (c.a <= 1e-12) continue;
            const int qa = q & 1, qb = q >> 1, i0 = i - 1 + qa, j0 = j - 1 + qb;
            const double ox = qa - 0.5, oy = qb - 0.5;
            const double a = c.a / 4, x = c.x / 8, y = c.y / 8, xy = c.xy / 16;
            const double fx = x - ox * a, fy = y - oy * a, fxy = xy - ox * y - oy * x + ox * oy * a;
            const int taps = block_taps(i0, j0);
            auto add = [&](int di, int dj, double e) { eff[g.at(i0 + di, j0 + dj)] += e; };
            if (taps == 0b1111) {
                add(0, 0, a - fx - fy + fxy);
                add(1, 0, fx - fxy);
                add(0, 1, fy - fxy);
                add(1, 1, fxy);
            } else if (std::popcount(unsigned(taps)) == 1) {
                const int k = std::countr_zero(unsigned(taps));
                add(k & 1, k >> 1, a);
            } else if (taps == 0b0011 || taps == 0b1100) {  // one row: weights 1 - fx and fx
                const int dj = taps == 0b1100 ? 1 : 0;
                add(0, dj, a - fx);
                add(1, dj, fx);
            } else {  // one column (0b0101 or 0b1010): 1 - fy and fy
                const int di = taps == 0b1010 ? 1 : 0;
                add(di, 0, a - fy);
                add(di, 1, fy);
            }
        }
    }
    for_rows(g, [&](int j) {
        for (int i = 0; i < r.w; ++i) {
            size_t gi = m.texel_index(ci, i, j);
            m.area_rel[gi] = m.area_rel[gi] > 0 ? float(eff[g.at(i, j)]) : 0.0f;
            if (m.whole.empty()) continue;
            bool w = true;
            for (int dj = -1; dj <= 1 && w; ++dj)
                for (int di = -1; di <= 1 && w; ++di)
                    w = i + di >= 0 && j + dj >= 0 && i + di < r.w && j + dj < r.h &&
                        simple[g.at(i + di, j + dj)];
            m.whole[gi] = w;
        }
    });
    return curved;
}

// Moments of the cube map's area density J = (1 + u^2 + v^2)^(-3/2) over [0,u] x [0,v]:
// the integrals of J, u J, v J and u v J, each in closed form.
struct Moments {
    double m00, m10, m01, m11;
};
Moments moment_corner(double u, double v) {
    double s = std::sqrt(1 + u * u + v * v);
    return {std::atan2(u * v, s), -std::log(v + s), -std::log(u + s), -s};
}

// The cube map's effective areas: the integral over the sphere of each texel's lookup weight.
// Between four texel centres the weights are bilinear in the face coordinates, so the integral
// is exact from the moments above; cells on a face's border take their outer taps from the
// neighbouring face, as lookups do. (The geometric texel area differs from this by up to ~1%
// near cube edges, which a uniform field would show as a ripple.)
//
// The moments and so the weights of a cell depend on the face coordinates only: the taps that
// stay on the face are summed once, for all six faces, in bands of rows (each band computing
// the corner values it needs), and only the cells on the face borders, whose outer taps land
// on a neighbouring face, are done per face.
Moments moments(double u0, double v0, double u1, double v1) {
    Moments a = moment_corner(u1, v1), b = moment_corner(u0, v1), c = moment_corner(u1, v0),
            d = moment_corner(u0, v0);
    return {a.m00 - b.m00 - c.m00 + d.m00, a.m10 - b.m10 - c.m10 + d.m10,
            a.m01 - b.m01 - c.m01 + d.m01, a.m11 - b.m11 - c.m11 + d.m11};
}

void build_cube_effective_areas(SurfaceMap& m) {
    const int r = m.resolution;
    const double alpha = 0.5 * r, r2 = m.radius * m.radius;
    // Cell (ci, cj), ci, cj in [-1, r), spans [x(ci), x(ci + 1)] with x(c) the centre of texel
    // c clamped to the face: the bilinear weights of texels ci, ci + 1 (and cj, cj + 1) there.
    auto edge = [&](int c) { return std::clamp(c + 0.5, 0.0, double(r)) / alpha - 1; };
    auto weights = [&](const Moments& q, int ci, int cj, double* w) {
        double uc = (ci + 0.5) / alpha - 1, vc = (cj + 0.5) / alpha - 1;
        // Weight fractions fx = alpha (u - uc), fy = alpha (v - vc) within the cell.
        double ifx = alpha * (q.m10 - uc * q.m00);
        double ify = alpha * (q.m01 - vc * q.m00);
        double ifxy = alpha * alpha * (q.m11 - uc * q.m01 - vc * q.m10 + uc * vc * q.m00);
        w[0] = (q.m00 - ifx - ify + ifxy) * r2;
        w[1] = (ifx - ifxy) * r2;
        w[2] = (ify - ifxy) * r2;
        w[3] = ifxy * r2;
    };
    const size_t face = size_t(r) * size_t(r);
    std::vector<double> in_face(face, 0.0);
    constexpr int kBand = 32;
    parallel_for(size_t((r + kBand - 1) / kBand), 0, [&](size_t band) {
        int j0 = int(band) * kBand, j1 = std::min(r, j0 + kBand);
        // Corner values on the lines x(c), c in [-1, r], for the rows of cells j0 - 1 .. j1 - 1.
        size_t n = size_t(r) + 2;
        std::vector<Moments> lo(n), hi(n);
        auto row = [&](int c, std::vector<Moments>& out) {
            for (size_t a = 0; a < n; ++a) out[a] = moment_corner(edge(int(a) - 1), edge(c));
        };
        row(j0 - 1, lo);
        for (int cj = j0 - 1; cj < j1; ++cj) {
            row(cj + 1, hi);
            for (int ci = -1; ci < r; ++ci) {
                size_t a = size_t(ci + 1);
                Moments q{hi[a + 1].m00 - hi[a].m00 - lo[a + 1].m00 + lo[a].m00,
                          hi[a + 1].m10 - hi[a].m10 - lo[a + 1].m10 + lo[a].m10,
                          hi[a + 1].m01 - hi[a].m01 - lo[a + 1].m01 + lo[a].m01,
                          hi[a + 1].m11 - hi[a].m11 - lo[a + 1].m11 + lo[a].m11};
                double w[4];
                weights(q, ci, cj, w);
                for (int k = 0; k < 4; ++k) {
                    int ti = ci + (k & 1), tj = cj + (k >> 1);
                    if (ti >= 0 && ti < r && tj >= j0 && tj < j1)
                        in_face[size_t(tj) * size_t(r) + size_t(ti)] += w[k];
                }
            }
            std::swap(lo, hi);
        }
    });
    // The taps off the face, by where they land.
    std::vector<std::pair<size_t, double>> across;
    for (int f = 0; f < 6; ++f)
        for (int cj = -1; cj < r; ++cj)
            for (int ci = -1; ci < r; ++ci) {
                if (cj >= 0 && cj + 1 < r && ci == 0) ci = r - 1;  // interior cells: none
                double w[4];
                weights(moments(edge(ci), edge(cj), edge(ci + 1), edge(cj + 1)), ci, cj, w);
                for (int k = 0; k < 4; ++k) {
                    int ti = ci + (k & 1), tj = cj + (k >> 1);
                    size_t index = 0;
                    if (ti >= 0 && ti < r && tj >= 0 && tj < r) continue;
                    resolve_texel(m, f, ti, tj, &index);
                    across.push_back({index, w[k]});
                }
            }
    std::stable_sort(across.begin(), across.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    m.area_rel.assign(m.texel_count(), 0.0f);
    parallel_for(6, 0, [&](size_t f) {
        auto it = std::lower_bound(across.begin(), across.end(), f * face,
                                   [](const auto& a, size_t v) { return a.first < v; });
        for (size_t k = 0; k < face; ++k) {
            double e = in_face[k];
            for (; it != across.end() && it->first == f * face + k; ++it) e += it->second;
            m.area_rel[f * face + k] = float(e / m.face_area[k]);
        }
    });
}

// The cube map's exact texel areas (one face; all six are alike), from the closed-form solid
// angle of each texel's corner rectangle, its R + 1 corner values per axis computed once.
void build_cube_face_areas(SurfaceMap& m) {
    const int r = m.resolution;
    const size_t n = size_t(r) + 1;
    auto f = [](double u, double v) { return std::atan2(u * v, std::sqrt(1 + u * u + v * v)); };
    std::vector<double> grid(n * n);
    parallel_for(n, 0, [&](size_t j) {
        for (size_t i = 0; i < n; ++i) grid[j * n + i] = f(2.0 * i / r - 1, 2.0 * j / r - 1);
    });
    m.face_area.assign(size_t(r) * size_t(r), 0.0);
    for (size_t j = 0; j < size_t(r); ++j)
        for (size_t i = 0; i < size_t(r); ++i)
            m.face_area[j * size_t(r) + i] = m.radius * m.radius *
                                             (grid[(j + 1) * n + i + 1] - grid[(j + 1) * n + i] -
                                              grid[j * n + i + 1] + grid[j * n + i]);
}

}  // namespace

// --- SurfaceMap ------------------------------------------------------------------------------

GridRect SurfaceMap::chart_rect(int chart) const {
    switch (kind) {
        case MapKind::Planar:
            return charts[size_t(chart)].rect;
        case MapKind::Cube:
            return {0, chart * resolution, resolution, resolution};
        default:
            return {0, 0, width, height};
    }
}

double SurfaceMap::texel_area(int chart, size_t index) const {
    switch (kind) {
        case MapKind::Planar:
            return double(area_rel[index]) * charts[size_t(chart)].texel_area();
        case MapKind::Cube: {
            size_t r = size_t(resolution);
            return face_area[(index / r % r) * r + index % r] * double(area_rel[index]);
        }
        default:
            return uniform_texel_area;
    }
}

size_t SurfaceMap::table_bytes() const {
    size_t bytes = area_rel.capacity() * sizeof(float) + face_area.capacity() * sizeof(double) +
                   disc_xy.capacity() * sizeof(float) + whole.capacity() +
                   (mesh && owns_mesh_tables ? mesh->bytes() : 0);
    for (const auto& c : charts)
        bytes += sizeof(PlanarChart) + c.piece_points.capacity() * sizeof(Vec2) +
                 c.piece_start.capacity() * sizeof(int) +
                 c.borders.capacity() * sizeof(ChartBorder);
    return bytes;
}

size_t MeshCharts::bytes() const {
    return (chart_of.capacity() + start.capacity() + tris.capacity() + chart_loops.capacity() +
            loop_start.capacity() + loop_vertices.capacity() + loop_across.capacity()) *
               sizeof(int) +
           (axis.capacity() + x_dir.capacity()) * sizeof(Vec3) +
           bounds.capacity() * sizeof(bounds[0]);
}

std::shared_ptr<const MeshCharts> segment_mesh(const Surface& s) {
    return std::make_shared<const MeshCharts>(grow_charts(s));
}

// --- Planning and tables ---------------------------------------------------------------------

SurfaceMap plan_surface_map(const Surface& s, int surface_index, int resolution,
                            std::shared_ptr<const MeshCharts> charts) {
    assert(resolution >= 1);
    SurfaceMap m;
    m.surface = surface_index;
    m.resolution = resolution;
    m.center = s.center;
    m.frame = s.frame;
    m.radius = s.radius;
    m.length = s.height;
    double h = map_extent(s) / resolution;
    switch (s.kind) {
        case SurfaceKind::Polygon:
            m.kind = MapKind::Planar;
            plan_polygon(m, s, h);
            break;
        case SurfaceKind::Mesh:
            m.kind = MapKind::Planar;
            plan_mesh(m, s, h, std::move(charts));
            break;
        case SurfaceKind::Disc:
            m.kind = MapKind::Disc;
            m.width = m.height = resolution;
            m.planned_texels = double(resolution) * resolution;
            m.uniform_texel_area = kPi * s.radius * s.radius / m.planned_texels;
            break;
        case SurfaceKind::CylinderBand: {
            m.kind = MapKind::Band;
            double w = std::max(4.0, std::ceil(2 * kPi * s.radius / h - 1e-9));
            double hh = std::max(1.0, std::ceil(s.height / h - 1e-9));
            m.planned_texels = w * hh;
            if (w > kMaxSide || hh > kMaxSide) break;
            m.width = int(w);
            m.height = int(hh);
            m.uniform_texel_area = 2 * kPi * s.radius * s.height / m.planned_texels;
            break;
        }
        case SurfaceKind::Sphere: {
            m.kind = MapKind::Cube;
            m.planned_texels = 6.0 * resolution * resolution;
            m.width = resolution;
            m.height = 6 * resolution;
            // Faces +X -X +Y -Y +Z -Z of the surface frame, each with (s, t, axis) right-handed.
            Vec3 X = s.frame.s, Y = s.frame.t, Z = s.frame.n;
            m.face_axis = {X, -X, Y, -Y, Z, -Z};
            m.face_s = {Y, Z, Z, X, X, Y};
            m.face_t = {Z, Y, X, Z, Y, X};
            break;
        }
    }
    m.too_large = m.planned_texels > kMaxPlannedTexels || m.width == 0;
    return m;
}

namespace {

// PlanarChart::full and unit_area of every chart, once its area_rel is known.
void note_full_charts(SurfaceMap& m) {
    for (int ci = 0; ci < int(m.charts.size()); ++ci) {
        PlanarChart& c = m.charts[size_t(ci)];
        // unit implies full: a texel with area_rel 1 is on the surface.
        bool full = c.rect.w > 0 && c.rect.h > 0, unit = full;
        for (int j = 0; j < c.rect.h && full; ++j)
            for (int i = 0; i < c.rect.w && full; ++i) {
                float a = m.area_rel[m.texel_index(ci, i, j)];
                full = a > 0;
                unit = unit && a == 1.0f;
            }
        c.full = full;
        c.unit_area = unit;
    }
}

}  // namespace

void build_tables(SurfaceMap& m, const Surface& s) {
    assert(!m.too_large);
    if (m.kind == MapKind::Cube) {
        build_cube_face_areas(m);
        build_cube_effective_areas(m);
    } else if (m.kind == MapKind::Disc) {
        // Each texel's centroid on the disc (the mean of 4 x 4 sub-texel points, the map being
        // equal-area): splats weigh texels at their centroids, not at the images of their
        // centres, which near the disc's centre lie ~0.2 texel off (the four central texels
        // are quarter discs) and would ripple a uniform field by ~1%.
        int r = m.resolution;
        m.disc_xy.assign(2 * m.texel_count(), 0.0f);
        parallel_for(size_t(r), 0, [&](size_t j) {
            constexpr int n = 4;
            for (int i = 0; i < r; ++i) {
                Vec2 sum{0, 0};
                for (int b = 0; b < n; ++b)
                    for (int a = 0; a < n; ++a)
                        sum = sum + square_to_disc({2 * (i + (a + 0.5) / n) / r - 1,
                                                    2 * (double(j) + (b + 0.5) / n) / r - 1});
                size_t k = 2 * (j * size_t(r) + size_t(i));
                m.disc_xy[k] = float(sum.x / (n * n));
                m.disc_xy[k + 1] = float(sum.y / (n * n));
            }
        });
    } else if (m.kind == MapKind::Planar) {
        m.area_rel.assign(m.texel_count(), 0.0f);
        if (m.mesh) m.whole.assign(m.texel_count(), 0);
        std::vector<uint8_t> curved(m.charts.size(), 0);
        // Charts own disjoint texels, and a chart's lookups stay in it.
        parallel_for(m.charts.size(), 0,
                     [&](size_t c) { curved[c] = build_planar_chart(m, s, int(c)); });
        if (std::find(curved.begin(), curved.end(), 1) == curved.end()) {
            m.whole.clear();  // flat charts: area_rel == 1 says which texels are whole
            m.whole.shrink_to_fit();
        }
        note_full_charts(m);
    }
}

void build_tables(std::span<SurfaceMap* const> levels, const Surface& s) {
    if (levels.empty()) return;
    if (!levels[0]->mesh) {
        parallel_for(levels.size(), 0, [&](size_t k) { build_tables(*levels[k], s); });
        return;
    }
    // A mesh: chart by chart, every level, its triangles read from the mesh and projected once
    // (reading them again per level cost more than rasterising them), unless there are very many.
    constexpr int kProjectedTriangles = 1 << 22;  // 224 MiB of them at most
    const MeshCharts& mc = *levels[0]->mesh;
    for (SurfaceMap* m : levels) {
        assert(!m->too_large && m->mesh.get() == &mc);
        m->area_rel.assign(m->texel_count(), 0.0f);
        m->whole.assign(m->texel_count(), 0);
    }
    std::vector<uint8_t> curved(mc.count(), 0);
    // The largest charts first, so that the last ones to finish are small (a sphere's polar
    // caps hold a sixth of its triangles each).
    std::vector<size_t> order(size_t(mc.count()));
    std::iota(order.begin(), order.end(), size_t(0));
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
        return mc.start[a + 1] - mc.start[a] > mc.start[b + 1] - mc.start[b];
    });
    parallel_for(order.size(), 0, [&](size_t k) {
        size_t ci = order[k];
        const PlanarChart& c0 = levels[0]->charts[ci];
        int first = mc.start[ci], count = mc.start[ci + 1] - first;
        if (count > kProjectedTriangles) {
            for (SurfaceMap* m : levels) curved[ci] |= build_planar_chart(*m, s, int(ci));
            return;
        }
        std::vector<ProjectedTriangle> tris(static_cast<size_t>(count));
        for (int k = 0; k < count; ++k) {
            const auto& tri = s.mesh_triangles[size_t(mc.tris[size_t(first + k)])];
            Vec3 v[3];
            for (int q = 0; q < 3; ++q) {
                v[q] = s.mesh_vertices[size_t(tri[size_t(q)])];
                Vec3 d = v[q] - c0.origin;
                tris[size_t(k)].p[size_t(q)] = {dot(d, c0.s), dot(d, c0.t)};
            }
            Vec3 nrm = cross(v[1] - v[0], v[2] - v[0]);
            double cosine = dot(nrm, c0.n) / length(nrm);
            tris[size_t(k)].scale = cosine > kFlatCos ? 1.0 : 1 / std::max(cosine, 1e-3);
        }
        for (SurfaceMap* m : levels) curved[ci] |= build_planar_chart(*m, s, int(ci), &tris, &c0);
    });
    if (std::find(curved.begin(), curved.end(), 1) == curved.end())
        for (SurfaceMap* m : levels) {
            m->whole.clear();  // flat charts: area_rel == 1 says which texels are whole
            m->whole.shrink_to_fit();
        }
    for (SurfaceMap* m : levels) note_full_charts(*m);
}

}  // namespace penumbra
