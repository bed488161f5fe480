#include "maps/parameterisation.h"

#include <algorithm>
#include <cassert>
#include <numeric>

#include "core/parallel.h"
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

// --- Convex polygon clipping against axis-aligned rectangles ---------------------------------

constexpr int kMaxClipCorners = 72;

struct ClipPoly {
    int n = 0;
    std::array<Vec2, kMaxClipCorners> p;
};

// Keeps the part with sign * (coordinate - value) >= 0 (Sutherland-Hodgman, one plane).
void clip_plane(const ClipPoly& in, ClipPoly& out, bool y_axis, double value, double sign) {
    out.n = 0;
    for (int i = 0; i < in.n; ++i) {
        Vec2 a = in.p[size_t(i)], b = in.p[size_t((i + 1) % in.n)];
        double fa = sign * ((y_axis ? a.y : a.x) - value);
        double fb = sign * ((y_axis ? b.y : b.x) - value);
        if (fa >= 0) out.p[size_t(out.n++)] = a;
        if ((fa >= 0) != (fb >= 0)) out.p[size_t(out.n++)] = a + (b - a) * (fa / (fa - fb));
    }
}

// Area of a convex polygon inside [x0,x1] x [y0,y1], and the centroid of that part.
double clip_to_rect(const Vec2* pts, int count, double x0, double y0, double x1, double y1,
                    Vec2* centroid) {
    assert(count + 4 <= kMaxClipCorners);
    ClipPoly a, b;
    a.n = count;
    std::copy(pts, pts + count, a.p.begin());
    clip_plane(a, b, false, x0, 1);
    clip_plane(b, a, false, x1, -1);
    clip_plane(a, b, true, y0, 1);
    clip_plane(b, a, true, y1, -1);
    if (a.n < 3) return 0;
    double area2 = 0, cx = 0, cy = 0;
    for (int i = 0; i < a.n; ++i) {
        Vec2 p = a.p[size_t(i)], q = a.p[size_t((i + 1) % a.n)];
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
    double lu = umax - umin, lv = vmax - vmin;
    double w = std::max(1.0, std::ceil(lu / h - 1e-9));
    double hh = std::max(1.0, std::ceil(lv / h - 1e-9));
    *texels = (w + 2 * gutter) * (hh + 2 * gutter);
    if (w > kMaxSide || hh > kMaxSide) return c;
    c.hu = lu > 0 ? lu / w : h;
    c.hv = lv > 0 ? lv / hh : h;
    c.rect = {0, 0, int(w) + 2 * gutter, int(hh) + 2 * gutter};
    c.origin = o + c.s * (umin - gutter * c.hu) + c.t * (vmin - gutter * c.hv);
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

int find_root(std::vector<int>& parent, int i) {
    while (parent[size_t(i)] != i) {
        parent[size_t(i)] = parent[size_t(parent[size_t(i)])];
        i = parent[size_t(i)];
    }
    return i;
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

// Tolerances of mesh charting, relative to the mesh's extent L (map_extent):
// - a triangle whose doubled area is under 1e-14 L^2 is degenerate (no chart, no texels): it is
//   a sliver far below any texel, and its normal would be noise;
// - two triangles are coplanar when their normals agree to 1 - 1e-6 in cosine (0.08 degrees)
//   and every vertex of one lies within 1e-6 L of the other's plane: flat meshes written with
//   float coordinates pass, a tessellated sphere of a thousand facets does not.
constexpr double kDegenerateArea = 1e-14;
constexpr double kCoplanarCos = 1 - 1e-6;
constexpr double kCoplanarDistance = 1e-6;

// An undirected edge between two vertex indices, as one sortable key.
uint64_t edge_key(int a, int b) {
    uint64_t x = uint32_t(a), y = uint32_t(b);
    return std::min(x, y) << 32 | std::max(x, y);
}

struct MeshNormals {
    std::vector<Vec3> normal;
    std::vector<bool> degenerate;
};

MeshNormals triangle_normals(const Surface& s, double extent) {
    const auto& tris = s.mesh_triangles;
    const auto& verts = s.mesh_vertices;
    MeshNormals out{std::vector<Vec3>(tris.size()), std::vector<bool>(tris.size())};
    for (size_t i = 0; i < tris.size(); ++i) {
        Vec3 c = cross(verts[size_t(tris[i][1])] - verts[size_t(tris[i][0])],
                       verts[size_t(tris[i][2])] - verts[size_t(tris[i][0])]);
        double len = length(c);
        out.degenerate[i] = !(len > kDegenerateArea * extent * extent);
        out.normal[i] = out.degenerate[i] ? Vec3(0, 0, 1) : c / len;
    }
    return out;
}

// Edge-connected coplanar triangles, grouped: each group's triangles in index order, the
// groups numbered by their first triangle (a layout independent of anything else), and the
// group of every triangle (-1 for degenerate ones).
struct TriangleGroups {
    std::vector<std::vector<int>> members;
    std::vector<int> group_of;
};

TriangleGroups coplanar_groups(const Surface& s, const MeshNormals& mn, double extent) {
    const auto& tris = s.mesh_triangles;
    const auto& verts = s.mesh_vertices;
    size_t nt = tris.size();
    // Shared edges: sort (edge key, triangle) pairs.
    std::vector<std::pair<uint64_t, int>> edges;
    edges.reserve(nt * 3);
    for (size_t i = 0; i < nt; ++i) {
        if (mn.degenerate[i]) continue;
        for (int k = 0; k < 3; ++k)
            edges.push_back({edge_key(tris[i][size_t(k)], tris[i][size_t((k + 1) % 3)]), int(i)});
    }
    std::sort(edges.begin(), edges.end());
    std::vector<int> parent(nt);
    std::iota(parent.begin(), parent.end(), 0);
    auto coplanar = [&](int a, int b) {
        const Vec3& na = mn.normal[size_t(a)];
        if (dot(na, mn.normal[size_t(b)]) < kCoplanarCos) return false;
        for (int k = 0; k < 3; ++k) {
            Vec3 d = verts[size_t(tris[size_t(b)][size_t(k)])] - verts[size_t(tris[size_t(a)][0])];
            if (std::abs(dot(d, na)) > kCoplanarDistance * extent) return false;
        }
        return true;
    };
    for (size_t k = 0; k + 1 < edges.size(); ++k) {
        for (size_t l = k + 1; l < edges.size() && edges[l].first == edges[k].first; ++l) {
            int a = edges[k].second, b = edges[l].second;
            int ra = find_root(parent, a), rb = find_root(parent, b);
            // Against the roots too, so a gently curved mesh does not chain into one chart.
            if (ra != rb && coplanar(a, b) && coplanar(ra, rb))
                parent[size_t(std::max(ra, rb))] = std::min(ra, rb);
        }
    }
    TriangleGroups g;
    std::vector<int> group_of_root(nt, -1);
    g.group_of.assign(nt, -1);
    for (size_t i = 0; i < nt; ++i) {
        if (mn.degenerate[i]) continue;
        int r = find_root(parent, int(i));
        if (group_of_root[size_t(r)] < 0) {
            group_of_root[size_t(r)] = int(g.members.size());
            g.members.emplace_back();
        }
        g.group_of[i] = group_of_root[size_t(r)];
        g.members[size_t(g.group_of[i])].push_back(int(i));
    }
    return g;
}

// The chart of one group of coplanar triangles at texel size h, its x axis along the longest
// boundary edge; `texels` receives its planned texel count. Edges used by one triangle of
// the group (by vertex index) become the chart's outline.
PlanarChart group_chart(const Surface& s, const std::vector<int>& group, Vec3 n, double h,
                        double* texels) {
    const auto& tris = s.mesh_triangles;
    const auto& verts = s.mesh_vertices;
    std::vector<Vec3> pts;
    std::vector<int> starts{0};
    std::vector<std::pair<uint64_t, int>> ge;  // (edge, index of its first point in pts)
    for (int ti : group)
        for (int k = 0; k < 3; ++k) {
            int a = tris[size_t(ti)][size_t(k)], b = tris[size_t(ti)][size_t((k + 1) % 3)];
            ge.push_back({edge_key(a, b), int(pts.size())});
            pts.push_back(verts[size_t(a)]);
        }
    for (size_t k = 0; k < group.size(); ++k) starts.push_back(int(3 * (k + 1)));
    std::sort(ge.begin(), ge.end());
    auto boundary = [&](size_t k) {
        return !(k > 0 && ge[k - 1].first == ge[k].first) &&
               !(k + 1 < ge.size() && ge[k + 1].first == ge[k].first);
    };
    Vec3 s_dir;
    double best = -1;
    for (size_t k = 0; k < ge.size(); ++k) {
        if (!boundary(k)) continue;
        Vec3 e = verts[size_t(ge[k].first & 0xffffffffu)] - verts[size_t(ge[k].first >> 32)];
        if (length_squared(e) > best) {
            best = length_squared(e);
            s_dir = e;
        }
    }
    if (best <= 0) s_dir = Frame(n).s;
    PlanarChart chart = make_chart(pts, starts, n, s_dir, h, kGutter, texels);
    if (chart.rect.w == 0) return chart;
    for (size_t k = 0; k < ge.size(); ++k)
        if (boundary(k)) add_border(chart, ge[k].second / 3, ge[k].second);
    return chart;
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

// Groups edge-connected coplanar triangles into charts: a quad split along its diagonal, or a
// floor of many triangles, is one chart, so kernels cross those inner edges freely.
void plan_mesh(SurfaceMap& m, const Surface& s, double h) {
    double extent = std::max(map_extent(s), 1e-300);
    MeshNormals mn = triangle_normals(s, extent);
    TriangleGroups groups = coplanar_groups(s, mn, extent);
    m.prim_chart = groups.group_of;
    double total = 0;
    for (const auto& group : groups.members) {
        double texels = 0;
        m.charts.push_back(group_chart(s, group, mn.normal[size_t(group[0])], h, &texels));
        total += texels;
        if (m.charts.back().rect.w == 0 || total > kMaxPlannedTexels) {
            m.planned_texels = std::max(total, kMaxPlannedTexels + 1);
            return;
        }
    }
    m.planned_texels = total;
    pack_charts(m, total);
}

// Integrates each texel's effective area (see build_tables) over one chart.
void build_planar_chart(SurfaceMap& m, int ci) {
    PlanarChart& c = m.charts[size_t(ci)];
    const GridRect r = c.rect;
    auto local = [&](int i, int j) { return size_t(j) * size_t(r.w) + size_t(i); };
    std::vector<double> cov(size_t(r.w) * size_t(r.h), 0.0);
    auto piece_bbox = [&](int k, int* i0, int* j0, int* i1, int* j1) {
        double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
        for (int q = c.piece_start[size_t(k)]; q < c.piece_start[size_t(k + 1)]; ++q) {
            x0 = std::min(x0, c.piece_points[size_t(q)].x);
            y0 = std::min(y0, c.piece_points[size_t(q)].y);
            x1 = std::max(x1, c.piece_points[size_t(q)].x);
            y1 = std::max(y1, c.piece_points[size_t(q)].y);
        }
        *i0 = std::clamp(int(std::floor(x0)), 0, r.w - 1);
        *j0 = std::clamp(int(std::floor(y0)), 0, r.h - 1);
        *i1 = std::clamp(int(std::ceil(x1)) - 1, 0, r.w - 1);
        *j1 = std::clamp(int(std::ceil(y1)) - 1, 0, r.h - 1);
    };
    for (int k = 0; k < c.piece_count(); ++k) {
        const Vec2* pts = c.piece_points.data() + c.piece_start[size_t(k)];
        int n = c.piece_start[size_t(k + 1)] - c.piece_start[size_t(k)];
        int i0, j0, i1, j1;
        piece_bbox(k, &i0, &j0, &i1, &j1);
        for (int j = j0; j <= j1; ++j) {
            // A convex piece's left edge is convex and its right edge concave in y, so over
            // the row its narrowest span is at the row's top or bottom: texels within that
            // span are wholly inside and need no clipping.
            double lo0, hi0, lo1, hi1;
            row_span(pts, n, j, lo0, hi0);
            row_span(pts, n, j + 1, lo1, hi1);
            double lo = std::max(lo0, lo1) + 1e-9, hi = std::min(hi0, hi1) - 1e-9;
            for (int i = i0; i <= i1; ++i)
                cov[local(i, j)] += i >= lo && i + 1 <= hi
                                        ? 1.0
                                        : clip_to_rect(pts, n, i, j, i + 1, j + 1, nullptr);
        }
    }
    // Validity first (bilinear_taps reads it while the areas are integrated).
    for (int j = 0; j < r.h; ++j)
        for (int i = 0; i < r.w; ++i)
            m.area_rel[m.texel_index(ci, i, j)] = cov[local(i, j)] > 1e-12 ? 1.0f : 0.0f;
    auto full = [&](int i, int j) {
        return i >= 0 && j >= 0 && i < r.w && j < r.h && cov[local(i, j)] > 1 - 1e-9;
    };
    std::vector<double> eff(cov.size(), 0.0);
    std::vector<char> simple(cov.size(), 0);
    // Where a texel and its 8 neighbours are wholly on the surface, every point in it has all
    // four bilinear taps valid, so its area spreads by the fixed integrals of the tent basis:
    // 3/4 and 1/8 per axis.
    static constexpr double kSpread[3] = {0.125, 0.75, 0.125};
    for (int j = 0; j < r.h; ++j)
        for (int i = 0; i < r.w; ++i) {
            bool s = true;
            for (int dj = -1; dj <= 1 && s; ++dj)
                for (int di = -1; di <= 1 && s; ++di) s = full(i + di, j + dj);
            if (!s) continue;
            simple[local(i, j)] = 1;
            for (int dj = -1; dj <= 1; ++dj)
                for (int di = -1; di <= 1; ++di)
                    eff[local(i + di, j + dj)] += kSpread[di + 1] * kSpread[dj + 1];
        }
    // Elsewhere integrate the renormalised taps over the part of the texel on the surface.
    for (int k = 0; k < c.piece_count(); ++k) {
        const Vec2* pts = c.piece_points.data() + c.piece_start[size_t(k)];
        int n = c.piece_start[size_t(k + 1)] - c.piece_start[size_t(k)];
        int i0, j0, i1, j1;
        piece_bbox(k, &i0, &j0, &i1, &j1);
        for (int j = j0; j <= j1; ++j)
            for (int i = i0; i <= i1; ++i) {
                if (simple[local(i, j)] || cov[local(i, j)] <= 1e-12) continue;
                constexpr double d = 1.0 / kSubcells;
                for (int b = 0; b < kSubcells; ++b)
                    for (int a = 0; a < kSubcells; ++a) {
                        double x0 = i + a * d, y0 = j + b * d;
                        Vec2 centroid;
                        double area = clip_to_rect(pts, n, x0, y0, x0 + d, y0 + d, &centroid);
                        if (area <= 0) continue;
                        Taps taps = bilinear_taps(m, {ci, centroid.x, centroid.y});
                        for (int q = 0; q < taps.count; ++q) {
                            size_t g = taps.index[size_t(q)];
                            int gi = int(g % size_t(m.width)) - r.x0;
                            int gj = int(g / size_t(m.width)) - r.y0;
                            eff[local(gi, gj)] += area * taps.weight[size_t(q)];
                        }
                    }
            }
    }
    for (int j = 0; j < r.h; ++j)
        for (int i = 0; i < r.w; ++i) {
            size_t g = m.texel_index(ci, i, j);
            m.area_rel[g] = m.area_rel[g] > 0 ? float(eff[local(i, j)]) : 0.0f;
        }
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
Moments moments(double u0, double v0, double u1, double v1) {
    Moments a = moment_corner(u1, v1), b = moment_corner(u0, v1), c = moment_corner(u1, v0),
            d = moment_corner(u0, v0);
    return {a.m00 - b.m00 - c.m00 + d.m00, a.m10 - b.m10 - c.m10 + d.m10,
            a.m01 - b.m01 - c.m01 + d.m01, a.m11 - b.m11 - c.m11 + d.m11};
}

// The cube map's effective areas: the integral over the sphere of each texel's lookup weight.
// Between four texel centres the weights are bilinear in the face coordinates, so the integral
// is exact from the moments above; cells on a face's border take their outer taps from the
// neighbouring face, as lookups do. (The geometric texel area differs from this by up to ~1%
// near cube edges, which a uniform field would show as a ripple.)
void build_cube_effective_areas(SurfaceMap& m) {
    int r = m.resolution;
    std::vector<double> eff(m.texel_count(), 0.0);
    double alpha = 0.5 * r, r2 = m.radius * m.radius;
    for (int f = 0; f < 6; ++f)
        for (int cj = -1; cj < r; ++cj)
            for (int ci = -1; ci < r; ++ci) {
                double x0 = std::max(ci + 0.5, 0.0), x1 = std::min(ci + 1.5, double(r));
                double y0 = std::max(cj + 0.5, 0.0), y1 = std::min(cj + 1.5, double(r));
                double u0 = x0 / alpha - 1, u1 = x1 / alpha - 1;
                double v0 = y0 / alpha - 1, v1 = y1 / alpha - 1;
                double uc = (ci + 0.5) / alpha - 1, vc = (cj + 0.5) / alpha - 1;
                Moments q = moments(u0, v0, u1, v1);
                // Weight fractions fx = alpha (u - uc), fy = alpha (v - vc) within the cell.
                double ifx = alpha * (q.m10 - uc * q.m00);
                double ify = alpha * (q.m01 - vc * q.m00);
                double ifxy = alpha * alpha * (q.m11 - uc * q.m01 - vc * q.m10 + uc * vc * q.m00);
                double w[4] = {q.m00 - ifx - ify + ifxy, ifx - ifxy, ify - ifxy, ifxy};
                for (int k = 0; k < 4; ++k) {
                    size_t index = 0;
                    resolve_texel(m, f, ci + (k & 1), cj + (k >> 1), &index);
                    eff[index] += w[k] * r2;
                }
            }
    m.area_rel.assign(m.texel_count(), 0.0f);
    for (size_t k = 0; k < eff.size(); ++k) {
        size_t local = k % (size_t(r) * size_t(r));
        m.area_rel[k] = float(eff[k] / m.face_area[local]);
    }
}

int wrap(int i, int n) {
    int r = i % n;
    return r < 0 ? r + n : r;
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
                   disc_xy.capacity() * sizeof(float) + prim_chart.capacity() * sizeof(int);
    for (const auto& c : charts)
        bytes += sizeof(PlanarChart) + c.piece_points.capacity() * sizeof(Vec2) +
                 c.piece_start.capacity() * sizeof(int) +
                 c.borders.capacity() * sizeof(ChartBorder);
    return bytes;
}

// --- Planning and tables ---------------------------------------------------------------------

SurfaceMap plan_surface_map(const Surface& s, int surface_index, int resolution) {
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
            plan_mesh(m, s, h);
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

void build_tables(SurfaceMap& m) {
    assert(!m.too_large);
    if (m.kind == MapKind::Cube) {
        int r = m.resolution;
        m.face_area.assign(size_t(r) * size_t(r), 0.0);
        for (int j = 0; j < r; ++j)
            for (int i = 0; i < r; ++i)
                m.face_area[size_t(j) * size_t(r) + size_t(i)] =
                    m.radius * m.radius *
                    cube_solid_angle(2.0 * i / r - 1, 2.0 * j / r - 1, 2.0 * (i + 1) / r - 1,
                                     2.0 * (j + 1) / r - 1);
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
        for (int c = 0; c < int(m.charts.size()); ++c) build_planar_chart(m, c);
    }
}

// --- Coordinates -----------------------------------------------------------------------------

Vec2 square_to_disc(Vec2 q) {
    double a = q.x, b = q.y;
    if (a == 0 && b == 0) return {0, 0};
    double r, phi;
    if (std::abs(a) > std::abs(b)) {
        r = a;
        phi = (kPi / 4) * (b / a);
    } else {
        r = b;
        phi = kPi / 2 - (kPi / 4) * (a / b);
    }
    return {r * std::cos(phi), r * std::sin(phi)};
}

Vec2 disc_to_square(Vec2 d) {
    double r = std::sqrt(d.x * d.x + d.y * d.y);
    if (r == 0) return {0, 0};
    if (std::abs(d.x) > std::abs(d.y)) {
        double a = std::copysign(r, d.x);
        return {a, a * (4 / kPi) * std::atan(d.y / d.x)};
    }
    double b = std::copysign(r, d.y);
    return {b * (4 / kPi) * std::atan(d.x / d.y), b};
}

int cube_face(const SurfaceMap& m, Vec3 dir, double* u, double* v) {
    Vec3 l = m.frame.to_local(dir);
    double ax = std::abs(l.x), ay = std::abs(l.y), az = std::abs(l.z);
    int f = ax >= ay && ax >= az ? (l.x >= 0 ? 0 : 1)
                                 : (ay >= az ? (l.y >= 0 ? 2 : 3) : (l.z >= 0 ? 4 : 5));
    double along = dot(dir, m.face_axis[size_t(f)]);
    *u = std::clamp(dot(dir, m.face_s[size_t(f)]) / along, -1.0, 1.0);
    *v = std::clamp(dot(dir, m.face_t[size_t(f)]) / along, -1.0, 1.0);
    return f;
}

double cube_solid_angle(double u0, double v0, double u1, double v1) {
    // The solid angle of [0,u] x [0,v] on the plane at unit distance is atan(uv / sqrt(1+u^2+v^2));
    // inclusion-exclusion gives any rectangle.
    auto f = [](double u, double v) { return std::atan2(u * v, std::sqrt(1 + u * u + v * v)); };
    return f(u1, v1) - f(u0, v1) - f(u1, v0) + f(u0, v0);
}

MapCoord to_map(const SurfaceMap& m, Vec3 p, int prim) {
    switch (m.kind) {
        case MapKind::Planar: {
            int chart = m.prim_chart.empty() ? 0
                        : (prim >= 0 && size_t(prim) < m.prim_chart.size())
                            ? m.prim_chart[size_t(prim)]
                            : -1;
            if (chart < 0) return {-1, 0, 0};
            const PlanarChart& c = m.charts[size_t(chart)];
            Vec3 d = p - c.origin;
            return {chart, dot(d, c.s) / c.hu, dot(d, c.t) / c.hv};
        }
        case MapKind::Disc: {
            Vec3 d = p - m.center;
            Vec2 l{dot(d, m.frame.s) / m.radius, dot(d, m.frame.t) / m.radius};
            double r2 = l.x * l.x + l.y * l.y;
            if (r2 > 1) l = l * (1 / std::sqrt(r2));
            Vec2 q = disc_to_square(l);
            double half = 0.5 * m.resolution;
            return {0, (q.x + 1) * half, (q.y + 1) * half};
        }
        case MapKind::Band: {
            Vec3 d = p - m.center;
            double phi = std::atan2(dot(d, m.frame.t), dot(d, m.frame.s));
            if (phi < 0) phi += 2 * kPi;
            return {0, phi / (2 * kPi) * m.width, dot(d, m.frame.n) / m.length * m.height};
        }
        case MapKind::Cube: {
            double u, v;
            int f = cube_face(m, p - m.center, &u, &v);
            double half = 0.5 * m.resolution;
            return {f, (u + 1) * half, (v + 1) * half};
        }
    }
    return {};
}

Vec3 from_map(const SurfaceMap& m, MapCoord c) {
    switch (m.kind) {
        case MapKind::Planar: {
            const PlanarChart& ch = m.charts[size_t(c.chart)];
            return ch.origin + ch.s * (c.x * ch.hu) + ch.t * (c.y * ch.hv);
        }
        case MapKind::Disc: {
            double inv = 2.0 / m.resolution;
            Vec2 d = square_to_disc({c.x * inv - 1, c.y * inv - 1});
            return m.center + (m.frame.s * d.x + m.frame.t * d.y) * m.radius;
        }
        case MapKind::Band: {
            double phi = c.x / m.width * 2 * kPi;
            return m.center + (m.frame.s * std::cos(phi) + m.frame.t * std::sin(phi)) * m.radius +
                   m.frame.n * (c.y / m.height * m.length);
        }
        case MapKind::Cube: {
            double inv = 2.0 / m.resolution;
            size_t f = size_t(c.chart);
            Vec3 d = m.face_axis[f] + m.face_s[f] * (c.x * inv - 1) + m.face_t[f] * (c.y * inv - 1);
            return m.center + normalize(d) * m.radius;
        }
    }
    return {};
}

MapCoord to_level(const SurfaceMap& from, const SurfaceMap& to, MapCoord c) {
    if (c.chart < 0) return c;
    if (from.kind == MapKind::Planar) {
        const PlanarChart &a = from.charts[size_t(c.chart)], &b = to.charts[size_t(c.chart)];
        Vec3 d = a.origin - b.origin;  // the charts share their axes s, t
        return {c.chart, (c.x * a.hu + dot(d, a.s)) / b.hu, (c.y * a.hv + dot(d, a.t)) / b.hv};
    }
    // Discs, bands and cube faces: the grids span the same domain.
    GridRect ra = from.chart_rect(c.chart), rb = to.chart_rect(c.chart);
    return {c.chart, c.x * rb.w / ra.w, c.y * rb.h / ra.h};
}

TangentFrame tangent_frame(const SurfaceMap& m, Vec3 p, MapCoord c) {
    TangentFrame f;
    switch (m.kind) {
        case MapKind::Planar: {
            const PlanarChart& ch = m.charts[size_t(c.chart)];
            f.e1 = ch.s;
            f.e2 = ch.t;
            f.n = ch.n;
            f.texels_per_unit1 = 1 / ch.hu;
            f.texels_per_unit2 = 1 / ch.hv;
            break;
        }
        case MapKind::Disc:
            f.e1 = m.frame.s;
            f.e2 = m.frame.t;
            f.n = m.frame.n;
            f.texels_per_unit1 = f.texels_per_unit2 = 1 / std::sqrt(m.uniform_texel_area);
            break;
        case MapKind::Band: {
            double phi = c.x / m.width * 2 * kPi;
            f.e1 = m.frame.t * std::cos(phi) - m.frame.s * std::sin(phi);
            f.e2 = m.frame.n;
            f.n = cross(f.e1, f.e2);
            f.texels_per_unit1 = m.width / (2 * kPi * m.radius);
            f.texels_per_unit2 = m.height / m.length;
            break;
        }
        case MapKind::Cube: {
            Frame fr(normalize(p - m.center));
            f.e1 = fr.s;
            f.e2 = fr.t;
            f.n = fr.n;
            int r = m.resolution;
            int i = std::clamp(int(c.x), 0, r - 1), j = std::clamp(int(c.y), 0, r - 1);
            f.texels_per_unit1 = f.texels_per_unit2 =
                1 / std::sqrt(m.face_area[size_t(j) * size_t(r) + size_t(i)]);
            break;
        }
    }
    return f;
}

bool resolve_texel(const SurfaceMap& m, int chart, int i, int j, size_t* index) {
    switch (m.kind) {
        case MapKind::Planar: {
            const GridRect& r = m.charts[size_t(chart)].rect;
            if (i < 0 || j < 0 || i >= r.w || j >= r.h) return false;
            *index = size_t(r.y0 + j) * size_t(m.width) + size_t(r.x0 + i);
            return m.area_rel[*index] > 0;
        }
        case MapKind::Disc:
            if (i < 0 || j < 0 || i >= m.width || j >= m.height) return false;
            *index = size_t(j) * size_t(m.width) + size_t(i);
            return true;
        case MapKind::Band:
            if (j < 0 || j >= m.height) return false;
            *index = size_t(j) * size_t(m.width) + size_t(wrap(i, m.width));
            return true;
        case MapKind::Cube: {
            int r = m.resolution;
            if (i < 0 || j < 0 || i >= r || j >= r) {
                // Past the face edge: continue on the face plane and see where that direction
                // lands (a seam, ALGORITHM.md section 5: kernels continue across cube faces).
                size_t f = size_t(chart);
                double inv = 2.0 / r;
                Vec3 d = m.face_axis[f] + m.face_s[f] * ((i + 0.5) * inv - 1) +
                         m.face_t[f] * ((j + 0.5) * inv - 1);
                double u, v;
                chart = cube_face(m, d, &u, &v);
                i = std::clamp(int((u + 1) * 0.5 * r), 0, r - 1);
                j = std::clamp(int((v + 1) * 0.5 * r), 0, r - 1);
            }
            *index = (size_t(chart) * size_t(r) + size_t(j)) * size_t(r) + size_t(i);
            return true;
        }
    }
    return false;
}

Taps bilinear_taps(const SurfaceMap& m, MapCoord c) {
    Taps taps;
    if (c.chart < 0) return taps;
    double fx = c.x - 0.5, fy = c.y - 0.5;
    int i0 = int(std::floor(fx)), j0 = int(std::floor(fy));
    fx -= i0;
    fy -= j0;
    double sum = 0;
    for (int k = 0; k < 4; ++k) {
        int di = k & 1, dj = k >> 1;
        double w = (di ? fx : 1 - fx) * (dj ? fy : 1 - fy);
        size_t index = 0;
        if (w <= 0 || !resolve_texel(m, c.chart, i0 + di, j0 + dj, &index)) continue;
        taps.index[size_t(taps.count)] = index;
        taps.weight[size_t(taps.count)] = w;
        ++taps.count;
        sum += w;
    }
    if (sum > 0) {
        for (int k = 0; k < taps.count; ++k) taps.weight[size_t(k)] /= sum;
        return taps;
    }
    // Off the surface (a point a rounding error outside a polygon, or a hole in a chart): the
    // nearest texel on the surface within two texels.
    taps.count = 0;
    double best = INFINITY;
    int ci = int(std::floor(c.x)), cj = int(std::floor(c.y));
    for (int j = cj - 2; j <= cj + 2; ++j)
        for (int i = ci - 2; i <= ci + 2; ++i) {
            size_t index = 0;
            double d2 = (i + 0.5 - c.x) * (i + 0.5 - c.x) + (j + 0.5 - c.y) * (j + 0.5 - c.y);
            if (d2 < best && resolve_texel(m, c.chart, i, j, &index)) {
                best = d2;
                taps.count = 1;
                taps.index[0] = index;
                taps.weight[0] = 1;
            }
        }
    return taps;
}

}  // namespace penumbra
