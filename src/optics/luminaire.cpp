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

namespace penumbra {

Rgb luminaire_radiance(const Emitter& e) {
    if (e.is_sphere()) return luminaire_radiance(e.sphere());
    return e.power / (kPi * e.area * e.faces());
}

double polygon_irradiance(Vec3 x, Vec3 n, const std::vector<Vec3>& corners) {
    // Clip to the half-space above the receiver's plane (Sutherland-Hodgman, one plane).
    // Called per eye sample and luminaire: the clipped corners reuse one buffer per thread.
    thread_local std::vector<Vec3> v;
    v.clear();
    const size_t k = corners.size();
    for (size_t i = 0; i < k; ++i) {
        Vec3 a = corners[i] - x, b = corners[(i + 1) % k] - x;
        double ha = dot(a, n), hb = dot(b, n);
        if (ha >= 0) v.push_back(a);
        if ((ha >= 0) != (hb >= 0)) v.push_back(a + (b - a) * (ha / (ha - hb)));
    }
    if (v.size() < 3) return 0;
    // E = (1/2) sum over edges of the angle the edge subtends times n . (unit normal of the
    // plane through x and the edge).
    double sum = 0;
    for (size_t i = 0; i < v.size(); ++i) {
        Vec3 a = v[i], b = v[(i + 1) % v.size()];
        Vec3 c = cross(a, b);
        double lc = length(c);
        if (!(lc > 0)) continue;
        double angle = std::atan2(lc, dot(a, b));
        sum += angle * dot(c, n) / lc;
    }
    return 0.5 * std::abs(sum);
}

double disc_irradiance(Vec3 x, Vec3 n, Vec3 c, Vec3 m, double radius) {
    Vec3 to = c - x;
    double height = dot(to, n);  // of the disc's centre above the receiver's plane
    double sin_tilt = std::sqrt(std::max(0.0, 1 - dot(n, m) * dot(n, m)));
    double reach = radius * sin_tilt;  // how far the disc extends above and below its centre
    if (height <= -reach) return 0;
    if (height < reach) {
        Emitter e;
        e.kind = EmitterKind::Disc;
        e.center = c;
        e.radius = radius;
        e.frame = Frame(m);
        return polygon_irradiance(x, n, emitter_polygon(e));
    }
    // The light vector J = integral of w over the disc's solid angle, E = n . J. With h the
    // point's distance from the disc's plane and a from its axis:
    //   along the axis, towards the disc: pi F_par, F_par = (1 - (h^2 + a^2 - R^2) / D) / 2;
    //   across it, towards the axis: pi F_perp, F_perp = h / (2 a) ((h^2 + a^2 + R^2) / D - 1);
    // with D = sqrt((h^2 + a^2 + R^2)^2 - 4 a^2 R^2) (the configuration factors of elements
    // parallel and perpendicular to a disc).
    double hs = dot(to, m);
    Vec3 axis = m * (hs > 0 ? 1.0 : -1.0);  // from the point's side towards the plane
    double h = std::abs(hs);
    Vec3 radial = to - m * hs;  // across the axis, from the point towards it
    double a = length(radial);
    double r2 = radius * radius, s = h * h + a * a + r2;
    double d = std::sqrt(std::max(0.0, s * s - 4 * a * a * r2));
    if (!(d > 0)) return 0;
    double f_par = 0.5 * (1 - (h * h + a * a - r2) / d);
    double j = kPi * f_par * dot(axis, n);
    if (a > 1e-12 * (h + radius)) {
        // (s / d - 1) without cancellation: (s^2 - d^2) / (d (s + d)) = 4 a^2 R^2 / (d (s + d)).
        double f_perp = h / (2 * a) * (4 * a * a * r2 / (d * (s + d)));
        j += kPi * f_perp * dot(radial / a, n);
    }
    return std::max(0.0, j);
}

Rgb unoccluded_irradiance(const Emitter& e, Vec3 x, Vec3 n) {
    if (e.is_sphere()) return unoccluded_irradiance(e.sphere(), x, n);
    if (!e.two_sided && dot(x - e.center, e.frame.n) <= 0) return Rgb(0.0);
    double f = e.kind == EmitterKind::Disc ? disc_irradiance(x, n, e.center, e.frame.n, e.radius)
                                           : polygon_irradiance(x, n, e.vertices);
    return luminaire_radiance(e) * f;
}

}  // namespace penumbra
