#include "maps/sided_maps.h"

namespace penumbra {

namespace {

// Whether point x lies inside closed surface s, by the parity of crossings along a ray.
bool inside_closed(const TraceableScene& scene, int surface, Vec3 x) {
    const Surface& s = scene.surface(surface);
    if (s.kind == SurfaceKind::Sphere) return length(x - s.center) < s.radius;
    Ray ray{x, normalize(Vec3(0.5377, 0.7071, 0.4593)), INFINITY};
    int crossings = 0;
    for (int guard = 0; guard < 10000; ++guard) {
        Hit h = scene.intersect(ray, RayQuery{true});
        if (!h.hit_anything()) break;
        if (h.surface == surface || scene.surface(h.surface).shape == s.shape) ++crossings;
        ray = scene.spawn_ray(h, ray.direction);
    }
    return crossings % 2 == 1;
}

// Which sides of a surface some luminaire can light directly.
std::array<bool, 2> lit_sides(const TraceableScene& scene, int i) {
    const Surface& s = scene.surface(i);
    std::array<bool, 2> lit{false, false};
    for (const Emitter& l : scene.luminaires()) {
        if (s.closed) {
            lit[inside_closed(scene, i, l.center) ? kBack : kFront] = true;
        } else if (s.kind == SurfaceKind::Polygon || s.kind == SurfaceKind::Disc) {
            Vec3 o = s.kind == SurfaceKind::Polygon ? s.polygon[0] : s.center;
            double h = dot(l.center - o, s.frame.n);
            if (h > -l.radius) lit[kFront] = true;
            if (h < l.radius) lit[kBack] = true;
        } else {
            lit = {true, true};  // bands and open meshes: both sides in general
        }
    }
    return lit;
}

}  // namespace

SidedMaps::SidedMaps(const TraceableScene& scene, const Camera& camera,
                     const MapSettings& settings) {
    const auto& surfaces = scene.surfaces();
    side_map_.assign(surfaces.size(), {-1, -1});
    std::vector<Surface> map_surfaces = surfaces;
    std::vector<bool> wants(surfaces.size(), false);
    map_surface_.resize(surfaces.size());
    map_side_.assign(surfaces.size(), kFront);
    for (size_t i = 0; i < surfaces.size(); ++i) {
        map_surface_[i] = int(i);
        if (scene.material_of(int(i)).type != MaterialType::Diffuse) continue;
        auto lit = lit_sides(scene, int(i));
        if (lit[kFront]) {
            wants[i] = true;
            side_map_[i][kFront] = int(i);
        }
        if (lit[kBack]) {
            if (!lit[kFront]) {
                // Only the back is lit: the surface's own map slot holds it.
                wants[i] = true;
                side_map_[i][kBack] = int(i);
                map_side_[i] = kBack;
                continue;
            }
            Surface back = surfaces[i];
            back.name += ".back";
            side_map_[i][kBack] = int(map_surfaces.size());
            map_surfaces.push_back(std::move(back));
            wants.push_back(true);
            map_surface_.push_back(int(i));
            map_side_.push_back(kBack);
        }
    }
    for (size_t i = 0; i < surfaces.size(); ++i)
        if (side_map_[i][kFront] >= 0 && side_map_[i][kBack] >= 0) map_surfaces[i].name += ".front";
    maps_.build(map_surfaces, wants, camera, settings);
}

}  // namespace penumbra
