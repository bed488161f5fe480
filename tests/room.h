// The closed box room of the full-transport tests, under any luminaire, and its comparison
// with the path tracer: the two-pass image with interreflection and with direct light only,
// each against a path-traced reference, over the pixels that do not see a luminaire.
#pragma once

#include <gtest/gtest.h>

#include <cstdio>

#include "render/render.h"
#include "tests/luminaire_mask.h"
#include "tests/test_scenes.h"

namespace penumbra::testing {

// Six quads with a red left and a green right wall, a diffuse ball, and `light`.
inline Scene closed_room(int size, const Luminaire& light) {
    Scene s;
    s.camera.position = {0, 1.2, 1.8};
    s.camera.look_at = {0, 0.9, -1};
    s.camera.up = {0, 1, 0};
    s.camera.fov_degrees = 70;
    s.camera.width = s.camera.height = size;
    s.materials.push_back(diffuse("white", 0.7));
    Material red = diffuse("red", 0.7);
    red.reflectance = {0.75, 0.2, 0.15};
    s.materials.push_back(red);
    Material green = diffuse("green", 0.7);
    green.reflectance = {0.15, 0.65, 0.2};
    s.materials.push_back(green);
    s.luminaires.push_back(light);
    auto quad = [](Vec3 a, Vec3 b, Vec3 c, Vec3 d) { return QuadShape{{a, b, c, d}}; };
    const double w = 1.2, h = 2.2, z0 = -1.2, z1 = 2.0;
    s.shapes.push_back({quad({-w, 0, z0}, {-w, 0, z1}, {w, 0, z1}, {w, 0, z0}), 0, "floor"});
    s.shapes.push_back({quad({-w, h, z0}, {w, h, z0}, {w, h, z1}, {-w, h, z1}), 0, "ceiling"});
    s.shapes.push_back({quad({-w, 0, z0}, {w, 0, z0}, {w, h, z0}, {-w, h, z0}), 0, "back"});
    s.shapes.push_back({quad({-w, 0, z1}, {-w, h, z1}, {w, h, z1}, {w, 0, z1}), 0, "front"});
    s.shapes.push_back({quad({-w, 0, z0}, {-w, h, z0}, {-w, h, z1}, {-w, 0, z1}), 1, "left"});
    s.shapes.push_back({quad({w, 0, z0}, {w, 0, z1}, {w, h, z1}, {w, h, z0}), 2, "right"});
    s.shapes.push_back({SphereShape{{-0.4, 0.4, -0.5}, 0.4}, 0, "ball"});
    return s;
}

struct RoomComparison {
    ImageError full;    // two-pass, 10 bounces, against the path tracer at 1024 spp
    ImageError direct;  // two-pass without interreflection against the same reference
};

inline RoomComparison compare_room_with_the_path_tracer(const Scene& s, int64_t light_rays = 0) {
    RenderSettings rs;
    rs.method = Method::Path;
    rs.spp = 1024;
    rs.max_depth = 12;
    Image reference = render(s, rs).image;
    rs.method = Method::TwoPass;
    rs.spp = 4;
    rs.bounces = 10;
    if (light_rays > 0) rs.light_rays = light_rays;
    RoomComparison out;
    out.full = compare_off_luminaire(s, render(s, rs).image, reference);
    rs.bounces = 0;
    out.direct = compare_off_luminaire(s, render(s, rs).image, reference);
    return out;
}

// Prints the comparison and checks it: relMSE under `bound`, the means within 3%, and the
// direct light alone far off (so the test can tell interreflection is there).
inline void expect_room_matches(const char* name, const RoomComparison& c, double bound) {
    std::printf("%s: relMSE %.3g (direct only %.3g), mean %.4f vs %.4f\n", name, c.full.rel_mse,
                c.direct.rel_mse, c.full.mean_a, c.full.mean_b);
    EXPECT_LT(c.full.rel_mse, bound) << name;
    EXPECT_NEAR(c.full.mean_a, c.full.mean_b, 0.03 * c.full.mean_b) << name;
    EXPECT_GT(c.direct.rel_mse, 5 * c.full.rel_mse) << name;
}

}  // namespace penumbra::testing
