#include "maps/map_tiles.h"

#include <algorithm>
#include <atomic>
#include <cmath>

namespace penumbra {

MapTiles::MapTiles(const IlluminationMaps& layout, int tile) : tile_(std::max(1, tile)) {
    for (const MapInfo& info : layout.info()) {
        if (info.surface >= 0 && size_t(info.surface) >= whole_.size())
            whole_.resize(size_t(info.surface) + 1, 0);
        if (info.surface < 0 || info.kind != SurfaceKind::Polygon) continue;
        if (size_t(info.surface) >= maps_.size()) maps_.resize(size_t(info.surface) + 1);
        const SurfaceMap* m = layout.map(info.surface);
        if (!m || m->charts.empty()) continue;
        GridRect r = m->chart_rect(0);
        Tiles& t = maps_[size_t(info.surface)];
        t.nx = (r.w + tile_ - 1) / tile_;
        t.ny = (r.h + tile_ - 1) / tile_;
        t.flags.assign(size_t(t.nx) * size_t(t.ny), 0);
    }
}

MapTiles::Span MapTiles::span(const Tiles& t, double x0, double y0, double x1, double y1) const {
    // Clamped in double first: a box far off the map (or infinite) must not overflow int.
    auto index = [&](double v, int n) {
        return int(std::clamp(std::floor(v / tile_), 0.0, double(n - 1)));
    };
    return {index(x0, t.nx), index(y0, t.ny), index(x1, t.nx), index(y1, t.ny)};
}

void MapTiles::mark(int map, double x0, double y0, double x1, double y1) {
    if (!applies(map) || !(x0 <= x1 && y0 <= y1)) return;
    Tiles& t = maps_[size_t(map)];
    Span s = span(t, x0, y0, x1, y1);
    for (int y = s.y0; y <= s.y1; ++y)
        for (int x = s.x0; x <= s.x1; ++x) {
            std::atomic_ref<uint8_t> f(t.flags[size_t(y) * size_t(t.nx) + size_t(x)]);
            if (!f.load(std::memory_order_relaxed)) f.store(1, std::memory_order_relaxed);
        }
}

bool MapTiles::any_in(int map, double x0, double y0, double x1, double y1) const {
    if (!applies(map) || !(x0 <= x1 && y0 <= y1)) return false;
    const Tiles& t = maps_[size_t(map)];
    Span s = span(t, x0, y0, x1, y1);
    for (int y = s.y0; y <= s.y1; ++y)
        for (int x = s.x0; x <= s.x1; ++x)
            if (t.flags[size_t(y) * size_t(t.nx) + size_t(x)]) return true;
    return false;
}

void MapTiles::mark_map(int map) {
    if (map < 0 || size_t(map) >= whole_.size()) return;
    std::atomic_ref<uint8_t> f(whole_[size_t(map)]);
    if (!f.load(std::memory_order_relaxed)) f.store(1, std::memory_order_relaxed);
}

bool MapTiles::at(int map, double x, double y) const { return any_in(map, x, y, x, y); }

bool MapTiles::any(int map) const {
    if (!applies(map)) return false;
    const std::vector<uint8_t>& f = maps_[size_t(map)].flags;
    return std::find(f.begin(), f.end(), uint8_t(1)) != f.end();
}

bool MapTiles::any() const {
    for (size_t m = 0; m < maps_.size(); ++m)
        if (any(int(m))) return true;
    return false;
}

}  // namespace penumbra
