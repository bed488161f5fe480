// What the bidirectional path tracer asks of a luminaire: emission sampling (a point on it and
// a direction out of it, for light subpaths) and connection sampling (a point on it seen from
// a receiver, for the s = 1 strategies), each with the densities MIS needs to weigh a path
// that another strategy produced. The sphere's functions, and the same for any emitter (planar
// ones emit from their emitting face or faces, cosine-weighted; a two-sided one picks each
// face with probability 1/2).
#pragma once

#include <optional>

#include "core/math.h"
#include "geometry/emitter.h"
#include "scene/scene.h"

namespace penumbra {

// A point on the luminaire and a direction leaving it.
struct EmissionSample {
    Vec3 point;
    Vec3 normal;           // outward
    Vec3 direction;        // into the scene, dot(direction, normal) > 0
    double pdf_area;       // of the point, per unit area of the luminaire
    double pdf_direction;  // of the direction, per unit solid angle
};

// Uniform over the sphere's surface, cosine-weighted about the outward normal (the exact
// distribution of a diffuse emitter's photons).
EmissionSample sample_emission(const SphereLuminaire& l, Vec2 u_point, Vec2 u_direction);
inline double emission_pdf_area(const SphereLuminaire& l) {
    return 1 / (4 * kPi * l.radius * l.radius);
}
// Density of direction w leaving the point with outward normal n.
inline double emission_pdf_direction(Vec3 n, Vec3 w) { return std::max(0.0, dot(n, w)) * kInvPi; }

// A point on the luminaire's visible side seen from a receiver at x.
struct ConnectionSample {
    Vec3 point;
    Vec3 normal;      // outward
    Vec3 direction;   // unit, from x to the point
    double distance;  // from x to the point
    double pdf_area;  // of the point, per unit area of the luminaire (includes cos / d^2)
};
// The cone the sphere subtends from x, sampled uniformly (as the path tracer's next-event
// estimation does); nothing if x is inside the sphere.
std::optional<ConnectionSample> sample_connection(const SphereLuminaire& l, Vec3 x, Vec2 u);
// The area density with which sample_connection(l, x, .) picks `point` (normal `normal`).
double connection_pdf_area(const SphereLuminaire& l, Vec3 x, Vec3 point, Vec3 normal);

EmissionSample sample_emission(const Emitter& e, Vec2 u_point, Vec2 u_direction);
double emission_pdf_area(const Emitter& e);
// Density of direction w leaving emitter e at a point whose emitting face has normal n.
double emission_pdf_direction(const Emitter& e, Vec3 n, Vec3 w);
// For planar emitters the sample's normal is the face that x sees.
std::optional<ConnectionSample> sample_connection(const Emitter& e, Vec3 x, Vec2 u);
double connection_pdf_area(const Emitter& e, Vec3 x, Vec3 point, Vec3 normal);

}  // namespace penumbra
