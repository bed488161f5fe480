#include "optics/luminaire.h"

namespace penumbra {

std::optional<SphereCone> sphere_cone(const SphereLuminaire& l, Vec3 x) {
    Vec3 to = l.center - x;
    double d2 = length_squared(to);
    double r2 = l.radius * l.radius;
    if (d2 <= r2) return std::nullopt;
    SphereCone c;
    c.distance = std::sqrt(d2);
    c.axis = to / c.distance;
    double sin2 = r2 / d2;
    c.cos_max = std::sqrt(1 - sin2);
    c.one_minus_cos = sin2 / (1 + c.cos_max);
    return c;
}

ConeSample sample_sphere_cone(const SphereLuminaire& l, const SphereCone& cone, Vec2 u) {
    double one_minus_cos_t = u.x * cone.one_minus_cos;
    double cos_t = 1 - one_minus_cos_t;
    double sin_t = std::sqrt(std::max(0.0, one_minus_cos_t * (2 - one_minus_cos_t)));
    double phi = 2 * kPi * u.y;
    Vec3 dir = Frame(cone.axis).to_world({sin_t * std::cos(phi), sin_t * std::sin(phi), cos_t});
    // Near root of the ray with the sphere; clamped for directions grazing the silhouette.
    double b = cone.distance * cos_t;
    double perp2 = cone.distance * cone.distance * sin_t * sin_t;
    double q = std::sqrt(std::max(0.0, l.radius * l.radius - perp2));
    return {dir, b - q, 1 / cone.solid_angle()};
}

double sphere_configuration_factor(Vec3 x, Vec3 n, Vec3 center, double radius) {
    Vec3 to = center - x;
    double d = length(to);
    if (d <= radius) return 0;  // inside the luminaire: not a receiver configuration
    double H = d / radius;
    double cos_t = std::clamp(dot(to, n) / d, -1.0, 1.0);
    double height = H * cos_t;  // signed height of the centre above the plane, in radii
    if (height >= 1) return cos_t / (H * H);
    if (height <= -1) return 0;
    double sin_t = std::sqrt(std::max(0.0, 1 - cos_t * cos_t));
    double s = std::sqrt(H * H - 1);
    // In the straddling range sin_t > 0 is guaranteed since |H cos_t| < 1 < H.
    double cot_t = cos_t / sin_t;
    double f = 0.5 - std::asin(std::clamp(s / (H * sin_t), -1.0, 1.0)) / kPi +
               (cos_t * std::acos(std::clamp(-s * cot_t, -1.0, 1.0)) -
                s * std::sqrt(std::max(0.0, 1 - height * height))) /
                   (kPi * H * H);
    return std::max(0.0, f);
}

}  // namespace penumbra
