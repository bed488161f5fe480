// A flat rectangular mirror's caustic on the floor y = 0 under a sphere luminaire, by
// quadrature, and the L1 of a map against it (tests/caustic_cone_test.cpp,
// tests/disc_merge_test.cpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "maps/illumination_map.h"
#include "scene/scene.h"

namespace penumbra::testing {

// A sphere luminaire and a rectangular mirror: centre o, unit axes e1 and e2 along its sides
// with half-lengths h1 and h2, normal e1 x e2 (a mirror reflects on both sides).
struct MirrorCase {
    const char* name;
    Vec3 light;
    double radius, power;
    Vec3 o, e1, e2;
    double h1, h2;
};

inline Shape mirror_shape(const MirrorCase& c, int material) {
    Vec3 a = c.e1 * c.h1, b = c.e2 * c.h2;
    return Shape{QuadShape{{c.o - a - b, c.o + a - b, c.o + a + b, c.o - a + b}}, material,
                 "mirror"};
}

// The caustic at floor point q: the luminaire's image (its centre reflected in the mirror's
// plane) seen from q through the mirror's rectangle, radiance Phi / (4 pi^2 R^2) times the
// cosine at q, over the image's cone in n x n strata. Zero behind the mirror.
inline double exact_mirror_caustic(const MirrorCase& c, Vec3 q, int n = 96) {
    const Vec3 normal = cross(c.e1, c.e2);
    const Vec3 image = c.light - normal * (2 * dot(c.light - c.o, normal));
    const double radiance = c.power / (4 * kPi * kPi * c.radius * c.radius);
    if (dot(q - c.o, normal) * dot(c.light - c.o, normal) <= 0) return 0;
    Vec3 to = image - q;
    double dist = length(to);
    Frame f(to / dist);
    double cos_max = std::sqrt(1 - c.radius * c.radius / (dist * dist));
    double cone = 2 * kPi * (1 - cos_max), sum = 0;
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < n; ++k) {
            double cz = 1 - (1 - cos_max) * (i + 0.5) / n, phi = 2 * kPi * (k + 0.5) / n;
            double sz = std::sqrt(1 - cz * cz);
            Vec3 d = f.to_world({sz * std::cos(phi), sz * std::sin(phi), cz});
            double dn = dot(d, normal);
            if (d.y <= 0 || dn == 0) continue;
            double t = dot(c.o - q, normal) / dn;
            if (!(t > 0)) continue;
            Vec3 m = q + d * t - c.o;
            if (std::abs(dot(m, c.e1)) > c.h1 || std::abs(dot(m, c.e2)) > c.h2) continue;
            sum += d.y;  // the floor's cosine
        }
    return radiance * sum * cone / (n * n);
}

// L1 of the floor's map (surface 0) against the exact caustic over the floor points of a grid
// of `step` in [x0, x1] x [z0, z1] where the caustic is at least a tenth of its peak there.
inline double mirror_caustic_l1(const IlluminationMaps& maps, const MirrorCase& c, double x0,
                                double x1, double z0, double z1, double step = 0.05) {
    double peak = 0;
    std::vector<std::pair<Vec3, double>> points;
    for (double x = x0; x <= x1 + 1e-9; x += step)
        for (double z = z0; z <= z1 + 1e-9; z += step) {
            Vec3 q{x, 0, z};
            double e = exact_mirror_caustic(c, q);
            if (e > 0) points.push_back({q, e});
            peak = std::max(peak, e);
        }
    double err = 0, level = 0;
    for (const auto& [q, e] : points) {
        if (e < 0.1 * peak) continue;
        err += std::abs(maps.irradiance(0, q).x - e);
        level += e;
    }
    return err / level;
}

}  // namespace penumbra::testing
