// Scenes with exact answers for adaptive sampling (ALGORITHM.md 4 and 7), shared by its
// tests and by the error-against-rays study in bench/: a square shadow, whose irradiance is
// integrated over the luminaire's cone with the scene's own visibility, and a mirror ring's
// caustic, binned from exact rays.
#pragma once

#include <cmath>
#include <vector>

#include "core/parallel.h"
#include "core/rng.h"
#include "lightpass/pencil.h"
#include "optics/bsdf.h"
#include "optics/luminaire.h"
#include "tests/test_scenes.h"
#include "tests/twopass_fixture.h"

namespace penumbra::testing {

// A square occluder over the floor under a small luminaire: a sharp square shadow.
inline Scene square_shadow(double light_radius) {
    Scene s = lit_floor(0.5, {0, 3, 0}, light_radius, Rgb(400.0), 64);
    s.shapes[0].geometry = floor_quad(1.2);
    s.shapes.push_back(Shape{floor_quad(0.5, 1.0), 0, "roof"});
    return s;
}

// Where a light-pass direction meets the floor (y = 0).
inline Vec3 floor_point(const SphereLuminaire& l, double u, double v) {
    Vec3 d = sphere_direction(u, v);
    return l.center + d * (-l.center.y / d.y);
}

// Exact direct irradiance at a floor point by quadrature over the luminaire's cone, with
// visibility from the scene itself.
inline double exact_irradiance(const TraceableScene& ts, const SphereLuminaire& l, Vec3 x) {
    auto cone = sphere_cone(l, x);
    Frame f(cone->axis);
    const int n = 64;
    double sum = 0;
    Hit at;
    at.p = x;
    at.ng = {0, 1, 0};
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            double omc = (i + 0.5) / n * cone->one_minus_cos;
            double ct = 1 - omc, st = std::sqrt(omc * (2 - omc)), phi = 2 * kPi * (j + 0.5) / n;
            Vec3 d = f.to_world({st * std::cos(phi), st * std::sin(phi), ct});
            if (d.y <= 0) continue;
            Ray r = ts.spawn_ray(at, d);
            r.tmax = cone->distance - l.radius;
            if (!ts.occluded(r, RayQuery{true})) sum += d.y;
        }
    return luminaire_radiance(l).x * sum * cone->solid_angle() / (n * n);
}

// L1 error of the floor's direct irradiance over a window across the shadow's edge, relative
// to the mean exact value there.
inline double shadow_error(const TwoPass& tp, const SphereLuminaire& l) {
    double err = 0, ref = 0;
    for (int i = 0; i < 40; ++i)
        for (int k = 0; k < 8; ++k) {
            Vec3 x(0.55 + 0.4 * (i + 0.5) / 40, 0, -0.3 + 0.6 * (k + 0.5) / 8);
            double exact = exact_irradiance(*tp.scene, l, x);
            err += std::abs(tp.floor_irradiance(x.x, x.z) - exact);
            ref += exact;
        }
    return err / ref;
}

inline uint64_t light_pass_rays(const LightPassResult& r) {
    return r.rays.light + r.rays.shadow + r.rays.feeler + r.rays.caustic;
}

// The nephroid of a mirror ring standing on the floor, lit from the side by a luminaire small
// enough to be a point: the coffee-cup caustic, with its fold lines and cusp.
inline Scene mirror_ring() {
    Scene s = lit_floor(0.5, {5, 3, 0}, 0.002, Rgb(1000.0), 16);
    s.materials.push_back(mirror("chrome"));
    s.shapes.push_back(Shape{CylinderShape{{0, 0, 0}, {0, 0.6, 0}, 1.0, false}, 1, "ring"});
    return s;
}

// Caustic irradiance on the floor binned on a square grid, from exact rays: `n` x `n`
// jittered directions over the part of the sphere that sees the ring, each followed through
// the mirror exactly and counted in the bin where it lands after at least one reflection.
// This is geometric optics with no kernels, no differentials and no maps in it.
struct FloorBins {
    double lo = -1, size = 1.0 / 32;
    int count = 64;
    std::vector<double> e;  // irradiance, row-major in (x, z)
    double centre(int k) const { return lo + (k + 0.5) * size; }
};

inline FloorBins exact_caustic(const TraceableScene& ts, const SphereLuminaire& l, int n,
                               uint64_t seed = 7) {
    FloorBins bins;
    // The (u, v) box of directions towards the ring, from points around its rim.
    double u0 = 1, u1 = 0, v0 = 1, v1 = 0;
    for (int k = 0; k < 256; ++k)
        for (double y : {0.0, 0.6}) {
            double a = 2 * kPi * k / 256;
            Vec3 d = normalize(Vec3(std::cos(a), y, std::sin(a)) - l.center);
            double u = (1 - d.z) / 2, v = std::atan2(d.y, d.x) / (2 * kPi);
            if (v < 0) v += 1;
            u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
        }
    u0 -= 0.01, u1 += 0.01, v0 -= 0.01, v1 += 0.01;
    const int blocks = 64;
    std::vector<std::vector<double>> power(blocks, std::vector<double>(size_t(bins.count) * 64, 0));
    parallel_for(blocks, 0, [&](size_t b) {
        for (int i = int(b) * n / blocks; i < (int(b) + 1) * n / blocks; ++i)
            for (int j = 0; j < n; ++j) {
                Rng rng(seed, uint64_t(i), uint64_t(j));
                Vec2 x = rng.uniform2();
                double u = u0 + (u1 - u0) * (i + x.x) / n, v = v0 + (v1 - v0) * (j + x.y) / n;
                Ray r{l.center, sphere_direction(u, v), INFINITY};
                double p = l.power.x * (u1 - u0) * (v1 - v0) / (double(n) * n);
                Hit h = ts.intersect(r, RayQuery{true});
                int reflections = 0;
                while (h.hit_surface() && reflections < 8 &&
                       ts.material_of(h.surface).type == MaterialType::Mirror) {
                    Vec3 nn = dot(h.ng, r.direction) < 0 ? h.ng : -h.ng;
                    r = ts.spawn_ray(h, reflect(r.direction, nn));
                    h = ts.intersect(r);
                    ++reflections;
                }
                if (!h.hit_surface() || reflections == 0 || std::abs(h.p.y) > 1e-6) continue;
                int bx = int(std::floor((h.p.x - bins.lo) / bins.size));
                int bz = int(std::floor((h.p.z - bins.lo) / bins.size));
                if (bx < 0 || bz < 0 || bx >= bins.count || bz >= bins.count) continue;
                power[b][size_t(bx) * size_t(bins.count) + size_t(bz)] += p;
            }
    });
    bins.e.assign(size_t(bins.count) * size_t(bins.count), 0);
    for (const auto& block : power)
        for (size_t k = 0; k < bins.e.size(); ++k) bins.e[k] += block[k];
    for (double& e : bins.e) e /= bins.size * bins.size;
    return bins;
}

// L1 error of the caustic map inside the ring, averaged over each bin (8 x 8 lookups),
// relative to the exact binned irradiance there.
inline double caustic_error(const TwoPass& tp, const FloorBins& ref) {
    double err = 0, sum = 0;
    for (int bx = 0; bx < ref.count; ++bx)
        for (int bz = 0; bz < ref.count; ++bz) {
            double x = ref.centre(bx), z = ref.centre(bz);
            if (x * x + z * z > 0.95 * 0.95) continue;
            double e = 0;
            for (int a = 0; a < 8; ++a)
                for (int c = 0; c < 8; ++c)
                    e += tp.indirect()
                             .irradiance(0, {x + ref.size * ((a + 0.5) / 8 - 0.5), 0,
                                             z + ref.size * ((c + 0.5) / 8 - 0.5)})
                             .x;
            double exact = ref.e[size_t(bx) * size_t(ref.count) + size_t(bz)];
            err += std::abs(e / 64 - exact);
            sum += exact;
        }
    return err / sum;
}

}  // namespace penumbra::testing

namespace penumbra::testing {

// A vertical mirror (x = -1, facing +x, z in [-0.5, 0.5], y in [0.2, 1]) beside a small
// luminaire at (1, 1.5, 0): on the floor it throws the light of the luminaire's mirror image
// at (-3, 1.5, 0) through the mirror's aperture, a smooth field with sharp edges. Inside,
// the irradiance is exactly that of the image: Phi h / (4 pi d^3).
inline Scene mirror_patch() {
    Scene s = lit_floor(0.5, {1, 1.5, 0}, 0.002, Rgb(1000.0), 16);
    s.materials.push_back(mirror("chrome"));
    s.shapes.push_back(Shape{QuadShape{{Vec3(-1, 0.2, 0.5), Vec3(-1, 0.2, -0.5),
                                        Vec3(-1, 1.0, -0.5), Vec3(-1, 1.0, 0.5)}},
                             1, "mirror"});
    return s;
}

inline double mirror_patch_exact(Vec3 p) {
    Vec3 image(-3, 1.5, 0);
    double d = length(p - image);
    return 1000.0 * 1.5 / (4 * kPi * d * d * d);
}

}  // namespace penumbra::testing
