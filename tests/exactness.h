// The exact direct irradiance of a receiver point under one spherical luminaire, by quadrature
// over the luminaire against the scene's own geometry, and the error figures of the penumbra
// tests (ALGORITHM.md 7): L1 over the shadow, the umbra's residual light, and how much light
// leaks in at a contact.
#pragma once

#include <cmath>
#include <vector>

#include "geometry/traceable_scene.h"
#include "optics/luminaire.h"
#include "tests/twopass_fixture.h"

namespace penumbra::testing {

// Fraction of the luminaire's cosine-weighted irradiance at x (normal n) that nothing hides:
// a k x k stratified grid over the cone, uniform in solid angle, each stratum's offset from a
// fixed hash so the answer is deterministic; `offset` picks another set of offsets (two sets
// give the quadrature's own noise).
inline double visible_fraction(const TraceableScene& scene, const SphereLuminaire& l, Vec3 x,
                               Vec3 n, int k = 48, uint64_t offset = 0) {
    auto cone = sphere_cone(l, x);
    if (!cone) return 1;
    Frame f(cone->axis);
    double seen = 0, all = 0;
    for (int i = 0; i < k; ++i)
        for (int j = 0; j < k; ++j) {
            uint64_t h = mix64((uint64_t(i) * 7919 + uint64_t(j)) * 0x9e3779b97f4a7c15ULL + offset);
            double ju = double(h >> 40) / double(1 << 24),
                   jv = double(h & 0xffffff) / double(1 << 24);
            double omc = (i + ju) / k * cone->one_minus_cos;
            double cos_t = 1 - omc, sin_t = std::sqrt(omc * (2 - omc));
            double phi = 2 * kPi * (j + jv) / k;
            Vec3 d = f.to_world({sin_t * std::cos(phi), sin_t * std::sin(phi), cos_t});
            double c = dot(d, n);
            if (c <= 0) continue;
            all += c;
            // Up to the luminaire's near surface: anything before it hides that direction.
            double b = dot(l.center - x, d);
            double disc = b * b - (length_squared(l.center - x) - l.radius * l.radius);
            double t = b - std::sqrt(std::max(0.0, disc));
            Ray r{x + n * 1e-6, d, t};
            if (!scene.occluded(r, RayQuery{true})) seen += c;
        }
    return all > 0 ? seen / all : 1;
}

// The same for a planar luminaire: a k x k stratified grid over its area (each fan triangle's
// for a polygon other than a quad), each sample weighed by its exact share
// cos_r cos_l / r^2 dA of the unoccluded irradiance. Spheres go to the cone quadrature above.
inline double visible_fraction(const TraceableScene& scene, const Emitter& e, Vec3 x, Vec3 n,
                               int k = 48, uint64_t offset = 0) {
    if (e.is_sphere()) return visible_fraction(scene, e.sphere(), x, n, k, offset);
    double seen = 0, all = 0;
    auto sample = [&](Vec3 p, double area) {
        Vec3 d = p - x;
        double r2 = length_squared(d), r = std::sqrt(r2);
        d = d / r;
        double cr = dot(d, n), cl = -dot(d, e.frame.n);
        if (e.two_sided) cl = std::abs(cl);
        if (cr <= 0 || cl <= 0) return;
        double w = cr * cl / r2 * area;
        all += w;
        Ray ray{x + n * 1e-6, d, r * (1 - 1e-7)};
        if (!scene.occluded(ray, RayQuery{true})) seen += w;
    };
    auto jitter = [&](int i, int j, int t) {
        uint64_t h = mix64((uint64_t(i) * 7919 + uint64_t(j) + uint64_t(t) * 104729) *
                               0x9e3779b97f4a7c15ULL +
                           offset);
        return Vec2(double(h >> 40) / double(1 << 24), double(h & 0xffffff) / double(1 << 24));
    };
    const auto& v = e.vertices;
    for (int i = 0; i < k; ++i)
        for (int j = 0; j < k; ++j) {
            if (e.kind == EmitterKind::Disc) {
                Vec2 u = jitter(i, j, 0);
                double r = e.radius * std::sqrt((i + u.x) / k), phi = 2 * kPi * (j + u.y) / k;
                sample(e.center + (e.frame.s * std::cos(phi) + e.frame.t * std::sin(phi)) * r,
                       e.area / (k * k));
            } else if (v.size() == 4) {
                Vec2 u = jitter(i, j, 0);
                double a = (i + u.x) / k, b = (j + u.y) / k;
                Vec3 p = v[0] * ((1 - a) * (1 - b)) + v[1] * (a * (1 - b)) + v[2] * (a * b) +
                         v[3] * ((1 - a) * b);
                Vec3 da = (v[1] - v[0]) * (1 - b) + (v[2] - v[3]) * b;
                Vec3 db = (v[3] - v[0]) * (1 - a) + (v[2] - v[1]) * a;
                sample(p, length(cross(da, db)) / (k * k));
            } else {
                for (size_t t = 1; t + 1 < v.size(); ++t) {
                    Vec2 u = jitter(i, j, int(t));
                    double su = std::sqrt((i + u.x) / k), w = (j + u.y) / k;
                    Vec3 p = v[0] * (1 - su) + v[t] * (su * (1 - w)) + v[t + 1] * (su * w);
                    double area = 0.5 * length(cross(v[t] - v[0], v[t + 1] - v[0]));
                    sample(p, area / (k * k));
                }
            }
        }
    return all > 0 ? seen / all : 1;
}

// The irradiance the eye pass uses at receiver point x, seen from the side of normal n; -1
// where the probe's ray meets no surface, or with `at_x` none within 1e-4 of x (its start lies
// inside a solid resting on the receiver).
inline double twopass_irradiance(const TwoPass& tp, Vec3 x, Vec3 n, bool at_x = false) {
    Ray r{x + n * 1e-3, -n, INFINITY};
    Hit h = tp.scene->intersect(r);
    if (!h.hit_surface() || (at_x && length(h.p - x) > 1e-4)) return -1;
    return tp.eye->irradiance(h, r.direction).x;
}

struct ShadowErrors {
    double l1 = 0;         // mean |two-pass - exact| / mean unoccluded, over the shadow
    double reference = 0;  // the same between the quadrature's two halves (its noise)
    double umbra = 0;      // mean two-pass / unoccluded where nothing of the luminaire is seen
    double umbra_max = 0;  // the largest of those
    int shadow_points = 0, umbra_points = 0;
    int missed = 0;  // points whose receiver the eye pass's ray did not find (a bad window)
};

// Over an n x n grid of receiver points x = origin + s e1 + t e2 (s, t in [0, 1)), normal nrm,
// under luminaire l (a SphereLuminaire or an Emitter).
template <typename L>
ShadowErrors shadow_errors(const TwoPass& tp, const L& l, Vec3 origin, Vec3 e1, Vec3 e2, Vec3 nrm,
                           int n, int k = 48, bool receiver_only = false) {
    ShadowErrors out;
    double err = 0, ref_err = 0, level = 0, umbra = 0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            Vec3 x = origin + e1 * ((i + 0.5) / n) + e2 * ((j + 0.5) / n);
            double f0 = visible_fraction(*tp.scene, l, x, nrm, k, 0);
            double f1 = visible_fraction(*tp.scene, l, x, nrm, k, 1);
            double f = 0.5 * (f0 + f1);
            if (f > 0.999) continue;  // lit: not the shadow
            double e0 = unoccluded_irradiance(l, x, nrm).x;
            double e = twopass_irradiance(tp, x, nrm, receiver_only);
            if (e == -1) {
                ++out.missed;
                continue;
            }
            ++out.shadow_points;
            err += std::abs(e - f * e0);
            ref_err += 0.5 * std::abs(f0 - f1) * e0;
            level += e0;
            if (f0 == 0 && f1 == 0) {
                ++out.umbra_points;
                umbra += std::abs(e) / e0;
                out.umbra_max = std::max(out.umbra_max, std::abs(e) / e0);
            }
        }
    if (level > 0) {
        out.l1 = err / level;
        out.reference = ref_err / level;
    }
    if (out.umbra_points) out.umbra = umbra / out.umbra_points;
    return out;
}

}  // namespace penumbra::testing
