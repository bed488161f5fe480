#include "geometry/emitter.h"

#include "geometry/shapes.h"

namespace penumbra {

namespace {

// A convex polygon emitter from corners in order; it emits toward (v1 - v0) x (v2 - v0)
// (the parser checked convexity and planarity, so every consecutive triple turns that way).
Emitter polygon_emitter(const std::vector<Vec3>& v, Rgb power, bool two_sided) {
    Emitter e;
    e.kind = EmitterKind::Polygon;
    e.power = power;
    e.two_sided = two_sided;
    e.vertices = v;
    Vec3 n = normalize(cross(v[1] - v[0], v[2] - v[0]));
    Vec3 s = normalize(v[1] - v[0]);
    e.frame = Frame(s, cross(n, s), n);
    // Area centroid of the fan.
    Vec3 c(0.0);
    double area = 0;
    for (size_t k = 1; k + 1 < v.size(); ++k) {
        double a = 0.5 * length(cross(v[k] - v[0], v[k + 1] - v[0]));
        c += (v[0] + v[k] + v[k + 1]) * (a / 3);
        area += a;
    }
    e.area = area;
    e.center = c / area;
    for (Vec3 p : v) e.radius = std::max(e.radius, length(p - e.center));
    if (v.size() == 4) {
        bool right = true;
        for (size_t k = 0; k < 4; ++k) {
            Vec3 a = normalize(v[(k + 1) % 4] - v[k]), b = normalize(v[(k + 3) % 4] - v[k]);
            right = right && std::abs(dot(a, b)) < 1e-9;
        }
        e.rectangle = right;
    }
    return e;
}

}  // namespace

Emitter make_emitter(const Luminaire& l) {
    if (const auto* s = std::get_if<SphereLuminaire>(&l)) {
        Emitter e;
        e.kind = EmitterKind::Sphere;
        e.center = s->center;
        e.radius = s->radius;
        e.power = s->power;
        e.area = 4 * kPi * s->radius * s->radius;
        return e;
    }
    if (const auto* q = std::get_if<QuadLuminaire>(&l))
        return polygon_emitter({q->corners.begin(), q->corners.end()}, q->power, q->two_sided);
    if (const auto* p = std::get_if<PolygonLuminaire>(&l))
        return polygon_emitter(p->vertices, p->power, p->two_sided);
    const auto& d = std::get<DiscLuminaire>(l);
    Emitter e;
    e.kind = EmitterKind::Disc;
    e.center = d.center;
    e.radius = d.radius;
    e.power = d.power;
    e.two_sided = d.two_sided;
    e.frame = Frame(normalize(d.normal));
    e.area = kPi * d.radius * d.radius;
    return e;
}

std::optional<double> intersect_emitter(const Emitter& e, const Ray& ray, double tmin,
                                        double tmax) {
    if (e.is_sphere()) return intersect_sphere(e.center, e.radius, ray, tmin, tmax);
    double dn = dot(ray.direction, e.frame.n);
    if (dn == 0) return std::nullopt;
    double t = dot(e.center - ray.origin, e.frame.n) / dn;
    if (!(t > tmin && t < tmax)) return std::nullopt;
    Vec3 p = ray.at(t);
    if (e.kind == EmitterKind::Disc) {
        if (length_squared(p - e.center) > e.radius * e.radius) return std::nullopt;
        return t;
    }
    // Inside every edge of the convex polygon.
    const auto& v = e.vertices;
    for (size_t k = 0; k < v.size(); ++k) {
        Vec3 a = v[k], b = v[(k + 1) % v.size()];
        if (dot(cross(b - a, p - a), e.frame.n) < 0) return std::nullopt;
    }
    return t;
}

Vec3 emitter_normal(const Emitter& e, Vec3 p) {
    return e.is_sphere() ? normalize(p - e.center) : e.frame.n;
}

std::vector<Vec3> emitter_polygon(const Emitter& e, int disc_sides) {
    if (e.kind == EmitterKind::Polygon) return e.vertices;
    std::vector<Vec3> out;
    if (e.kind != EmitterKind::Disc) return out;
    // A regular n-gon of circumradius r has area (n / 2) r^2 sin(2 pi / n).
    int n = std::max(3, disc_sides);
    double r = e.radius * std::sqrt(2 * kPi / (n * std::sin(2 * kPi / n)));
    for (int k = 0; k < n; ++k) {
        double phi = 2 * kPi * k / n;
        out.push_back(e.center + (e.frame.s * std::cos(phi) + e.frame.t * std::sin(phi)) * r);
    }
    return out;
}

}  // namespace penumbra
