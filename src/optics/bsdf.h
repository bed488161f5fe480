// Scattering at surfaces: Lambertian diffuse, perfect mirror and smooth dielectric (Fresnel,
// total internal reflection, tint). Shared by the reference path tracer and both passes of
// the two-pass method, so they agree on the physics.
#pragma once

#include <optional>

#include "core/math.h"
#include "scene/scene.h"

namespace penumbra {

inline Vec3 reflect(Vec3 d, Vec3 n) { return d - n * (2 * dot(d, n)); }

// Refracts unit direction d through a surface with unit normal n facing against d
// (dot(d, n) < 0), eta = n_incident / n_transmitted. Nothing on total internal reflection.
std::optional<Vec3> refract(Vec3 d, Vec3 n, double eta);

// Unpolarised Fresnel reflectance of a smooth dielectric interface; cos_i >= 0 is measured
// on the incident side, eta = n_incident / n_transmitted. Returns 1 on total internal
// reflection.
double fresnel_dielectric(double cos_i, double eta);

// Cosine-weighted direction about n (pdf = cos / pi) from a uniform square sample.
Vec3 sample_cosine_hemisphere(Vec3 n, Vec2 u);

// Uniform direction on the unit sphere (pdf = 1 / 4 pi) from a uniform square sample:
// theta = acos(1 - 2u), phi = 2 pi v (ALGORITHM.md 3.1).
Vec3 sample_uniform_sphere(Vec2 u);

// The outcome of scattering a direction at a specular interface.
struct SpecularBranch {
    Vec3 direction;
    Rgb weight;  // throughput multiplier (reflectance, Fresnel, tint)
    bool transmitted;
};

// Both branches of a dielectric: reflection (weight F) and, unless totally internally
// reflected, transmission (weight (1 - F) * tint). `ng` is the outward geometric normal.
struct DielectricSplit {
    SpecularBranch reflected;
    std::optional<SpecularBranch> transmitted;
};
DielectricSplit split_dielectric(const Material& m, Vec3 d, Vec3 ng);

// One branch of a mirror or dielectric, for the Monte Carlo integrators: a mirror reflects;
// a dielectric picks reflection with probability F (`u` uniform in [0, 1)), so the weight is
// the branch's own divided by its probability.
SpecularBranch sample_specular(const Material& m, Vec3 d, Vec3 ng, double u);

// What radiance found beyond a refraction is worth on this side of it, for paths traced from
// the camera: L / n^2 is invariant along a ray, so a ray of direction d crossing into the
// dielectric m (outward normal ng) carries back (n_outside / n_inside)^2 = 1 / ior^2 of the
// radiance it finds inside, and ior^2 on the way out. A ray that goes in and out again is
// unchanged; one that ends inside (a luminaire sealed in glass, seen through it) is 1 / ior^2
// as bright as the luminaire's own radiance. Light's power needs no such factor (the light
// pass, light tracing): the light spreads over a solid angle larger by the same factor.
inline double refraction_radiance_scale(const Material& m, Vec3 d, Vec3 ng) {
    double eta = dot(d, ng) < 0 ? 1 / m.ior : m.ior;
    return eta * eta;
}

}  // namespace penumbra
