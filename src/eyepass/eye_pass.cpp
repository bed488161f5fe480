#include "eyepass/eye_pass.h"

#include "optics/bsdf.h"
#include "optics/luminaire.h"

namespace penumbra {

EyePass::EyePass(const TraceableScene& scene, const SidedMaps& sides,
                 std::vector<const IlluminationMaps*> occluded,
                 std::vector<const IlluminationMaps*> unoccluded, const IlluminationMaps* indirect,
                 const EyePassSettings& settings)
    : scene_(scene),
      sides_(sides),
      occluded_(std::move(occluded)),
      unoccluded_(std::move(unoccluded)),
      indirect_(indirect),
      settings_(settings) {}

Rgb EyePass::irradiance(const Hit& hit, Vec3 direction) const {
    Side side = arrival_side(direction, hit.ng);
    Vec3 n = side == kFront ? hit.ng : -hit.ng;
    int map = sides_.map_index(hit.surface, side);
    const auto& lights = scene_.luminaires();
    Rgb e(0.0);
    if (settings_.form == ShadowForm::Negative) {
        for (const SphereLuminaire& l : lights) e += unoccluded_irradiance(l, hit.p, n);
        if (map >= 0) e += occluded_[0]->irradiance(map, hit.p, hit.prim);
    } else {
        for (size_t i = 0; i < lights.size(); ++i) {
            Rgb analytic = unoccluded_irradiance(lights[i], hit.p, n);
            if (map < 0) {
                e += analytic;
                continue;
            }
            // The visible fraction 1 - O / U, per channel, where any line arrived.
            Rgb o = occluded_[i]->irradiance(map, hit.p, hit.prim);
            Rgb u = unoccluded_[i]->irradiance(map, hit.p, hit.prim);
            for (int c = 0; c < 3; ++c) {
                double visible = u[c] > 0 ? std::clamp(1 - o[c] / u[c], 0.0, 1.0) : 1.0;
                e[c] += analytic[c] * visible;
            }
        }
    }
    // Caustics and interreflection, when kept apart from the shadow deposits.
    if (map >= 0 && indirect_) e += indirect_->irradiance(map, hit.p, hit.prim);
    // Negative-power deposits can undershoot an umbra by their kernel's blur.
    return max(e, Rgb(0.0));
}

Rgb EyePass::radiance(const Ray& ray, RayCounts& counts, int* first_surface) const {
    if (first_surface) *first_surface = -1;
    return trace(ray, 0, Rgb(1.0), counts, first_surface);
}

Rgb EyePass::trace(const Ray& ray, int depth, Rgb weight, RayCounts& counts, int* first) const {
    Hit hit = scene_.intersect(ray);
    ++counts.camera;
    if (first && depth == 0) *first = hit.surface;
    if (!hit.hit_anything()) return Rgb(0.0);
    if (hit.hit_luminaire()) return luminaire_radiance(scene_.luminaires()[size_t(hit.luminaire)]);
    // As in the path tracer: max_depth scattering events, then only emission is seen.
    if (depth >= settings_.max_depth) return Rgb(0.0);
    const Material& m = scene_.material_of(hit.surface);
    switch (m.type) {
        case MaterialType::Diffuse:
            return m.reflectance * kInvPi * irradiance(hit, ray.direction);
        case MaterialType::Mirror: {
            Vec3 n = dot(hit.ng, ray.direction) < 0 ? hit.ng : -hit.ng;
            Rgb w = weight * m.reflectance;
            if (max_component(w) < settings_.min_weight) return Rgb(0.0);
            return m.reflectance * trace(scene_.spawn_ray(hit, reflect(ray.direction, n)),
                                         depth + 1, w, counts, first);
        }
        case MaterialType::Dielectric: {
            DielectricSplit split = split_dielectric(m, ray.direction, hit.ng);
            Rgb sum(0.0);
            // Both branches, deterministically: no noise from choosing one.
            for (const SpecularBranch* b :
                 {&split.reflected, split.transmitted ? &*split.transmitted : nullptr}) {
                if (!b) continue;
                Rgb w = weight * b->weight;
                if (max_component(w) < settings_.min_weight) continue;
                sum += b->weight *
                       trace(scene_.spawn_ray(hit, b->direction), depth + 1, w, counts, first);
            }
            return sum;
        }
    }
    return Rgb(0.0);
}

}  // namespace penumbra
