#include "optics/light_sampling.h"

#include <algorithm>

#include "optics/area_light.h"
#include "optics/bsdf.h"
#include "optics/luminaire.h"

namespace penumbra {

EmissionSample sample_emission(const SphereLuminaire& l, Vec2 u_point, Vec2 u_direction) {
    EmissionSample e;
    e.normal = sample_uniform_sphere(u_point);
    e.point = l.center + e.normal * l.radius;
    e.direction = sample_cosine_hemisphere(e.normal, u_direction);
    e.pdf_area = emission_pdf_area(l);
    e.pdf_direction = emission_pdf_direction(e.normal, e.direction);
    return e;
}

std::optional<ConnectionSample> sample_connection(const SphereLuminaire& l, Vec3 x, Vec2 u) {
    auto cone = sphere_cone(l, x);
    if (!cone) return std::nullopt;
    ConeSample cs = sample_sphere_cone(l, *cone, u);
    ConnectionSample c;
    c.direction = cs.direction;
    c.distance = cs.distance;
    c.point = x + cs.direction * cs.distance;
    c.normal = normalize(c.point - l.center);
    double cos_l = std::max(0.0, -dot(c.normal, c.direction));
    c.pdf_area = cs.pdf * cos_l / (cs.distance * cs.distance);
    return c;
}

double connection_pdf_area(const SphereLuminaire& l, Vec3 x, Vec3 point, Vec3 normal) {
    auto cone = sphere_cone(l, x);
    if (!cone) return 0;
    Vec3 d = point - x;
    double d2 = length_squared(d);
    double cos_l = std::max(0.0, -dot(normal, d) / std::sqrt(d2));
    return cos_l / (cone->solid_angle() * d2);
}

}  // namespace penumbra

namespace penumbra {

EmissionSample sample_emission(const Emitter& e, Vec2 u_point, Vec2 u_direction) {
    if (e.is_sphere()) return sample_emission(e.sphere(), u_point, u_direction);
    EmissionSample s;
    if (e.kind == EmitterKind::Disc) {
        double r = e.radius * std::sqrt(u_point.x), phi = 2 * kPi * u_point.y;
        s.point = e.center + (e.frame.s * std::cos(phi) + e.frame.t * std::sin(phi)) * r;
    } else {
        // A fan triangle by area, then a point uniform in it.
        const auto& v = e.vertices;
        double pick = u_point.x * e.area;
        size_t k = 1;
        double a = 0;
        for (; k + 1 < v.size(); ++k) {
            a = 0.5 * length(cross(v[k] - v[0], v[k + 1] - v[0]));
            if (pick < a || k + 2 == v.size()) break;
            pick -= a;
        }
        double x = std::clamp(pick / std::max(a, 1e-300), 0.0, 1.0), y = u_point.y;
        double sx = std::sqrt(x);
        s.point = v[0] * (1 - sx) + v[k] * (sx * (1 - y)) + v[k + 1] * (sx * y);
    }
    s.normal = e.frame.n;
    Vec2 u = u_direction;
    if (e.two_sided) {
        if (u.x < 0.5) {
            u.x *= 2;
        } else {
            u.x = 2 * u.x - 1;
            s.normal = -s.normal;
        }
    }
    s.direction = sample_cosine_hemisphere(s.normal, u);
    s.pdf_area = emission_pdf_area(e);
    s.pdf_direction = emission_pdf_direction(e, s.normal, s.direction);
    return s;
}

double emission_pdf_area(const Emitter& e) {
    return e.is_sphere() ? emission_pdf_area(e.sphere()) : 1 / e.area;
}

double emission_pdf_direction(const Emitter& e, Vec3 n, Vec3 w) {
    return emission_pdf_direction(n, w) / e.faces();
}

std::optional<ConnectionSample> sample_connection(const Emitter& e, Vec3 x, Vec2 u) {
    if (e.is_sphere()) return sample_connection(e.sphere(), x, u);
    auto ls = sample_light(e, x, u);
    if (!ls) return std::nullopt;
    ConnectionSample c;
    c.point = ls->point;
    c.direction = ls->direction;
    c.distance = ls->distance;
    c.normal = dot(ls->normal, ls->direction) < 0 ? ls->normal : -ls->normal;
    double cos_l = std::abs(dot(ls->normal, ls->direction));
    c.pdf_area = ls->pdf * cos_l / (ls->distance * ls->distance);
    return c;
}

double connection_pdf_area(const Emitter& e, Vec3 x, Vec3 point, Vec3 normal) {
    if (e.is_sphere()) return connection_pdf_area(e.sphere(), x, point, normal);
    Vec3 d = point - x;
    double d2 = length_squared(d);
    double cos_l = std::abs(dot(e.frame.n, d)) / std::sqrt(d2);
    return light_pdf(e, x, point) * cos_l / d2;
}

}  // namespace penumbra
