#include "eyepass/eye_pass.h"

#include <algorithm>
#include <atomic>
#include <optional>

#include "optics/bsdf.h"
#include "optics/luminaire.h"

namespace penumbra {

EyePass::EyePass(const TraceableScene& scene, const MapSets& maps, int max_depth,
                 const WallTiles* walls, double pixel_angle)
    : scene_(scene),
      maps_(maps),
      max_depth_(max_depth),
      walls_(walls && walls->any() ? walls : nullptr),
      pixel_angle_(pixel_angle) {
    size_t maps_count = size_t(std::max(maps_.sides().map_count(), 0));
    wall_texel_.assign(maps_count, 0.0);
    near_wall_.resize(maps_count);
    if (!walls_) return;
    for (const MapInfo& info : maps_.occluded(0).info())
        if (info.surface >= 0 && size_t(info.surface) < maps_count && walls_->any(info.surface)) {
            wall_texel_[size_t(info.surface)] = info.texel_size;
            near_wall_[size_t(info.surface)].assign(
                maps_.occluded(0).map(info.surface)->texel_count(), 0);
        }
}

// The light pass stops kernels at walls (splat.h), but a bilinear lookup within a texel and a
// half of a wall's foot still mixes texels of both sides: half lit, half in shadow, right at a
// contact. The maps are sized for the camera's direct view, where that is under a pixel; a
// mirror or a lens can magnify it into a bright seam along every contact it shows (the floor
// at a mirror ring's foot), and a map coarsened to fit the memory cap shows it directly. So
// such a lookup looks along the surface for walls, as the light pass does, and reads the map
// a texel and a half from any foot it finds, on its own side; the field there is the same, the
// kernels having been folded at the foot.
Vec3 EyePass::off_walls(const Hit& hit, int map, Vec3 n, RayCounts& counts) const {
    const double keep = 1.5 * wall_texel_[size_t(map)];
    Vec3 p = hit.p, lift = n * scene_.offset_scale(hit.p);
    Frame f(n);
    for (const Vec3& d : {f.s, -f.s, f.t, -f.t}) {
        Vec3 from = p + lift;
        std::optional<Wall> w =
            wall_along(scene_, hit.surface, Ray{from, d, keep * std::sqrt(2.0)}, n, counts);
        double distance = w ? dot(from - w->q, w->w) : INFINITY;
        if (distance < keep) p += w->w * (keep - distance);
    }
    return p;
}

// Four rays from the texel's centre: a straight foot within r of it is met within r sqrt(2)
// by one of them, and every point of the texel is within half a diagonal of the centre.
bool EyePass::may_be_near_wall(int map, MapCoord c, Vec3 p, Vec3 n, RayCounts& counts) const {
    const SurfaceMap& m = *maps_.occluded(0).map(map);
    GridRect r = m.chart_rect(c.chart);
    int i = std::clamp(int(std::floor(c.x)), 0, r.w - 1),
        j = std::clamp(int(std::floor(c.y)), 0, r.h - 1);
    std::atomic_ref<uint8_t> state(near_wall_[size_t(map)][m.texel_index(c.chart, i, j)]);
    uint8_t known = state.load(std::memory_order_relaxed);
    if (known) return known == 2;
    const double texel = wall_texel_[size_t(map)];
    const double reach = (1.5 + 0.5 * std::sqrt(2.0)) * texel;
    Vec3 q = from_map(m, {c.chart, i + 0.5, j + 0.5});
    q = q - n * dot(q - p, n) + n * scene_.offset_scale(p);
    Frame f(n);
    bool near = false;
    for (const Vec3& d : {f.s, -f.s, f.t, -f.t}) {
        std::optional<Wall> w = wall_along(scene_, maps_.sides().surface_of(map),
                                           Ray{q, d, reach * std::sqrt(2.0)}, n, counts);
        if (w && dot(q - w->q, w->w) < reach) near = true;
    }
    state.store(near ? 2 : 1, std::memory_order_relaxed);
    return near;
}

Rgb EyePass::seen_irradiance(const Hit& hit, Vec3 direction, int depth, RayCounts& counts) const {
    Side side = arrival_side(direction, hit.ng);
    int map = maps_.sides().map_index(hit.surface, side);
    if (map < 0 || !(wall_texel_[size_t(map)] > 0) ||
        (depth == 0 &&
         !(pixel_angle_ > 0 && wall_texel_[size_t(map)] > 0.5 * hit.t * pixel_angle_)))
        return irradiance(hit, direction);
    Vec3 n = side == kFront ? hit.ng : -hit.ng;
    MapCoord c = to_map(*maps_.occluded(0).map(map), hit.p, hit.prim);
    if (c.chart < 0 || !walls_->near(map, c) || !may_be_near_wall(map, c, hit.p, n, counts))
        return irradiance_at(map, hit.p, hit.prim, n);
    return irradiance_at(map, off_walls(hit, map, n, counts), hit.prim, n);
}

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
    // A sealed luminaire (Emitter::sealed) has no direct light here, and laid no shadows.
    if (maps_.form() == ShadowForm::Negative) {
        for (const Emitter& l : lights)
            if (!l.sealed) e += unoccluded_irradiance(l, p, n);
        if (map >= 0) e += maps_.occluded(0).irradiance(at);
    } else {
        for (size_t i = 0; i < lights.size(); ++i) {
            if (lights[i].sealed) continue;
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
    // Each map's surface, so that a curved mesh's texels are drawn on its triangles.
    std::vector<const Surface*> surfaces(size_t(maps_.sides().map_count()));
    for (size_t k = 0; k < surfaces.size(); ++k)
        surfaces[k] = &scene_.surface(maps_.sides().surface_of(int(k)));
    auto part = [&](auto pick) {
        return layout.images(
            [&](int map, Vec3 p, int prim, Vec3 n) {
                // A map of a surface's back side faces the other way.
                if (maps_.sides().side_of(map) == kBack) n = -n;
                return pick(parts_at(map, p, prim, n));
            },
            surfaces);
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
            return m.reflectance * kInvPi * seen_irradiance(hit, ray.direction, depth, counts);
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
                // Radiance is not invariant across refraction: L / n^2 is. (The cut-off's
                // weight leaves the factor out: a ray that leaves the glass again gets it back.)
                double scale =
                    b->transmitted ? refraction_radiance_scale(m, ray.direction, hit.ng) : 1.0;
                sum += b->weight * scale *
                       trace(scene_.spawn_ray(hit, b->direction), depth + 1, w, counts, out);
            }
            return sum;
        }
    }
    return Rgb(0.0);
}

}  // namespace penumbra
