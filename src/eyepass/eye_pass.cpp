#include "eyepass/eye_pass.h"

#include "optics/bsdf.h"
#include "optics/luminaire.h"

namespace penumbra {

EyePass::EyePass(const TraceableScene& scene, const MapSets& maps, int max_depth)
    : scene_(scene), maps_(maps), max_depth_(max_depth) {}

Rgb EyePass::irradiance(const Hit& hit, Vec3 direction) const {
    Side side = arrival_side(direction, hit.ng);
    Vec3 n = side == kFront ? hit.ng : -hit.ng;
    return irradiance_at(maps_.sides().map_index(hit.surface, side), hit.p, hit.prim, n);
}

Rgb EyePass::irradiance_at(int map, Vec3 p, int prim, Vec3 n) const {
    const auto& lights = scene_.luminaires();
    Rgb e(0.0);
    // Located once for every set: they share one layout.
    MapPoint at = map >= 0 ? maps_.occluded(0).locate(map, p, prim) : MapPoint{};
    if (maps_.form() == ShadowForm::Negative) {
        for (const Emitter& l : lights) e += unoccluded_irradiance(l, p, n);
        if (map >= 0) e += maps_.occluded(0).irradiance(at);
    } else {
        for (size_t i = 0; i < lights.size(); ++i) {
            Rgb analytic = unoccluded_irradiance(lights[i], p, n);
            if (map < 0) {
                e += analytic;
                continue;
            }
            // The visible fraction 1 - O / U, per channel, where any line arrived. Where O is
            // zero nothing is hidden, and U is not read (nor kept there: MapSets::fold).
            Rgb o = maps_.occluded(i).irradiance(at);
            if (o[0] == 0 && o[1] == 0 && o[2] == 0) {
                e += analytic;
                continue;
            }
            Rgb u = maps_.unoccluded(i)->irradiance(at);
            for (int c = 0; c < 3; ++c) {
                double visible = u[c] > 0 ? std::clamp(1 - o[c] / u[c], 0.0, 1.0) : 1.0;
                e[c] += analytic[c] * visible;
            }
        }
    }
    // Caustics and interreflection, when kept apart from the shadow deposits.
    if (map >= 0 && maps_.indirect_apart()) e += maps_.indirect().irradiance(at);
    // Negative-power deposits can undershoot an umbra by their kernel's blur.
    return max(e, Rgb(0.0));
}

IrradianceParts EyePass::parts_at(int map, Vec3 p, int prim, Vec3 n) const {
    IrradianceParts parts;
    parts.total = irradiance_at(map, p, prim, n);
    for (const Emitter& l : scene_.luminaires()) parts.unoccluded += unoccluded_irradiance(l, p, n);
    if (const IlluminationMaps* c = maps_.caustic_part())
        parts.caustic = c->irradiance(map, p, prim);
    if (const IlluminationMaps* i = maps_.interreflection_part())
        parts.interreflection = i->irradiance(map, p, prim);
    // Without the copies the indirect set holds both; show it as interreflection.
    if (!maps_.caustic_part() && maps_.indirect_apart())
        parts.interreflection = maps_.indirect().irradiance(map, p, prim);
    parts.direct = max(parts.total - parts.caustic - parts.interreflection, Rgb(0.0));
    return parts;
}

EyePass::PartImages EyePass::map_images() const {
    const IlluminationMaps& layout = maps_.occluded(0);
    auto part = [&](auto pick) {
        return layout.images([&](int map, Vec3 p, int prim, Vec3 n) {
            // A map of a surface's back side faces the other way.
            if (maps_.sides().side_of(map) == kBack) n = -n;
            return pick(parts_at(map, p, prim, n));
        });
    };
    PartImages out;
    out.total = part([](const IrradianceParts& q) { return q.total; });
    out.visible = part([](const IrradianceParts& q) {
        Rgb v(1.0);
        for (int c = 0; c < 3; ++c)
            v[c] = q.unoccluded[c] > 0 ? std::clamp(q.direct[c] / q.unoccluded[c], 0.0, 1.0) : 1.0;
        return v;
    });
    out.caustic = part([](const IrradianceParts& q) { return q.caustic; });
    out.interreflection = part([](const IrradianceParts& q) { return q.interreflection; });
    return out;
}

EyeSample EyePass::sample(const Ray& ray, RayCounts& counts) const {
    EyeSample out;
    out.radiance = trace(ray, 0, Rgb(1.0), counts, out);
    return out;
}

Rgb EyePass::trace(const Ray& ray, int depth, Rgb weight, RayCounts& counts, EyeSample& out) const {
    Hit hit = scene_.intersect(ray);
    ++counts.camera;
    if (depth == 0) out.first_surface = hit.surface;
    // Surfaces count from 1, luminaires from 2^32, a miss is 0; the depth keeps a chain's
    // order (a mirror seen in glass is not glass seen in a mirror).
    uint64_t what = hit.hit_surface()     ? uint64_t(hit.surface) + 1
                    : hit.hit_luminaire() ? (uint64_t(hit.luminaire) + 1) << 32
                                          : 0;
    out.path = mix64(out.path ^ (what + (uint64_t(depth) << 56) + 0x9e3779b97f4a7c15ULL));
    if (!hit.hit_anything()) return Rgb(0.0);
    if (hit.hit_luminaire())
        return emitted_radiance(scene_.luminaires()[size_t(hit.luminaire)], -ray.direction);
    // As in the path tracer: max_depth scattering events, then only emission is seen.
    if (depth >= max_depth_) return Rgb(0.0);
    const Material& m = scene_.material_of(hit.surface);
    switch (m.type) {
        case MaterialType::Diffuse:
            return m.reflectance * kInvPi * irradiance(hit, ray.direction);
        case MaterialType::Mirror: {
            Vec3 n = dot(hit.ng, ray.direction) < 0 ? hit.ng : -hit.ng;
            Rgb w = weight * m.reflectance;
            if (max_component(w) < kMinWeight) return Rgb(0.0);
            return m.reflectance * trace(scene_.spawn_ray(hit, reflect(ray.direction, n)),
                                         depth + 1, w, counts, out);
        }
        case MaterialType::Dielectric: {
            DielectricSplit split = split_dielectric(m, ray.direction, hit.ng);
            Rgb sum(0.0);
            // Both branches, deterministically: no noise from choosing one.
            for (const SpecularBranch* b :
                 {&split.reflected, split.transmitted ? &*split.transmitted : nullptr}) {
                if (!b) continue;
                Rgb w = weight * b->weight;
                if (max_component(w) < kMinWeight) continue;
                sum += b->weight *
                       trace(scene_.spawn_ray(hit, b->direction), depth + 1, w, counts, out);
            }
            return sum;
        }
    }
    return Rgb(0.0);
}

}  // namespace penumbra
