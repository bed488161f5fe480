// Where the light pass found walls standing on a surface, for the eye pass.
#pragma once

#include <cstdint>
#include <vector>

#include "maps/illumination_map.h"

namespace penumbra {

// Where the light pass found walls standing on a surface (Wall, splat.h): per map of a quad or
// polygon, tiles of kTile x kTile texels of level 0, set where a deposit's walls reach. The eye
// pass looks for walls only there (EyePass::off_walls). Filled by many threads at once with
// relaxed stores of 1, so what it holds does not depend on their order.
class WallTiles {
  public:
    static constexpr int kTile = 16;
    explicit WallTiles(const IlluminationMaps& layout);
    // Marks the tiles within `radius` texels of map point c.
    void mark(int map, MapCoord c, double radius);
    bool near(int map, MapCoord c) const;
    bool any() const;

  private:
    struct Tiles {
        int nx = 0, ny = 0;
        std::vector<uint8_t> flags;  // empty: not a map walls apply to
    };
    std::vector<Tiles> maps_;
};

}  // namespace penumbra
