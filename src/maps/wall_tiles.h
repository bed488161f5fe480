// Walls standing on a surface (Wall, splat.h): how both passes find one, and where the light
// pass found them, for the eye pass.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "core/stats.h"
#include "geometry/traceable_scene.h"
#include "maps/illumination_map.h"
#include "maps/map_tiles.h"
#include "maps/splat.h"

namespace penumbra {

// The wall a ray along a surface meets, if it meets one: a hit on another surface than
// `surface`, steeper than 60 degrees to the surface's normal n (luminaires are passed through).
// Its foot normal w lies in the surface's plane and faces back along the ray; q is the hit point.
// Counts the ray in rays.wall.
std::optional<Wall> wall_along(const TraceableScene& scene, int surface, const Ray& ray, Vec3 n,
                               RayCounts& rays);

// Where the light pass found walls standing on a surface (Wall, splat.h): per map of a quad or
// polygon, tiles of kTile x kTile texels of level 0, set where a deposit's walls reach. The eye
// pass looks for walls only there (EyePass::off_walls). Filled by many threads at once with
// relaxed stores of 1, so what it holds does not depend on their order.
class WallTiles {
  public:
    static constexpr int kTile = 16;
    explicit WallTiles(const IlluminationMaps& layout) : tiles_(layout, kTile) {}
    // Marks the tiles within `radius` texels of map point c.
    void mark(int map, MapCoord c, double radius) {
        if (c.chart == 0) tiles_.mark(map, c.x - radius, c.y - radius, c.x + radius, c.y + radius);
    }
    bool near(int map, MapCoord c) const { return c.chart == 0 && tiles_.at(map, c.x, c.y); }
    // Whether walls apply to map `map` at all (a quad's or polygon's), and whether any tile of
    // it, or of any map, is marked.
    bool applies(int map) const { return tiles_.applies(map); }
    bool any(int map) const { return tiles_.any(map); }
    bool any() const { return tiles_.any(); }

  private:
    MapTiles tiles_;
};

}  // namespace penumbra
