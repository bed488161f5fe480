// Sampling a luminaire as seen from a receiver, for next-event estimation and bidirectional
// connections: uniform in solid angle where that is cheap and exact (the cone of a sphere,
// Urena et al.'s spherical rectangles for rectangular quads, Arvo's spherical triangles for
// other polygons), uniform in area for discs. Each comes with the density of any direction
// that reaches the emitter, which MIS needs when BSDF sampling finds the luminaire instead.
#pragma once

#include <optional>
#include <vector>

#include "core/math.h"
#include "geometry/emitter.h"

namespace penumbra {

struct LightSample {
    Vec3 point;       // on the emitter
    Vec3 normal;      // the emitter's outward (winding) normal there
    Vec3 direction;   // unit, from the receiver to the point
    double distance;  // from the receiver to the point
    double pdf;       // per unit solid angle at the receiver
};

// A point on the part of `e` that can send light to x: nothing if x is inside a sphere, behind
// a one-sided planar emitter, or in its plane.
std::optional<LightSample> sample_light(const Emitter& e, Vec3 x, Vec2 u);
// The solid-angle density with which sample_light(e, x, .) picks the direction towards
// `point` (on the emitter); 0 where it never does.
double light_pdf(const Emitter& e, Vec3 x, Vec3 point);

// Solid angle of a convex polygon seen from x (a fan of spherical triangles).
double polygon_solid_angle(Vec3 x, const std::vector<Vec3>& corners);

// The spherical triangle (a, b, c: unit vectors) and a direction in it, uniform in solid angle
// (Arvo 1995). Returns the triangle's solid angle too.
Vec3 sample_spherical_triangle(Vec3 a, Vec3 b, Vec3 c, Vec2 u, double* solid_angle = nullptr);

// A rectangle (corner `s`, orthogonal edges ex and ey) seen from o, sampled uniformly in solid
// angle (Urena, Fajardo and King 2013).
class SphericalRectangle {
  public:
    SphericalRectangle(Vec3 o, Vec3 s, Vec3 ex, Vec3 ey);
    double solid_angle() const { return solid_angle_; }
    Vec3 sample(Vec2 u) const;  // the point on the rectangle

  private:
    Vec3 o_, x_, y_, z_;
    double z0_, x0_, y0_, x1_, y1_;
    double b0_, b1_, k_, solid_angle_;
};

}  // namespace penumbra
