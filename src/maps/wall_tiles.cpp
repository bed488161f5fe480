#include "maps/wall_tiles.h"

#include <algorithm>
#include <atomic>
#include <cmath>

namespace penumbra {

WallTiles::WallTiles(const IlluminationMaps& layout) {
    for (const MapInfo& info : layout.info()) {
        if (info.surface < 0 || info.kind != SurfaceKind::Polygon) continue;
        if (size_t(info.surface) >= maps_.size()) maps_.resize(size_t(info.surface) + 1);
        const SurfaceMap* m = layout.map(info.surface);
        if (!m || m->charts.empty()) continue;
        GridRect r = m->chart_rect(0);
        Tiles& t = maps_[size_t(info.surface)];
        t.nx = (r.w + kTile - 1) / kTile;
        t.ny = (r.h + kTile - 1) / kTile;
        t.flags.assign(size_t(t.nx) * size_t(t.ny), 0);
    }
}

void WallTiles::mark(int map, MapCoord c, double radius) {
    if (map < 0 || size_t(map) >= maps_.size() || c.chart != 0) return;
    Tiles& t = maps_[size_t(map)];
    if (t.flags.empty()) return;
    int x0 = std::clamp(int(std::floor((c.x - radius) / kTile)), 0, t.nx - 1);
    int x1 = std::clamp(int(std::floor((c.x + radius) / kTile)), 0, t.nx - 1);
    int y0 = std::clamp(int(std::floor((c.y - radius) / kTile)), 0, t.ny - 1);
    int y1 = std::clamp(int(std::floor((c.y + radius) / kTile)), 0, t.ny - 1);
    for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
            std::atomic_ref<uint8_t> f(t.flags[size_t(y) * size_t(t.nx) + size_t(x)]);
            if (!f.load(std::memory_order_relaxed)) f.store(1, std::memory_order_relaxed);
        }
}

bool WallTiles::near(int map, MapCoord c) const {
    if (map < 0 || size_t(map) >= maps_.size() || c.chart != 0) return false;
    const Tiles& t = maps_[size_t(map)];
    if (t.flags.empty()) return false;
    int x = std::clamp(int(std::floor(c.x / kTile)), 0, t.nx - 1);
    int y = std::clamp(int(std::floor(c.y / kTile)), 0, t.ny - 1);
    return t.flags[size_t(y) * size_t(t.nx) + size_t(x)] != 0;
}

bool WallTiles::any(int map) const {
    if (!applies(map)) return false;
    const std::vector<uint8_t>& f = maps_[size_t(map)].flags;
    return std::find(f.begin(), f.end(), uint8_t(1)) != f.end();
}

bool WallTiles::any() const {
    for (size_t m = 0; m < maps_.size(); ++m)
        if (any(int(m))) return true;
    return false;
}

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
