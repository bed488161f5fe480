// Luminaires' radiance, cone (solid-angle) sampling of spheres for next-event estimation, and
// the closed-form unoccluded irradiance the eye pass adds analytically (ALGORITHM.md 2), for
// spheres and for the planar emitters (quad, disc, polygon). Solid-angle sampling of planar
// emitters is optics/area_light.h's.
#pragma once

#include <optional>

#include "core/math.h"
#include "geometry/emitter.h"
#include "scene/scene.h"

namespace penumbra {

// Uniform radiance of a diffuse sphere emitting total power Phi: L = Phi / (4 pi^2 R^2).
inline Rgb luminaire_radiance(const SphereLuminaire& l) {
    return l.power / (4 * kPi * kPi * l.radius * l.radius);
}

// The cone a sphere subtends from a point outside it.
struct SphereCone {
    Vec3 axis;             // unit, from the point towards the centre
    double distance;       // to the centre
    double cos_max;        // cosine of the half-angle asin(R / distance)
    double one_minus_cos;  // 1 - cos_max, computed without cancellation
    double solid_angle() const { return 2 * kPi * one_minus_cos; }
};
// Nothing when the point is inside the sphere.
std::optional<SphereCone> sphere_cone(const SphereLuminaire& l, Vec3 x);

// A direction uniform in the cone, and the distance along it to the sphere's near surface.
struct ConeSample {
    Vec3 direction;
    double distance;
    double pdf;  // solid-angle density, 1 / cone solid angle
};
ConeSample sample_sphere_cone(const SphereLuminaire& l, const SphereCone& cone, Vec2 u);

// Exact configuration factor from a differential planar element at x with unit normal n to a
// sphere (centre c, radius R), including a sphere straddling the element's horizon (Howell's
// catalogue, "differential planar element to sphere, partly below the plane"). Zero when the
// sphere is wholly below the plane, cos(theta) / H^2 when wholly above, H = d / R.
double sphere_configuration_factor(Vec3 x, Vec3 n, Vec3 center, double radius);

// Unoccluded irradiance at (x, n) from a spherical luminaire: pi L F = Phi F / (4 pi R^2).
inline Rgb unoccluded_irradiance(const SphereLuminaire& l, Vec3 x, Vec3 n) {
    double f = sphere_configuration_factor(x, n, l.center, l.radius);
    return l.power * (f / (4 * kPi * l.radius * l.radius));
}

// Radiance of an emitting face: a sphere's, or power / (pi area faces) for a planar emitter.
Rgb luminaire_radiance(const Emitter& e);
// Radiance leaving the emitter at a point with outward normal `n` in direction `w` (unit): the
// face's radiance where it emits that way, black on a one-sided emitter's back.
inline Rgb emitted_radiance(const Emitter& e, Vec3 w) {
    return e.emits_toward(w) ? luminaire_radiance(e) : Rgb(0.0);
}

// Exact irradiance at (x, n) from a uniform Lambertian polygon of radiance 1 (Lambert's
// formula, pi times the configuration factor), clipped at the receiver's horizon; corners in
// order, either winding.
double polygon_irradiance(Vec3 x, Vec3 n, const std::vector<Vec3>& corners);
// The same for a disc (centre c, unit normal m, radius R): the closed form of its light vector
// where the disc lies wholly above the horizon, an area-matched 256-gon where it straddles it.
double disc_irradiance(Vec3 x, Vec3 n, Vec3 c, Vec3 m, double radius);

// Unoccluded irradiance at (x, n) from any emitter. A receiver behind a one-sided planar
// emitter's plane gets nothing.
Rgb unoccluded_irradiance(const Emitter& e, Vec3 x, Vec3 n);

}  // namespace penumbra
