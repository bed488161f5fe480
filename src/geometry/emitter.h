// A luminaire as the passes see it: one type for spheres and for the planar luminaires (quad,
// disc, polygon), with the geometry every pass needs precomputed. The scene's plain data
// (scene/scene.h) is turned into this once, by TraceableScene. What light does at an emitter
// (radiance, irradiance, sampling) is optics/luminaire.h's and optics/area_light.h's.
#pragma once

#include <optional>
#include <vector>

#include "core/math.h"
#include "scene/scene.h"

namespace penumbra {

enum class EmitterKind { Sphere, Polygon, Disc };

struct Emitter {
    EmitterKind kind = EmitterKind::Sphere;
    // Sphere and disc: the centre. Polygon: the area centroid.
    Vec3 center;
    // Sphere and disc: the radius. Polygon: the distance from the centroid to the farthest
    // vertex, so a ball of this radius about `center` bounds every emitter.
    double radius = 0;
    Rgb power{0.0};
    // Planar emitters: frame.n is the emitting face's normal (for a two-sided emitter, the
    // winding normal); frame.s and frame.t span the plane.
    Frame frame;
    std::vector<Vec3> vertices;  // polygon corners, counter-clockwise about frame.n
    bool two_sided = false;
    double area = 0;         // of one face (the sphere's whole surface)
    bool rectangle = false;  // a quad whose corners are right angles
    // Held inside a closed mirror or glass shape with no other surface inside it
    // (render/enclosure.h, sealed_luminaires): its light reaches every diffuse surface only
    // through that shape, so it has no direct light anywhere (no shadow lines, no analytic
    // term) and all it gives is caustics and what they reflect.
    bool sealed = false;

    bool is_sphere() const { return kind == EmitterKind::Sphere; }
    bool planar() const { return kind != EmitterKind::Sphere; }
    SphereLuminaire sphere() const { return {center, radius, power}; }
    // Faces that emit: 1 or 2 (a sphere counts as one closed face).
    int faces() const { return two_sided ? 2 : 1; }
    // Does light leave the emitter at point p (on it) in direction w? Spheres emit everywhere
    // outward; planar emitters from their emitting face or faces.
    bool emits_toward(Vec3 w) const {
        return kind == EmitterKind::Sphere || two_sided || dot(w, frame.n) > 0;
    }
};

Emitter make_emitter(const Luminaire& l);

// Nearest ray parameter in (tmin, tmax) where the ray meets the emitter (either face of a
// planar one), or nothing. The ray direction must be unit length.
std::optional<double> intersect_emitter(const Emitter& e, const Ray& ray, double tmin, double tmax);
// The outward normal at a point on the emitter (the winding normal for planar emitters).
Vec3 emitter_normal(const Emitter& e, Vec3 p);

// A planar emitter as a convex polygon: its own corners, or for a disc a regular polygon of
// `disc_sides` corners whose area equals the disc's (the irradiance of the two differs by
// under 1e-5 of the disc's for 256 sides; optics_test measures it).
std::vector<Vec3> emitter_polygon(const Emitter& e, int disc_sides = 256);

}  // namespace penumbra
