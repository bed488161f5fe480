// The area-preserving (u, v) parameterisations of the illumination maps (ALGORITHM.md
// section 5): where on its map a world point lies, where a texel lies in the world, which
// texels are on the surface and how much surface area each one stands for.
//
//   Polygon   one planar chart: parallel projection onto the polygon's plane.
//   Mesh      charts that follow the surface (segment_mesh): edge-connected triangles whose
//             normals lie within kChartConeDegrees of the chart's axis (or, for a chart of a
//             few triangles merged into its neighbour, kMergeConeDegrees), projected in parallel
//             onto the plane across that axis, packed into an atlas with a one-texel gutter.
//             The projection shrinks a triangle's area by at most that cone's cosine; each
//             texel's area counts the surface it stands for, so areas stay exact. Kernels fold
//             back at a mesh's open edges and creases and continue across the seams between
//             charts where the surface is smooth (ChartBorder::across, splat.cpp). A flat mesh
//             is one chart, as exact as a polygon's. from_map gives the point on a chart's
//             plane, which for a curved chart lies off the surface (by up to the chart's
//             sagitta).
//   Disc      the concentric square-to-disc map (Shirley and Chiu 1997), exactly area
//             preserving: every texel has area pi r^2 / R^2.
//   Band      unrolled: x = phi (wraps), y = height; every texel has the same area.
//   Sphere    a cube map, with the exact area of each texel (closed-form solid angle of the
//             texel's square on the face plane, times r^2).
//
// Texel coordinates are continuous: texel (i, j) covers [i, i+1] x [j, j+1] of its chart
// (a planar chart's rectangle, a cube face, or the whole grid), its centre at (i+.5, j+.5).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "core/math.h"
#include "geometry/surface.h"

namespace penumbra {

enum class MapKind { Planar, Disc, Band, Cube };

struct GridRect {
    int x0 = 0, y0 = 0, w = 0, h = 0;
};

// A straight piece of a chart's outline (an edge of its domain not shared with another of its
// triangles), in chart texel coordinates, oriented so that the surface lies on its left.
// Splats reflect the part of a kernel that falls across it back onto the surface (splat.h),
// unless it is a seam: the surface continues smoothly into chart `across` there, and kernels
// continue into it.
struct ChartBorder {
    Vec2 a, b;
    int across = -1;
};

// A planar chart: a rectangle of texels onto which coplanar triangles (or one convex polygon)
// are projected in parallel along the plane normal.
struct PlanarChart {
    GridRect rect;          // in the storage grid (atlas), gutter included
    Vec3 origin;            // world point at chart coordinates (0, 0)
    Vec3 s, t, n;           // unit axes: x along s, y along t, n the plane normal
    double hu = 0, hv = 0;  // texel size along s and t
    // The chart's domain, convex pieces in chart texel coordinates: piece k has the corners
    // piece_points[piece_start[k] .. piece_start[k + 1]).
    std::vector<Vec2> piece_points;
    std::vector<int> piece_start{0};
    std::vector<ChartBorder> borders;
    // Texels that a mesh chart's triangles cover more than once in projection: the chart
    // overlaps itself (a ramp winding round an axis within the chart's cone, say), and the
    // layers share those texels' irradiance. Zero for every chart the segmentation makes of a
    // surface that is a height field over the chart's plane.
    int overlapping = 0;
    // Every texel of the rectangle is on the surface (area_rel > 0): a quad's chart, say. Set
    // with the tables (build_tables); lookups inside it need not check each tap.
    bool full = false;
    // Every texel of the rectangle has area_rel exactly 1 (a quad's chart): splats need not read
    // it, which spares them a load per texel from a table as large as the texels.
    bool unit_area = false;
    int piece_count() const { return int(piece_start.size()) - 1; }
    double texel_area() const { return hu * hv; }
};

// A mesh cut into charts, once for all the levels of its map (the segmentation does not depend
// on the texel size). Chart c's triangles are tris[start[c] .. start[c + 1]), in index order;
// its outline is loops of vertex indices, each walked with the chart on its left,
// loop_vertices[loop_start[l] .. loop_start[l + 1]) for l in [chart_loops[c],
// chart_loops[c + 1]).
struct MeshCharts {
    std::vector<int> chart_of;  // per triangle; -1 for degenerate ones
    std::vector<int> start{0}, tris;
    std::vector<Vec3> axis;   // per chart: the unit normal it is projected along
    std::vector<Vec3> x_dir;  // per chart: its x axis (before projection onto the plane)
    std::vector<int> chart_loops{0}, loop_start{0}, loop_vertices;
    // Per loop vertex: the chart across the outline edge from it to the next vertex where the
    // surface continues smoothly (normals within kSeamDegrees), else -1 (an open edge or a
    // crease).
    std::vector<int> loop_across;
    // Per chart: its triangles' bounds (umin, umax, vmin, vmax) along its plane's axes about
    // its first triangle's first vertex, the same for every level of its map.
    std::vector<std::array<double, 4>> bounds;
    int count() const { return int(axis.size()); }
    size_t bytes() const;
};

// The charts of a mesh: grown from seeds in triangle order over shared edges (edges used by
// exactly two triangles), taking a triangle while its normal is within kChartCone of the
// seed's; then charts of at most 4 triangles join a larger neighbour whose axis is within
// kMergeConeDegrees of all their normals; then a chart whose projection covers some point
// twice is split (breadth-first halves) until none does. Deterministic and linear in the
// triangle count.
constexpr double kChartConeDegrees = 30;
constexpr double kSeamDegrees = 20;
constexpr double kMergeConeDegrees = 45;
std::shared_ptr<const MeshCharts> segment_mesh(const Surface& surface);

// Where a point lies on a map: `chart` is the planar chart (Planar), the cube face (Cube) or 0.
struct MapCoord {
    int chart = 0;
    double x = 0, y = 0;
};

// Up to four texels with normalised weights (bilinear taps restricted to the surface).
struct Taps {
    int count = 0;
    // interior_taps: the storage row of taps 0 and 1 (2 and 3 lie on the next); -1 otherwise.
    int row = -1;
    std::array<size_t, 4> index{};
    std::array<double, 4> weight{};
};

struct SurfaceMap {
    MapKind kind = MapKind::Planar;
    int surface = -1;
    int resolution = 0;         // R: texels along map_extent() (resolution.h)
    int log2_resolution = -1;   // n with R = 2^n, or -1 in density mode
    int width = 0, height = 0;  // storage grid; a cube map stores its faces as R x 6R
    bool too_large = false;     // planning stopped: the request cannot be allocated
    double planned_texels = 0;  // estimate used by the memory check

    // Geometry (copied from the Surface so the map stands alone).
    Vec3 center;
    Frame frame;
    double radius = 0;
    double length = 0;  // band height

    // Planar: charts; a mesh's map also shares its segmentation with its other levels.
    std::vector<PlanarChart> charts;
    std::shared_ptr<const MeshCharts> mesh;
    bool owns_mesh_tables = true;  // counts the segmentation's bytes (one level of a pyramid)
    // Planar maps of curved charts: 1 where a texel and its 8 neighbours are wholly on the
    // surface (elsewhere area_rel == 1 says as much for flat charts). Empty for flat maps.
    std::vector<uint8_t> whole;

    // Effective texel areas. The lookup is a renormalised bilinear basis, so the area a texel
    // stands for is the integral over the surface of its lookup weight, not the area of its
    // square; with that area a uniform flux deposited through the same weights reads back
    // exactly uniform, up to borders and partially covered texels. Planar: relative to the
    // chart's texel area (0 = not on the surface); Cube: relative to face_area. Disc and band
    // texels are whole and their grids regular, where the two areas agree.
    std::vector<float> area_rel;

    double uniform_texel_area = 0;  // Disc, Band: every texel has this area
    std::vector<double> face_area;  // Cube: exact R x R texel areas (solid angle r^2), per face
    std::vector<float> disc_xy;     // Disc: texel centroids (x, y) / radius in the disc's frame
    std::array<Vec3, 6> face_axis{}, face_s{}, face_t{};

    size_t texel_count() const { return size_t(width) * size_t(height); }
    // The chart of a mesh's triangle (-1 for degenerate ones); 0 on a polygon.
    int chart_of_prim(int prim) const {
        if (!mesh) return 0;
        return prim >= 0 && size_t(prim) < mesh->chart_of.size() ? mesh->chart_of[size_t(prim)]
                                                                 : -1;
    }
    // Whether the texel and its 8 neighbours are wholly on the surface (a planar map).
    bool whole_texel(size_t index) const {
        return whole.empty() ? area_rel[index] == 1.0f : whole[index] != 0;
    }
    GridRect chart_rect(int chart) const;
    // Index into the map's texels of texel (i, j) of a chart (i, j already inside it).
    size_t texel_index(int chart, int i, int j) const {
        GridRect r = chart_rect(chart);
        return size_t(r.y0 + j) * size_t(width) + size_t(r.x0 + i);
    }
    // World area the texel stands for (0 if it is not on the surface).
    double texel_area(int chart, size_t index) const;
    // Bytes of the layout tables (not the texel power).
    size_t table_bytes() const;
};

// Dimensions and geometry of a map at resolution R, without per-texel tables (cheap: used to
// check the memory cap before anything large is allocated). A mesh is segmented unless its
// segmentation is given (the other levels of its pyramid).
SurfaceMap plan_surface_map(const Surface& surface, int surface_index, int resolution,
                            std::shared_ptr<const MeshCharts> charts = nullptr);

// Per-texel tables: planar coverage and effective areas, the cube map's area tables. `surface`
// is the one the map was planned from (a mesh's triangles are read again).
void build_tables(SurfaceMap& map, const Surface& surface);
// The same for every level of one surface's map pyramid (all planned from `surface`; a mesh's
// levels share its segmentation), in parallel: a mesh's charts are built one at a time over
// all the levels, so that each triangle is read from the mesh once.
void build_tables(std::span<SurfaceMap* const> levels, const Surface& surface);

// World point -> map coordinates. For meshes `prim` selects the chart; points are projected
// onto the surface first.
MapCoord to_map(const SurfaceMap& map, Vec3 p, int prim);
// to_map of a planar map (a polygon's chart, or a mesh's), inline for the eye pass's lookups.
inline MapCoord planar_to_map(const SurfaceMap& m, Vec3 p, int prim) {
    int chart = m.chart_of_prim(prim);
    if (chart < 0) return {-1, 0, 0};
    const PlanarChart& c = m.charts[size_t(chart)];
    Vec3 d = p - c.origin;
    return {chart, dot(d, c.s) / c.hu, dot(d, c.t) / c.hv};
}

// Map coordinates -> world point (inverse of to_map on the surface).
Vec3 from_map(const SurfaceMap& map, MapCoord c);

// For each texel of a mesh map's chart (index j * w + i of its rect): the mesh point that
// projects onto the texel's centre, the triangle it lies on (prim) and that triangle's normal
// (on the side of the chart's axis). from_map gives the point on the chart's plane instead,
// which for a curved chart lies off the surface. A texel whose centre is off the chart's
// triangles takes the nearest point of the triangle it is least outside of; a texel no
// triangle reaches keeps prim -1.
struct SurfacePoint {
    int prim = -1;
    Vec3 p, n;
};
std::vector<SurfacePoint> chart_surface_points(const SurfaceMap& map, const Surface& surface,
                                               int chart);

// The same surface point on another grid of the same surface (a coarser level of a map
// pyramid, illumination_map.h): both maps planned from the same Surface, so charts and faces
// correspond one to one and only the texel scale (and a mesh chart's gutter) differs.
inline MapCoord to_level(const SurfaceMap& from, const SurfaceMap& to, MapCoord c) {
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

// Orthonormal tangent axes at a point of the surface, and how many texels one world unit
// spans along each (exact for planar charts and bands; for discs and spheres an isotropic
// local scale, 1 / sqrt(local texel area)).
struct TangentFrame {
    Vec3 e1, e2, n;
    double texels_per_unit1 = 1, texels_per_unit2 = 1;
};
TangentFrame tangent_frame(const SurfaceMap& map, Vec3 p, MapCoord c);

// Whether texel (i, j) of `chart` (which may lie outside the chart: band wrap, a neighbouring
// cube face) is on the surface, and its index. Planar charts and the disc and band's
// height never extend past their rectangle, so kernels stop at chart borders and gutters.
bool resolve_texel(const SurfaceMap& map, int chart, int i, int j, size_t* index);

// The common case of bilinear_taps, inline for the eye pass, whose every lookup takes it: all
// four taps inside one grid (chart, disc, band or cube face), none of zero weight. Writes them
// to `out` and returns true, or returns false and leaves `out` alone; bilinear_taps_general
// takes every case and gives the same taps in this one.
inline bool interior_taps(const SurfaceMap& m, MapCoord c, Taps& out) {
    if (c.chart < 0) return false;
    double fx = c.x - 0.5, fy = c.y - 0.5;
    // Both non-negative (and in int range), so truncation is the floor: one instruction, where
    // std::floor without SSE4.1 is a dozen. The rest are off the grid, for the general path.
    if (!(fx >= 0 && fy >= 0 && fx < 0x1p30 && fy < 0x1p30)) return false;
    const int i0 = int(fx), j0 = int(fy);  // so both are non-negative below
    fx -= i0;
    fy -= j0;
    if (!(fx > 0 && fy > 0)) return false;
    size_t base = 0, row = 0;
    int storage_row = j0;
    switch (m.kind) {
        case MapKind::Planar: {
            const PlanarChart& ch = m.charts[size_t(c.chart)];
            const GridRect& r = ch.rect;
            if (i0 + 1 >= r.w || j0 + 1 >= r.h) return false;
            row = size_t(m.width);
            storage_row = r.y0 + j0;
            base = size_t(storage_row) * row + size_t(r.x0 + i0);
            if (!ch.full && !(m.area_rel[base] > 0 && m.area_rel[base + 1] > 0 &&
                              m.area_rel[base + row] > 0 && m.area_rel[base + row + 1] > 0))
                return false;
            break;
        }
        case MapKind::Disc:
        case MapKind::Band:
            // A band's seam (i0 + 1 == width) wraps: the general path takes it.
            if (i0 + 1 >= m.width || j0 + 1 >= m.height) return false;
            row = size_t(m.width);
            base = size_t(j0) * row + size_t(i0);
            break;
        case MapKind::Cube: {
            const int r = m.resolution;
            if (i0 + 1 >= r || j0 + 1 >= r) return false;
            row = size_t(r);
            storage_row = c.chart * r + j0;
            base = size_t(storage_row) * size_t(r) + size_t(i0);
            break;
        }
    }
    out.count = 4;
    out.row = storage_row;
    out.index[0] = base;
    out.index[1] = base + 1;
    out.index[2] = base + row;
    out.index[3] = base + row + 1;
    out.weight[0] = (1 - fx) * (1 - fy);
    out.weight[1] = fx * (1 - fy);
    out.weight[2] = (1 - fx) * fy;
    out.weight[3] = fx * fy;
    return true;
}
Taps bilinear_taps_general(const SurfaceMap& map, MapCoord c);
// Bilinear taps at a map point over the texels on the surface, renormalised: the lookup's
// basis and the deposit of a kernel smaller than a texel (ALGORITHM.md section 5).
inline Taps bilinear_taps(const SurfaceMap& m, MapCoord c) {
    Taps taps;
    return interior_taps(m, c, taps) ? taps : bilinear_taps_general(m, c);
}

// The shape-specific maps, exposed for tests.
Vec2 square_to_disc(Vec2 square);  // [-1,1]^2 -> unit disc, Jacobian pi/4 everywhere
Vec2 disc_to_square(Vec2 disc);
// Cube face of a direction, with face coordinates (u, v) in [-1, 1].
int cube_face(const SurfaceMap& map, Vec3 dir, double* u, double* v);
// Solid angle of the face-plane rectangle [u0,u1] x [v0,v1] at unit distance.
double cube_solid_angle(double u0, double v0, double u1, double v1);

}  // namespace penumbra
