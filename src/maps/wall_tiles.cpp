#include "maps/wall_tiles.h"

#include <algorithm>
#include <atomic>
#include <cmath>

namespace penumbra {

std::optional<Wall> wall_along(const TraceableScene& scene, int surface, const Ray& ray, Vec3 n,
                               RayCounts& rays) {
    Hit w = scene.intersect(ray, RayQuery{true});
    ++rays.wall;
    if (!w.hit_surface() || w.surface == surface) return std::nullopt;
    Vec3 g = w.ng - n * dot(w.ng, n);
    double gl = length(g);
    if (!(gl > 0.866 * length(w.ng))) return std::nullopt;  // not steep: no wall
    g = g * (1 / gl);
    if (dot(g, ray.direction) > 0) g = -g;
    return Wall{w.p, g};
}

}  // namespace penumbra
