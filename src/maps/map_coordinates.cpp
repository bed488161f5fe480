// Map coordinates (parameterisation.h): the square-disc and cube-face maps, world points to map
// coordinates and back, tangent frames, and the texels and bilinear taps of a map point. These
// read a SurfaceMap's tables; building them is parameterisation.cpp's.
#include <algorithm>
#include <cassert>
#include <cmath>

#include "maps/parameterisation.h"

namespace penumbra {

namespace {

int wrap(int i, int n) {
    int r = i % n;
    return r < 0 ? r + n : r;
}

}  // namespace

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
        case MapKind::Planar:
            return planar_to_map(m, p, prim);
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

std::vector<SurfacePoint> chart_surface_points(const SurfaceMap& m, const Surface& s, int ci) {
    assert(m.mesh && ci >= 0 && ci < m.mesh->count());
    const PlanarChart& c = m.charts[size_t(ci)];
    const GridRect r = c.rect;
    std::vector<SurfacePoint> out(size_t(r.w) * size_t(r.h));
    std::vector<double> outside(out.size(), INFINITY);  // how far the centre is off the triangle
    const MeshCharts& mc = *m.mesh;
    for (int k = mc.start[size_t(ci)]; k < mc.start[size_t(ci) + 1]; ++k) {
        const int prim = mc.tris[size_t(k)];
        const auto& tri = s.mesh_triangles[size_t(prim)];
        Vec3 v[3];
        Vec2 q[3];
        for (int a = 0; a < 3; ++a) {
            v[a] = s.mesh_vertices[size_t(tri[size_t(a)])];
            Vec3 d = v[a] - c.origin;
            q[a] = {dot(d, c.s) / c.hu, dot(d, c.t) / c.hv};
        }
        const double det =
            (q[1].x - q[0].x) * (q[2].y - q[0].y) - (q[2].x - q[0].x) * (q[1].y - q[0].y);
        if (std::abs(det) < 1e-300) continue;  // degenerate in projection
        Vec3 n = normalize(cross(v[1] - v[0], v[2] - v[0]));
        if (dot(n, c.n) < 0) n = -n;
        const double x0 = std::min({q[0].x, q[1].x, q[2].x}),
                     x1 = std::max({q[0].x, q[1].x, q[2].x});
        const double y0 = std::min({q[0].y, q[1].y, q[2].y}),
                     y1 = std::max({q[0].y, q[1].y, q[2].y});
        // The texels the triangle reaches, one more each way for the border texels' centres.
        const int i0 = std::max(0, int(std::floor(x0)) - 1), i1 = std::min(r.w - 1, int(x1) + 1);
        const int j0 = std::max(0, int(std::floor(y0)) - 1), j1 = std::min(r.h - 1, int(y1) + 1);
        for (int j = j0; j <= j1; ++j)
            for (int i = i0; i <= i1; ++i) {
                const double px = i + 0.5, py = j + 0.5;
                double b1 =
                    ((px - q[0].x) * (q[2].y - q[0].y) - (q[2].x - q[0].x) * (py - q[0].y)) / det;
                double b2 =
                    ((q[1].x - q[0].x) * (py - q[0].y) - (px - q[0].x) * (q[1].y - q[0].y)) / det;
                double b0 = 1 - b1 - b2;
                const double off = std::max({0.0, -b0, -b1, -b2});
                const size_t t = size_t(j) * size_t(r.w) + size_t(i);
                if (!(off < outside[t])) continue;
                outside[t] = off;
                if (off > 0) {  // clamped into the triangle
                    b0 = std::max(b0, 0.0);
                    b1 = std::max(b1, 0.0);
                    b2 = std::max(b2, 0.0);
                    const double sum = b0 + b1 + b2;
                    b0 /= sum;
                    b1 /= sum;
                    b2 /= sum;
                }
                out[t] = {prim, v[0] * b0 + v[1] * b1 + v[2] * b2, n};
            }
    }
    return out;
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

Taps bilinear_taps_general(const SurfaceMap& m, MapCoord c) {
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
    // A whole stencil's weights sum to 1 already (to rounding); a partial one renormalises.
    if (taps.count == 4) return taps;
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
