#include "render/enclosure.h"

#include <map>

#include "maps/resolution.h"

namespace penumbra {

namespace {

// Crossings of shape `shape` along a ray from x, by parity: inside when odd. Three directions
// vote, so a ray grazing an edge of a mesh does not decide alone.
bool inside_shape(const TraceableScene& scene, int shape, Vec3 x) {
    const Vec3 directions[3] = {normalize(Vec3(0.5377, 0.7071, 0.4593)),
                                normalize(Vec3(-0.6312, 0.2214, -0.7433)),
                                normalize(Vec3(0.1178, -0.9431, 0.3109))};
    int votes = 0;
    for (const Vec3& d : directions) {
        Ray ray{x, d, INFINITY};
        int crossings = 0;
        for (int guard = 0; guard < 10000; ++guard) {
            Hit h = scene.intersect(ray, RayQuery{true});
            if (!h.hit_anything()) break;
            if (scene.surface(h.surface).shape == shape) ++crossings;
            ray = scene.spawn_ray(h, ray.direction);
        }
        votes += crossings % 2;
    }
    return votes >= 2;
}

}  // namespace

std::vector<EnclosedLuminaire> enclosed_luminaires(const TraceableScene& scene,
                                                   const Camera& camera) {
    // Shapes whose surfaces are all closed and opaque.
    std::map<int, std::vector<int>> shapes;
    std::map<int, bool> candidate;
    for (size_t i = 0; i < scene.surfaces().size(); ++i) {
        const Surface& s = scene.surface(int(i));
        shapes[s.shape].push_back(int(i));
        bool ok = s.closed && scene.material_of(int(i)).type != MaterialType::Dielectric;
        auto [it, inserted] = candidate.emplace(s.shape, ok);
        if (!inserted) it->second = it->second && ok;
    }
    std::vector<EnclosedLuminaire> out;
    const auto& lights = scene.luminaires();
    for (size_t li = 0; li < lights.size(); ++li) {
        const SphereLuminaire& l = lights[li];
        for (const auto& [shape, surfaces] : shapes) {
            if (!candidate[shape]) continue;
            double clearance = INFINITY;
            for (int s : surfaces)
                clearance = std::min(clearance, nearest_distance(scene.surface(s), l.center));
            if (!(clearance > l.radius)) continue;
            if (!inside_shape(scene, shape, l.center)) continue;
            if (inside_shape(scene, shape, camera.position)) continue;
            std::string name = scene.surface(surfaces.front()).name;
            if (surfaces.size() > 1) name = name.substr(0, name.rfind('.'));  // drop ".band"
            out.push_back({int(li), name});
            break;
        }
    }
    return out;
}

}  // namespace penumbra
