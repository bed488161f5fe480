#include "geometry/shapes.h"

#include <cassert>
#include <map>
#include <utility>

namespace penumbra {

namespace {

double triangle_area(Vec3 a, Vec3 b, Vec3 c) { return 0.5 * length(cross(b - a, c - a)); }

Surface polygon_surface(const std::vector<Vec3>& corners) {
    Surface s;
    s.kind = SurfaceKind::Polygon;
    s.polygon = corners;
    Vec3 e1 = corners[1] - corners[0];
    Vec3 n = normalize(cross(e1, corners[2] - corners[0]));
    Vec3 sx = normalize(e1);
    s.frame = Frame(sx, cross(n, sx), n);
    for (size_t k = 1; k + 1 < corners.size(); ++k)
        s.area += triangle_area(corners[0], corners[k], corners[k + 1]);
    return s;
}

Surface disc_surface(Vec3 center, Vec3 normal, double radius, bool closed) {
    Surface s;
    s.kind = SurfaceKind::Disc;
    s.center = center;
    s.radius = radius;
    s.frame = Frame(normalize(normal));
    s.area = kPi * radius * radius;
    s.closed = closed;
    return s;
}

// A mesh bounds a solid when every edge is shared by exactly two triangles.
bool mesh_is_closed(const std::vector<std::array<int, 3>>& tris) {
    std::map<std::pair<int, int>, int> edges;
    for (const auto& t : tris)
        for (int k = 0; k < 3; ++k) {
            int a = t[k], b = t[(k + 1) % 3];
            ++edges[{std::min(a, b), std::max(a, b)}];
        }
    for (const auto& [edge, count] : edges)
        if (count != 2) return false;
    return !edges.empty();
}

}  // namespace

std::vector<Surface> build_surfaces(const Scene& scene) {
    std::vector<Surface> out;
    for (size_t i = 0; i < scene.shapes.size(); ++i) {
        const Shape& shape = scene.shapes[i];
        std::vector<Surface> made;
        std::visit(
            [&](const auto& g) {
                using T = std::decay_t<decltype(g)>;
                if constexpr (std::is_same_v<T, SphereShape>) {
                    Surface s;
                    s.kind = SurfaceKind::Sphere;
                    s.center = g.center;
                    s.radius = g.radius;
                    s.area = 4 * kPi * g.radius * g.radius;
                    s.closed = true;
                    made.push_back(s);
                } else if constexpr (std::is_same_v<T, QuadShape>) {
                    made.push_back(polygon_surface({g.corners.begin(), g.corners.end()}));
                } else if constexpr (std::is_same_v<T, TriangleShape>) {
                    made.push_back(polygon_surface({g.vertices.begin(), g.vertices.end()}));
                } else if constexpr (std::is_same_v<T, DiscShape>) {
                    made.push_back(disc_surface(g.center, g.normal, g.radius, false));
                } else if constexpr (std::is_same_v<T, CylinderShape>) {
                    Vec3 axis = g.top - g.base;
                    double h = length(axis);
                    Surface band;
                    band.kind = SurfaceKind::CylinderBand;
                    band.center = g.base;
                    band.radius = g.radius;
                    band.height = h;
                    band.frame = Frame(axis / h);
                    band.area = 2 * kPi * g.radius * h;
                    band.closed = g.caps;
                    made.push_back(band);
                    if (g.caps) {
                        made.push_back(disc_surface(g.base, -axis / h, g.radius, true));
                        made.push_back(disc_surface(g.top, axis / h, g.radius, true));
                    }
                } else if constexpr (std::is_same_v<T, MeshShape>) {
                    Surface s;
                    s.kind = SurfaceKind::Mesh;
                    s.mesh_vertices = g.vertices;
                    s.mesh_triangles = g.triangles;
                    for (const auto& t : g.triangles)
                        s.area +=
                            triangle_area(g.vertices[t[0]], g.vertices[t[1]], g.vertices[t[2]]);
                    s.closed = mesh_is_closed(g.triangles);
                    made.push_back(std::move(s));
                }
            },
            shape.geometry);
        const char* suffix[] = {".band", ".cap0", ".cap1"};
        for (size_t k = 0; k < made.size(); ++k) {
            made[k].shape = int(i);
            made[k].material = shape.material;
            made[k].name = shape.name + (made.size() > 1 ? suffix[k] : "");
            out.push_back(std::move(made[k]));
        }
    }
    return out;
}

std::optional<double> intersect_sphere(Vec3 center, double radius, const Ray& ray, double tmin,
                                       double tmax) {
    // Distance-to-closest-approach form: keeps precision for rays that start far away.
    Vec3 f = ray.origin - center;
    double b = -dot(f, ray.direction);
    Vec3 perp = f + ray.direction * b;
    double disc = radius * radius - length_squared(perp);
    if (disc < 0) return std::nullopt;
    double q = std::sqrt(disc);
    double t0 = b - q, t1 = b + q;
    if (t0 > tmin && t0 < tmax) return t0;
    if (t1 > tmin && t1 < tmax) return t1;
    return std::nullopt;
}

std::optional<double> intersect_analytic(const Surface& s, const Ray& ray, double tmin,
                                         double tmax) {
    switch (s.kind) {
        case SurfaceKind::Sphere:
            return intersect_sphere(s.center, s.radius, ray, tmin, tmax);
        case SurfaceKind::Disc: {
            double dn = dot(ray.direction, s.frame.n);
            if (dn == 0) return std::nullopt;
            double t = dot(s.center - ray.origin, s.frame.n) / dn;
            if (!(t > tmin && t < tmax)) return std::nullopt;
            if (length_squared(ray.at(t) - s.center) > s.radius * s.radius) return std::nullopt;
            return t;
        }
        case SurfaceKind::CylinderBand: {
            Vec3 o = s.frame.to_local(ray.origin - s.center);
            Vec3 d = s.frame.to_local(ray.direction);
            double a = d.x * d.x + d.y * d.y;
            if (a == 0) return std::nullopt;
            // Closest-approach form in the cross-section plane, as for spheres.
            double tc = -(o.x * d.x + o.y * d.y) / a;
            double px = o.x + tc * d.x, py = o.y + tc * d.y;
            double disc = s.radius * s.radius - (px * px + py * py);
            if (disc < 0) return std::nullopt;
            double q = std::sqrt(disc / a);
            for (double t : {tc - q, tc + q}) {
                if (!(t > tmin && t < tmax)) continue;
                double z = o.z + t * d.z;
                if (z >= 0 && z <= s.height) return t;
            }
            return std::nullopt;
        }
        default:
            assert(false && "not an analytic surface");
            return std::nullopt;
    }
}

Vec3 surface_normal(const Surface& s, Vec3 p, int prim) {
    switch (s.kind) {
        case SurfaceKind::Sphere:
            return normalize(p - s.center);
        case SurfaceKind::Polygon:
        case SurfaceKind::Disc:
            return s.frame.n;
        case SurfaceKind::CylinderBand: {
            Vec3 l = s.frame.to_local(p - s.center);
            return normalize(s.frame.s * l.x + s.frame.t * l.y);
        }
        case SurfaceKind::Mesh: {
            const auto& t = s.mesh_triangles[size_t(prim)];
            const auto& v = s.mesh_vertices;
            return normalize(cross(v[t[1]] - v[t[0]], v[t[2]] - v[t[0]]));
        }
    }
    return {0, 0, 1};
}

Vec2 surface_uv(const Surface& s, Vec3 p, int prim) {
    switch (s.kind) {
        case SurfaceKind::Sphere: {
            Vec3 d = normalize(p - s.center);
            double phi = std::atan2(d.y, d.x);
            if (phi < 0) phi += 2 * kPi;
            return {phi, std::clamp(d.z, -1.0, 1.0)};
        }
        case SurfaceKind::Polygon: {
            Vec3 q = p - s.polygon[0];
            return {dot(q, s.frame.s), dot(q, s.frame.t)};
        }
        case SurfaceKind::Disc: {
            Vec3 q = p - s.center;
            return {dot(q, s.frame.s), dot(q, s.frame.t)};
        }
        case SurfaceKind::CylinderBand: {
            Vec3 l = s.frame.to_local(p - s.center);
            double phi = std::atan2(l.y, l.x);
            if (phi < 0) phi += 2 * kPi;
            return {phi, l.z};
        }
        case SurfaceKind::Mesh: {
            const auto& t = s.mesh_triangles[size_t(prim)];
            const auto& v = s.mesh_vertices;
            Vec3 e1 = v[t[1]] - v[t[0]], e2 = v[t[2]] - v[t[0]], q = p - v[t[0]];
            double d11 = dot(e1, e1), d12 = dot(e1, e2), d22 = dot(e2, e2);
            double q1 = dot(q, e1), q2 = dot(q, e2);
            double det = d11 * d22 - d12 * d12;
            return {(d22 * q1 - d12 * q2) / det, (d11 * q2 - d12 * q1) / det};
        }
    }
    return {};
}

void complete_hit(const Surface& s, const Ray& ray, double t, int prim, Hit& hit) {
    hit.t = t;
    hit.p = ray.at(t);
    hit.prim = prim;
    hit.ng = surface_normal(s, hit.p, prim);
    hit.ns = hit.ng;
}

}  // namespace penumbra
