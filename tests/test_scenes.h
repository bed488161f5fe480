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

}  // namespace penumbra::testing
