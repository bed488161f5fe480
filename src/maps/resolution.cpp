#include "maps/resolution.h"

#include <algorithm>
#include <cassert>
#include <limits>
#include <vector>

#include "core/parallel.h"

namespace penumbra {

namespace {

double segment_distance(Vec3 p, Vec3 a, Vec3 b) {
    Vec3 ab = b - a;
    double len2 = length_squared(ab);
    double t = len2 > 0 ? std::clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
    return length(p - (a + ab * t));
}

// Distance to a planar convex polygon: to the plane if the foot lies inside, else to the
// nearest edge.
double convex_polygon_distance(Vec3 p, const Vec3* corners, size_t count) {
    Vec3 n = cross(corners[1] - corners[0], corners[2] - corners[0]);
    double nlen = length(n);
    if (nlen > 0) {
        n = n / nlen;
        Vec3 foot = p - n * dot(p - corners[0], n);
        bool inside = true;
        for (size_t i = 0; i < count && inside; ++i) {
            Vec3 e = corners[(i + 1) % count] - corners[i];
            inside = dot(cross(e, foot - corners[i]), n) >= 0;
        }
        if (inside) return std::abs(dot(p - corners[0], n));
    }
    double best = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < count; ++i)
        best = std::min(best, segment_distance(p, corners[i], corners[(i + 1) % count]));
    return best;
}

}  // namespace

double pixel_angle(const Camera& camera) {
    return camera.fov_degrees * (kPi / 180.0) / double(std::max(camera.height, 1));
}

double nearest_distance(const Surface& s, Vec3 p) {
    switch (s.kind) {
        case SurfaceKind::Sphere:
            return std::abs(length(p - s.center) - s.radius);
        case SurfaceKind::Polygon:
            return convex_polygon_distance(p, s.polygon.data(), s.polygon.size());
        case SurfaceKind::Disc: {
            Vec3 d = p - s.center;
            double h = dot(d, s.frame.n);
            Vec3 in_plane = d - s.frame.n * h;
            double rho = length(in_plane);
            double out = std::max(rho - s.radius, 0.0);
            return std::sqrt(h * h + out * out);
        }
        case SurfaceKind::CylinderBand: {
            Vec3 d = p - s.center;
            double h = dot(d, s.frame.n);
            double rho = length(d - s.frame.n * h);
            double dh = h - std::clamp(h, 0.0, s.height);
            double dr = rho - s.radius;
            return std::sqrt(dh * dh + dr * dr);
        }
        case SurfaceKind::Mesh: {
            // In blocks, in parallel: the minimum does not depend on their order.
            constexpr size_t kBlock = 1 << 16;
            size_t n = s.mesh_triangles.size(), blocks = (n + kBlock - 1) / kBlock;
            std::vector<double> best(blocks, std::numeric_limits<double>::infinity());
            parallel_for(blocks, 0, [&](size_t b) {
                for (size_t k = b * kBlock; k < std::min(n, (b + 1) * kBlock); ++k) {
                    const auto& tri = s.mesh_triangles[k];
                    Vec3 c[3] = {s.mesh_vertices[size_t(tri[0])], s.mesh_vertices[size_t(tri[1])],
                                 s.mesh_vertices[size_t(tri[2])]};
                    best[b] = std::min(best[b], convex_polygon_distance(p, c, 3));
                }
            });
            return blocks ? *std::min_element(best.begin(), best.end())
                          : std::numeric_limits<double>::infinity();
        }
    }
    return 0;
}

double map_extent(const Surface& s) {
    switch (s.kind) {
        case SurfaceKind::Sphere:
        case SurfaceKind::Disc:
            return 2 * s.radius;
        case SurfaceKind::CylinderBand:
            return std::max(2 * kPi * s.radius, s.height);
        case SurfaceKind::Polygon: {
            // In the polygon's plane, axes along its longest edge: the frame its chart uses.
            const std::vector<Vec3>& v = s.polygon;
            size_t best = 0;
            for (size_t k = 0; k < v.size(); ++k)
                if (length_squared(v[(k + 1) % v.size()] - v[k]) >
                    length_squared(v[(best + 1) % v.size()] - v[best]))
                    best = k;
            Vec3 n = normalize(cross(v[1] - v[0], v[2] - v[0]));
            Vec3 e = normalize(v[(best + 1) % v.size()] - v[best]);
            Vec3 t = cross(n, e);
            double u0 = INFINITY, u1 = -INFINITY, t0 = INFINITY, t1 = -INFINITY;
            for (Vec3 q : v) {
                u0 = std::min(u0, dot(q, e));
                u1 = std::max(u1, dot(q, e));
                t0 = std::min(t0, dot(q, t));
                t1 = std::max(t1, dot(q, t));
            }
            return std::max(u1 - u0, t1 - t0);
        }
        case SurfaceKind::Mesh: {
            const std::vector<Vec3>& v = s.mesh_vertices;
            if (v.empty()) return 0;
            Vec3 lo = v[0], hi = v[0];
            for (Vec3 q : v) {
                lo = min(lo, q);
                hi = max(hi, q);
            }
            return max_component(hi - lo);
        }
    }
    return 0;
}

int unclamped_view_log2(const Surface& s, const Camera& camera) {
    double extent = map_extent(s);
    double max_texel = 0.5 * nearest_distance(s, camera.position) * pixel_angle(camera);
    if (!(max_texel > 0)) return std::numeric_limits<int>::max();  // camera on the surface
    double ratio = extent / max_texel;
    if (ratio <= 1) return 0;
    // ceil(log2) computed on the ratio itself so exact powers of two are not rounded up.
    int n = int(std::ceil(std::log2(ratio)));
    while (n > 0 && std::ldexp(1.0, n - 1) >= ratio) --n;
    while (std::ldexp(1.0, n) < ratio) ++n;
    return n;
}

MapResolution choose_resolution(const Surface& s, const Camera& camera,
                                const MapSettings& settings) {
    if (settings.map_density > 0) {
        double r = std::ceil(map_extent(s) * settings.map_density - 1e-9);
        // Beyond 2^30 texels a side no map can be allocated anyway; the memory cap reports it.
        return {int(std::clamp(r, 1.0, double(1 << 30))), -1};
    }
    assert(settings.min_log2 >= 0 && settings.min_log2 <= settings.max_log2);
    int n = std::clamp(unclamped_view_log2(s, camera), settings.min_log2, settings.max_log2);
    return {1 << n, n};
}

}  // namespace penumbra
