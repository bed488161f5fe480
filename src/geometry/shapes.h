// From the scene's shapes to surfaces, and the double-precision analytic intersections of the
// curved and planar primitives (the Embree wrapper calls these from its user geometries and
// refines its float triangle hits with them).
#pragma once

#include <optional>
#include <vector>

#include "geometry/surface.h"
#include "scene/scene.h"

namespace penumbra {

// One shape gives one surface, except a capped cylinder (band, cap at base, cap at top).
std::vector<Surface> build_surfaces(const Scene& scene);

// Nearest ray parameter in (tmin, tmax) where the ray meets the analytic surface (sphere,
// disc, cylinder band), or nothing. The ray direction must be unit length.
std::optional<double> intersect_analytic(const Surface& s, const Ray& ray, double tmin,
                                         double tmax);

// Sphere hit parameters for a luminaire or sphere shape: nearest root in (tmin, tmax).
std::optional<double> intersect_sphere(Vec3 center, double radius, const Ray& ray, double tmin,
                                       double tmax);

// Fills p and the normals of a hit at parameter t on surface `s` (primitive `prim`).
void complete_hit(const Surface& s, const Ray& ray, double t, int prim, Hit& hit);

// Geometric normal of surface `s` at point p (primitive `prim` for meshes and polygons).
Vec3 surface_normal(const Surface& s, Vec3 p, int prim);

// Fan triangulation of a convex polygon: triangle k is (0, k+1, k+2).
inline int polygon_triangle_count(const Surface& s) { return int(s.polygon.size()) - 2; }

}  // namespace penumbra
