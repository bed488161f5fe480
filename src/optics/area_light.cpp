#include "optics/area_light.h"

#include <algorithm>

#include "optics/luminaire.h"

namespace penumbra {

namespace {

// Solid angle of the spherical triangle of unit vectors a, b, c (Van Oosterom and Strackee).
double triangle_solid_angle(Vec3 a, Vec3 b, Vec3 c) {
    double det = std::abs(dot(a, cross(b, c)));
    double denom = 1 + dot(a, b) + dot(b, c) + dot(c, a);
    return 2 * std::atan2(det, denom);
}

// The unit component of v across the unit vector a.
Vec3 across(Vec3 v, Vec3 a) {
    Vec3 w = v - a * dot(v, a);
    double l = length(w);
    return l > 0 ? w / l : Frame(a).s;
}

}  // namespace

double polygon_solid_angle(Vec3 x, const std::vector<Vec3>& corners) {
    if (corners.size() < 3) return 0;
    Vec3 a = normalize(corners[0] - x);
    double sum = 0;
    for (size_t k = 1; k + 1 < corners.size(); ++k)
        sum += triangle_solid_angle(a, normalize(corners[k] - x), normalize(corners[k + 1] - x));
    return sum;
}

Vec3 sample_spherical_triangle(Vec3 a, Vec3 b, Vec3 c, Vec2 u, double* solid_angle) {
    // The triangle's angle at a, between the great circles ab and ac.
    Vec3 nab = cross(a, b), nac = cross(a, c);
    double lab = length(nab), lac = length(nac);
    double area = triangle_solid_angle(a, b, c);
    if (solid_angle) *solid_angle = area;
    if (!(lab > 0 && lac > 0 && area > 0)) return a;
    double cos_alpha = std::clamp(dot(nab, nac) / (lab * lac), -1.0, 1.0);
    double alpha = std::acos(cos_alpha), sin_alpha = std::sin(alpha);
    // Choose the sub-triangle a b c' of area u.x times the whole: its third vertex c' lies on
    // the arc from a to c.
    double part = u.x * area;
    double s = std::sin(part - alpha), t = std::cos(part - alpha);
    double uu = t - cos_alpha;
    double vv = s + sin_alpha * dot(a, b);
    double denom = (vv * s + uu * t) * sin_alpha;
    double q = denom != 0 ? ((vv * t - uu * s) * cos_alpha - vv) / denom : 1.0;
    q = std::clamp(q, -1.0, 1.0);
    Vec3 c2 = a * q + across(c, a) * std::sqrt(std::max(0.0, 1 - q * q));
    // Then a point on the arc from b to c', uniform in the cosine about b.
    double z = 1 - u.y * (1 - dot(c2, b));
    z = std::clamp(z, -1.0, 1.0);
    return normalize(b * z + across(c2, b) * std::sqrt(std::max(0.0, 1 - z * z)));
}

SphericalRectangle::SphericalRectangle(Vec3 o, Vec3 s, Vec3 ex, Vec3 ey) : o_(o) {
    double lx = length(ex), ly = length(ey);
    x_ = ex / lx;
    y_ = ey / ly;
    z_ = cross(x_, y_);
    Vec3 d = s - o;
    z0_ = dot(d, z_);
    if (z0_ > 0) {  // the local frame looks at the rectangle from its negative side
        z_ = -z_;
        z0_ = -z0_;
    }
    x0_ = dot(d, x_);
    y0_ = dot(d, y_);
    x1_ = x0_ + lx;
    y1_ = y0_ + ly;
    // The corners in the local frame, and the inner normals of the four great-circle sides.
    Vec3 v00(x0_, y0_, z0_), v01(x0_, y1_, z0_), v10(x1_, y0_, z0_), v11(x1_, y1_, z0_);
    Vec3 n0 = normalize(cross(v00, v10)), n1 = normalize(cross(v10, v11));
    Vec3 n2 = normalize(cross(v11, v01)), n3 = normalize(cross(v01, v00));
    double g0 = std::acos(std::clamp(-dot(n0, n1), -1.0, 1.0));
    double g1 = std::acos(std::clamp(-dot(n1, n2), -1.0, 1.0));
    double g2 = std::acos(std::clamp(-dot(n2, n3), -1.0, 1.0));
    double g3 = std::acos(std::clamp(-dot(n3, n0), -1.0, 1.0));
    b0_ = n0.z;
    b1_ = n2.z;
    k_ = 2 * kPi - g2 - g3;
    solid_angle_ = std::max(0.0, g0 + g1 - k_);
}

Vec3 SphericalRectangle::sample(Vec2 u) const {
    // The x of the point: the sub-rectangle left of x has solid angle u.x times the whole.
    double au = u.x * solid_angle_ + k_;
    double fu = (std::cos(au) * b0_ - b1_) / std::sin(au);
    double cu = std::clamp((fu > 0 ? 1.0 : -1.0) / std::sqrt(fu * fu + b0_ * b0_), -1.0, 1.0);
    double xu = -(cu * z0_) / std::sqrt(std::max(1e-300, 1 - cu * cu));
    xu = std::clamp(xu, x0_, x1_);
    // Then y, uniform in the sine of the elevation along that column.
    double dd = std::sqrt(xu * xu + z0_ * z0_);
    double h0 = y0_ / std::sqrt(dd * dd + y0_ * y0_), h1 = y1_ / std::sqrt(dd * dd + y1_ * y1_);
    double hv = h0 + u.y * (h1 - h0), hv2 = hv * hv;
    double yv = hv2 < 1 - 1e-12 ? hv * dd / std::sqrt(1 - hv2) : y1_;
    yv = std::clamp(yv, y0_, y1_);
    return o_ + x_ * xu + y_ * yv + z_ * z0_;
}

namespace {

// Can x receive light from a planar emitter (on an emitting side, not in its plane)?
bool receives(const Emitter& e, Vec3 x) {
    double h = dot(x - e.center, e.frame.n);
    return e.two_sided ? h != 0 : h > 0;
}

// The density, per unit solid angle at x, of a point chosen uniformly on a disc's area.
double disc_pdf(const Emitter& e, Vec3 x, Vec3 point) {
    Vec3 d = point - x;
    double d2 = length_squared(d);
    double cos_l = std::abs(dot(e.frame.n, d)) / std::sqrt(d2);
    return cos_l > 0 ? d2 / (e.area * cos_l) : 0;
}

}  // namespace

std::optional<LightSample> sample_light(const Emitter& e, Vec3 x, Vec2 u) {
    LightSample ls;
    if (e.is_sphere()) {
        SphereLuminaire l = e.sphere();
        auto cone = sphere_cone(l, x);
        if (!cone) return std::nullopt;
        ConeSample cs = sample_sphere_cone(l, *cone, u);
        ls.direction = cs.direction;
        ls.distance = cs.distance;
        ls.point = x + cs.direction * cs.distance;
        ls.normal = normalize(ls.point - e.center);
        ls.pdf = cs.pdf;
        return ls;
    }
    if (!receives(e, x)) return std::nullopt;
    if (e.kind == EmitterKind::Disc) {
        // Concentric-free polar mapping: r = R sqrt(u), uniform in area.
        double r = e.radius * std::sqrt(u.x), phi = 2 * kPi * u.y;
        ls.point = e.center + (e.frame.s * std::cos(phi) + e.frame.t * std::sin(phi)) * r;
        ls.pdf = disc_pdf(e, x, ls.point);
    } else if (e.rectangle) {
        const auto& v = e.vertices;
        SphericalRectangle rect(x, v[0], v[1] - v[0], v[3] - v[0]);
        if (!(rect.solid_angle() > 0)) return std::nullopt;
        ls.point = rect.sample(u);
        ls.pdf = 1 / rect.solid_angle();
    } else {
        // A fan of spherical triangles: one chosen by solid angle, then a direction in it
        // (the fan's solid angles summed once, then walked again: no allocation per sample).
        const auto& v = e.vertices;
        Vec3 a = normalize(v[0] - x);
        auto omega = [&](size_t k) {
            return triangle_solid_angle(a, normalize(v[k + 1] - x), normalize(v[k + 2] - x));
        };
        double total = polygon_solid_angle(x, v);
        if (!(total > 0)) return std::nullopt;
        double pick = u.x * total;
        size_t k = 0;
        double wk = omega(0);
        while (k + 3 < v.size() && pick >= wk) {
            pick -= wk;
            wk = omega(++k);
        }
        Vec2 uu(std::clamp(pick / std::max(wk, 1e-300), 0.0, 1.0 - 1e-16), u.y);
        Vec3 w = sample_spherical_triangle(a, normalize(v[k + 1] - x), normalize(v[k + 2] - x), uu);
        double dn = dot(w, e.frame.n);
        if (dn == 0) return std::nullopt;
        ls.point = x + w * (dot(e.center - x, e.frame.n) / dn);
        ls.pdf = 1 / total;
    }
    Vec3 d = ls.point - x;
    ls.distance = length(d);
    if (!(ls.distance > 0) || !(ls.pdf > 0)) return std::nullopt;
    ls.direction = d / ls.distance;
    ls.normal = e.frame.n;
    return ls;
}

double light_pdf(const Emitter& e, Vec3 x, Vec3 point) {
    if (e.is_sphere()) {
        auto cone = sphere_cone(e.sphere(), x);
        return cone ? 1 / cone->solid_angle() : 0;
    }
    if (!receives(e, x)) return 0;
    if (e.kind == EmitterKind::Disc) return disc_pdf(e, x, point);
    if (e.rectangle) {
        const auto& v = e.vertices;
        double omega = SphericalRectangle(x, v[0], v[1] - v[0], v[3] - v[0]).solid_angle();
        return omega > 0 ? 1 / omega : 0;
    }
    double omega = polygon_solid_angle(x, e.vertices);
    return omega > 0 ? 1 / omega : 0;
}

}  // namespace penumbra
