// Small scenes built in code for the tests (no parser involved).
#pragma once

#include "scene/scene.h"

namespace penumbra::testing {

inline Material diffuse(const char* name, double rho) {
    Material m;
    m.name = name;
    m.type = MaterialType::Diffuse;
    m.reflectance = Rgb(rho);
    return m;
}

inline QuadShape floor_quad(double half, double y = 0) {
    // Counter-clockwise seen from above, so the winding normal is +y.
    return QuadShape{
        {Vec3(-half, y, -half), Vec3(-half, y, half), Vec3(half, y, half), Vec3(half, y, -half)}};
}

// A perfect mirror (reflectance 1).
inline Material mirror(const char* name) {
    Material m;
    m.name = name;
    m.type = MaterialType::Mirror;
    m.reflectance = Rgb(1.0);
    return m;
}

// A closed sphere room of reflectance 0.5 around the origin; the camera only sizes the maps.
inline Scene sphere_room(double radius) {
    Scene s;
    s.camera.width = s.camera.height = 16;
    s.camera.position = {0, -5, 0.5};
    s.camera.look_at = {0, 0, 0};
    s.camera.up = {0, 0, 1};
    s.materials.push_back(diffuse("room", 0.5));
    s.shapes.push_back(Shape{SphereShape{{0, 0, 0}, radius}, 0, "room"});
    return s;
}

// A floor of reflectance rho under a spherical luminaire, camera looking straight down.
inline Scene lit_floor(double rho, Vec3 light, double radius, Rgb power, int size = 32) {
    Scene s;
    s.camera.position = Vec3(0, 4, 0);
    s.camera.look_at = Vec3(0, 0, 0);
    s.camera.up = Vec3(0, 0, -1);
    s.camera.fov_degrees = 60;
    s.camera.width = s.camera.height = size;
    s.materials.push_back(diffuse("floor", rho));
    s.luminaires.push_back(SphereLuminaire{light, radius, power});
    s.shapes.push_back(Shape{floor_quad(3), 0, "floor"});
    return s;
}

// An axis-aligned box from lo to hi as a closed mesh of 12 triangles, faces wound outward.
inline MeshShape box_mesh(Vec3 lo, Vec3 hi) {
    MeshShape m;
    for (int i = 0; i < 8; ++i)
        m.vertices.push_back({i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z});
    int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                       {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (auto& f : faces) {
        m.triangles.push_back({f[0], f[1], f[2]});
        m.triangles.push_back({f[0], f[2], f[3]});
    }
    m.source = "inline";
    return m;
}

}  // namespace penumbra::testing
