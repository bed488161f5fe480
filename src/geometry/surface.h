// Surfaces: the unit the rest of penumbra reasons about. One shape becomes one or more
// surfaces (a capped cylinder is a band and two discs); each surface has one material and,
// if diffuse, one illumination map. A Hit carries what the maps' area-preserving
// parameterisations (ALGORITHM.md section 5) need.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/math.h"

namespace penumbra {

enum class SurfaceKind {
    Sphere,        // center, radius; frame.n is the cube map's "up" (world z)
    Polygon,       // planar convex polygon (quad or triangle): `polygon`, frame.n = normal
    Disc,          // center, frame (n = normal), radius
    CylinderBand,  // center = base point, frame.n = axis, radius, height
    Mesh,          // triangles in `mesh_vertices` / `mesh_triangles`
};

struct Surface {
    SurfaceKind kind = SurfaceKind::Polygon;
    int shape = 0;     // index into Scene::shapes
    int material = 0;  // index into Scene::materials
    std::string name;  // "shapes[3]" or the user's name, plus ".band"/".cap0"/".cap1"

    Vec3 center;
    double radius = 0;
    double height = 0;
    // For Polygon: s, t span the plane, n = normalize(cross(c1 - c0, c2 - c0)) (winding
    // normal). For Disc: n the disc normal. For CylinderBand: n the unit axis, s the direction
    // of angle 0. For Sphere: the world axes.
    Frame frame;
    std::vector<Vec3> polygon;  // corners in order (Polygon only)

    std::vector<Vec3> mesh_vertices;
    std::vector<std::array<int, 3>> mesh_triangles;

    double area = 0;
    // Closed surfaces (sphere, capped cylinder parts, meshes) bound a solid; the geometric
    // normal points outward. Open surfaces (polygons, discs, bands) are two-sided.
    bool closed = false;
};

// What a ray hit. `ng` is the geometric normal as the surface defines it (outward for closed
// surfaces, the winding/disc normal for planar ones, outward radial for bands); callers flip
// it to the side they need. `ns` is the shading normal (same as ng for these analytic shapes
// and flat meshes).
// The surface's own parameters of a hit are surface_uv(surface, p, prim), below; no pass needs
// them, so a hit does not carry them (computing them took an atan2 per sphere hit).
struct Hit {
    double t = INFINITY;
    Vec3 p;
    Vec3 ng;
    Vec3 ns;
    int surface = -1;    // index into TraceableScene::surfaces(), or -1
    int luminaire = -1;  // set instead of `surface` when the ray hit a luminaire's sphere
    int prim = 0;        // triangle index for meshes (and for a polygon's fan triangles), else 0
    bool hit_surface() const { return surface >= 0; }
    bool hit_luminaire() const { return luminaire >= 0; }
    bool hit_anything() const { return surface >= 0 || luminaire >= 0; }
};

// The surface's own parameter pair at a point on it (for meshes `prim` selects the triangle):
//   Sphere:        (phi in [0, 2pi), z = cos theta in [-1, 1]) about the world z axis
//   Polygon, Disc: planar coordinates (dot(p - o, frame.s), dot(p - o, frame.t)),
//                  o = polygon[0] for polygons, the centre for discs
//   CylinderBand:  (phi in [0, 2pi) from frame.s towards frame.t, height along the axis)
//   Mesh:          barycentric (b1, b2) within triangle `prim`
Vec2 surface_uv(const Surface& s, Vec3 p, int prim);

}  // namespace penumbra
