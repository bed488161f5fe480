// The editable scene: plain data exactly as the scene file describes it, already validated by
// the parser at the I/O edge (io/scene_parser). The core never sees JSON. Turning this into
// something rays can be traced against is geometry/traceable_scene's job.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "core/math.h"
#include "scene/options.h"

namespace penumbra {

using Rgb = Vec3;

// A pinhole: image right is forward x up, image up is `up`, row 0 at the top.
struct Camera {
    Vec3 position{0, 1, 5};
    Vec3 look_at{0, 1, 0};
    Vec3 up{0, 1, 0};
    double fov_degrees = 40;  // vertical
    int width = 512;
    int height = 512;
};

enum class MaterialType { Diffuse, Mirror, Dielectric };

struct Material {
    std::string name;
    MaterialType type = MaterialType::Diffuse;
    Rgb reflectance{0.8};  // diffuse albedo, or mirror reflectance
    double ior = 1.5;      // dielectric only
    Rgb tint{1.0};         // dielectric only: multiplies transmitted light at each crossing
};

// A uniformly emitting diffuse sphere; `power` is the total emitted flux (RGB watts), so its
// radiance is power / (4 pi^2 R^2).
struct SphereLuminaire {
    Vec3 center;
    double radius = 0.1;
    Rgb power{100.0};
};
// Planar Lambertian luminaires. Each emits from one face, the one its winding normal points
// to, with radiance power / (pi area); `two_sided` emits from both faces, power split between
// them. The other face of a one-sided luminaire is black.
// A convex planar quad, corners in order; it emits toward (c1 - c0) x (c3 - c0).
struct QuadLuminaire {
    std::array<Vec3, 4> corners;
    Rgb power{100.0};
    bool two_sided = false;
};
// A disc emitting toward `normal` (unit).
struct DiscLuminaire {
    Vec3 center;
    Vec3 normal{0, -1, 0};
    double radius = 0.5;
    Rgb power{100.0};
    bool two_sided = false;
};
// A convex planar polygon, vertices in order; it emits toward (v1 - v0) x (v2 - v0).
struct PolygonLuminaire {
    std::vector<Vec3> vertices;
    Rgb power{100.0};
    bool two_sided = false;
};
using Luminaire = std::variant<SphereLuminaire, QuadLuminaire, DiscLuminaire, PolygonLuminaire>;

struct SphereShape {
    Vec3 center;
    double radius = 1;
};
// Four coplanar points in order (convex).
struct QuadShape {
    std::array<Vec3, 4> corners;
};
struct TriangleShape {
    std::array<Vec3, 3> vertices;
};
struct DiscShape {
    Vec3 center;
    Vec3 normal{0, 1, 0};  // unit
    double radius = 1;
};
// Without caps it is an open band (both sides are surfaces).
struct CylinderShape {
    Vec3 base;
    Vec3 top{0, 1, 0};
    double radius = 1;
    bool caps = false;
};
// World-space triangles (any file transform already applied by the parser).
struct MeshShape {
    std::vector<Vec3> vertices;
    std::vector<std::array<int, 3>> triangles;
    std::string source;  // file name or "inline", for messages and map names
    // A mesh file not read yet: what it holds, counted from its header or its lines, so the
    // limits can refuse it before it is read (load_scene's before_mesh_files). 0 once read.
    uint64_t counted_vertices = 0, counted_triangles = 0;
    double load_seconds = 0;  // reading and checking its file (0 for inline meshes)
};

using ShapeGeometry =
    std::variant<SphereShape, QuadShape, TriangleShape, DiscShape, CylinderShape, MeshShape>;

struct Shape {
    ShapeGeometry geometry;
    int material = 0;  // index into Scene::materials
    std::string name;  // optional user label; otherwise "shapes[i]"
};

struct Scene {
    Camera camera;
    std::vector<Material> materials;
    std::vector<Luminaire> luminaires;
    std::vector<Shape> shapes;
    RenderSettings render;
    std::string source_path;  // for messages only
};

}  // namespace penumbra
