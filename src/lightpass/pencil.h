// Pencils (ALGORITHM.md 3.3 and 3.6): an axial ray from the luminaire's centre and the two
// direction differentials that stand for its paraxial rays (the cell's extent in u and in v),
// the footprint they cut on a receiver's tangent plane, and the superquadric of confusion:
// the cone of half-angle asin(R / |c - p|) a spherical luminaire subtends from an occluder
// point p, which widens the shadow behind p.
#pragma once

#include <array>

#include "core/math.h"

namespace penumbra {

// Direction on the sphere for (u, v) in [0,1)^2: theta = acos(1 - 2u), phi = 2 pi v.
inline Vec3 sphere_direction(double u, double v) {
    double z = 1 - 2 * u;
    double r = std::sqrt(std::max(0.0, 1 - z * z));
    double phi = 2 * kPi * v;
    return {r * std::cos(phi), r * std::sin(phi), z};
}

// An axial direction and its paraxial offsets: d(u + du, v) - d(u, v) and
// d(u, v + dv) - d(u, v) to first order.
struct Pencil {
    Vec3 axis;
    Vec3 du, dv;
};

inline Pencil make_pencil(double u, double v, double cell_u, double cell_v) {
    double z = 1 - 2 * u;
    // Clamped away from the poles, where the u-differential (equal-area cells become wedges)
    // grows without bound.
    double r = std::max(std::sqrt(std::max(0.0, 1 - z * z)), 1e-6);
    double phi = 2 * kPi * v;
    double c = std::cos(phi), s = std::sin(phi);
    Pencil p;
    p.axis = {r * c, r * s, z};
    // d/du of (r cos phi, r sin phi, z) with dz/du = -2 and dr/du = 2 z / r.
    p.du = Vec3(2 * z / r * c, 2 * z / r * s, -2) * cell_u;
    p.dv = Vec3(-r * s, r * c, 0) * (2 * kPi * cell_v);
    return p;
}

// The same pencil with the grid's pole turned to `frame.n` (light_pass.cpp, grid_frame).
inline Pencil make_pencil(const Frame& frame, double u, double v, double cell_u, double cell_v) {
    Pencil p = make_pencil(u, v, cell_u, cell_v);
    return {frame.to_world(p.axis), frame.to_world(p.du), frame.to_world(p.dv)};
}

// Where a paraxial direction offset `e` lands relative to the axial hit, on the plane with
// normal n through the point at distance t along `axis`: t (e - axis (e.n) / (axis.n)).
inline Vec3 footprint_on_plane(Vec3 axis, Vec3 e, double t, Vec3 n) {
    double an = dot(axis, n);
    if (std::abs(an) < 1e-12) an = std::copysign(1e-12, an == 0 ? 1.0 : an);
    return (e - axis * (dot(e, n) / an)) * t;
}

// The confusion disc (ALGORITHM.md 3.6): a cone of half-angle beta from an apex at distance
// `tau` before the receiver along `axis` cuts the receiver's tangent plane in an ellipse of
// semi-axes rho = tau tan(beta) across the plane of incidence and rho / cos(incidence) along
// it, to first order. Returned as the two vectors that map the unit disc onto it, and the
// two terms that make it exact (Splat::perspective, maps/splat.h): the disc seen from the apex
// is a cone's section, not an ellipse about the axis's hit, and its weight falls off towards
// the rim.
struct FootprintPair {
    Vec3 a, b;
    // A confusion disc's exact shape: how fast the apex distance grows along b (in units of
    // tau per unit of b), and tan(beta). Zero for footprints and first-order discs.
    double perspective = 0, tan_beta = 0;
    // A piece of the disc (Splat::window_x): the unit vector, in the coordinates of a and b,
    // along which the piece's window opens. Zero: the whole disc.
    double window_x = 0, window_y = 0;
    // A caustic cone's mirror cosine (Splat::tilt_x), in the coordinates of a and b. Zero: none.
    double tilt_x = 0, tilt_y = 0;
    double area() const { return length(cross(a, b)); }
};

// The unit vectors across `axis` whose images on the plane with normal n a confusion disc's a
// and b are: the first along the plane (axis x n), the second across it.
inline std::array<Vec3, 2> confusion_frame(Vec3 axis, Vec3 n) {
    Vec3 w1 = cross(axis, n);
    if (length_squared(w1) < 1e-20) w1 = Frame(axis).s;
    w1 = normalize(w1);
    return {w1, cross(w1, axis)};
}

inline FootprintPair confusion_disc(Vec3 axis, Vec3 n, double tau, double sin_beta) {
    double tan_beta = sin_beta / std::sqrt(std::max(1e-300, 1 - sin_beta * sin_beta));
    double rho = tau * tan_beta;
    auto [w1, w2] = confusion_frame(axis, n);
    Vec3 b = footprint_on_plane(axis, w2 * rho, 1.0, n);
    // A point y_b b along b lies (axis . b) y_b further from the apex along the axis.
    double g = tau > 0 ? dot(axis, b) / tau : 0.0;
    return {w1 * rho, b, g, tan_beta};
}

// The same disc as the Gaussian of its variance (a uniform disc of radius rho has
// sigma = rho / 2 per axis): the paper's kernel, and `--confusion-kernel gaussian`.
inline FootprintPair confusion_footprint(Vec3 axis, Vec3 n, double tau, double sin_beta) {
    FootprintPair d = confusion_disc(axis, n, tau, sin_beta);
    return {d.a * 0.5, d.b * 0.5};
}

}  // namespace penumbra

namespace penumbra {

// The smaller and the larger principal standard deviations of a footprint (the kernel's
// minor and major axes): the eigenvalues of a a^T + b b^T, those of the Gram matrix of a, b.
inline double minor_sigma(const FootprintPair& fp) {
    double aa = dot(fp.a, fp.a), bb = dot(fp.b, fp.b), ab = dot(fp.a, fp.b);
    double mean = 0.5 * (aa + bb), r = std::sqrt(0.25 * (aa - bb) * (aa - bb) + ab * ab);
    return std::sqrt(std::max(0.0, mean - r));
}
inline double major_sigma(const FootprintPair& fp) {
    double aa = dot(fp.a, fp.a), bb = dot(fp.b, fp.b), ab = dot(fp.a, fp.b);
    return std::sqrt(0.5 * (aa + bb) + std::sqrt(0.25 * (aa - bb) * (aa - bb) + ab * ab));
}

// Two orthogonal vectors along the principal axes of the symmetric 2 x 2 matrix (xx, xy, yy)
// given in the frame's s and t, of lengths the square roots of its eigenvalues (the second
// along n x the first).
inline FootprintPair principal_vectors(double xx, double xy, double yy, const Frame& f) {
    double mean = 0.5 * (xx + yy), diff = 0.5 * (xx - yy);
    double r = std::sqrt(diff * diff + xy * xy);
    double l1 = std::max(0.0, mean + r), l2 = std::max(0.0, mean - r);
    double angle = 0.5 * std::atan2(2 * xy, xx - yy);
    Vec3 e1 = f.s * std::cos(angle) + f.t * std::sin(angle);
    Vec3 e2 = cross(f.n, e1);
    return {e1 * std::sqrt(l1), e2 * std::sqrt(l2)};
}

// The footprint whose covariance is the sum of two footprints' covariances (the convolution
// of the two Gaussians), as two orthogonal vectors along its principal axes on the plane
// with normal n.
inline FootprintPair combine_footprints(const FootprintPair& x, const FootprintPair& y, Vec3 n) {
    Frame f(normalize(n));
    double sxx = 0, sxy = 0, syy = 0;
    for (Vec3 v : {x.a, x.b, y.a, y.b}) {
        double a = dot(v, f.s), b = dot(v, f.t);
        sxx += a * a;
        sxy += a * b;
        syy += b * b;
    }
    return principal_vectors(sxx, sxy, syy, f);
}

}  // namespace penumbra
