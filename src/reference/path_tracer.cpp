#include "reference/path_tracer.h"

#include "geometry/shapes.h"
#include "optics/area_light.h"
#include "optics/bsdf.h"
#include "optics/luminaire.h"

namespace penumbra {

namespace {

double power_heuristic(double a, double b) { return a * a / (a * a + b * b); }

// Next-event estimation at a diffuse point: one sample per luminaire, uniform in its solid
// angle (uniform in area for discs), weighed against cosine sampling by the power heuristic.
Rgb direct_light(const TraceableScene& scene, const Hit& hit, Vec3 n, Rgb albedo, Rng& rng,
                 RayCounts& counts, uint64_t* by_surface) {
    Rgb sum(0.0);
    for (const Emitter& l : scene.luminaires()) {
        Vec2 u = rng.uniform2();  // drawn even when unused, so streams stay aligned
        auto ls = sample_light(l, hit.p, u);
        if (!ls) continue;
        double cos = dot(ls->direction, n);
        if (cos <= 0) continue;
        Rgb le = emitted_radiance(l, -ls->direction);
        if (max_component(le) <= 0) continue;
        // Keep the sampled direction and stop just before the luminaire along it (aiming at
        // a target point instead would bend grazing samples into the sphere's silhouette).
        Ray shadow = scene.spawn_ray(hit, ls->direction);
        auto t_light = intersect_emitter(l, shadow, 0.0, INFINITY);
        shadow.tmax = (t_light ? *t_light : ls->distance) * (1 - 1e-7);
        ++counts.shadow;
        if (by_surface) ++by_surface[hit.surface];
        if (scene.occluded(shadow)) continue;
        double bsdf_pdf = cos * kInvPi;
        double w = power_heuristic(ls->pdf, bsdf_pdf);
        sum += albedo * kInvPi * le * (cos * w / ls->pdf);
    }
    return sum;
}

}  // namespace

Rgb trace_path(const TraceableScene& scene, const Ray& camera_ray, Rng& rng, const PathSettings& s,
               RayCounts& counts, uint64_t* shadow_by_surface) {
    Rgb radiance(0.0), beta(1.0);
    Ray ray = camera_ray;
    bool specular = true;  // last event was specular (or the camera): no MIS on emission
    double bsdf_pdf = 0;
    Vec3 prev_point;
    for (int depth = 0;; ++depth) {
        Hit hit = scene.intersect(ray);
        ++(depth == 0 ? counts.camera : counts.bounce);
        if (!hit.hit_anything()) break;
        if (hit.hit_luminaire()) {
            const Emitter& l = scene.luminaires()[size_t(hit.luminaire)];
            double w = 1;
            if (!specular) {
                double pdf = light_pdf(l, prev_point, hit.p);
                if (pdf > 0) w = power_heuristic(bsdf_pdf, pdf);
            }
            radiance += beta * emitted_radiance(l, -ray.direction) * w;
            break;  // luminaires absorb what reaches them
        }
        if (depth >= s.max_depth) break;

        const Material& m = scene.material_of(hit.surface);
        Vec3 dir;
        switch (m.type) {
            case MaterialType::Diffuse: {
                Vec3 n = dot(hit.ng, ray.direction) < 0 ? hit.ng : -hit.ng;
                radiance += beta * direct_light(scene, hit, n, m.reflectance, rng, counts,
                                                shadow_by_surface);
                dir = sample_cosine_hemisphere(n, rng.uniform2());
                bsdf_pdf = std::max(dot(dir, n), 0.0) * kInvPi;
                if (bsdf_pdf <= 0) return radiance;
                beta *= m.reflectance;
                specular = false;
                prev_point = hit.p;
                break;
            }
            case MaterialType::Mirror:
            case MaterialType::Dielectric: {
                double u = m.type == MaterialType::Dielectric ? rng.uniform() : 0.0;
                SpecularBranch b = sample_specular(m, ray.direction, hit.ng, u);
                dir = b.direction;
                beta *= b.weight;
                // Radiance is not invariant across refraction: L / n^2 is.
                if (b.transmitted) beta *= refraction_radiance_scale(m, ray.direction, hit.ng);
                specular = true;
                break;
            }
        }
        if (depth + 1 >= s.roulette_depth) {
            double q = std::min(0.95, max_component(beta));
            if (rng.uniform() >= q) break;
            beta = beta / q;
        }
        ray = scene.spawn_ray(hit, dir);
    }
    return radiance;
}

}  // namespace penumbra
