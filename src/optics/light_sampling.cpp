#include "optics/light_sampling.h"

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
