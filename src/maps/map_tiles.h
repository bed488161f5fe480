// Flags over the maps of quads and polygons, one per square tile of level-0 texels, set by many
// threads at once. Where walls were found (WallTiles) and where a shadow's deposits can be read
// (the light pass's reach of O, ShadowReach in illumination_map.h) are kept this way.
#pragma once

#include <cstdint>
#include <vector>

#include "maps/illumination_map.h"

namespace penumbra {

class MapTiles {
  public:
    // Tiles of `tile` x `tile` level-0 texels over the chart of every quad's and polygon's map
    // on `layout` (each has one chart); other maps have none.
    MapTiles(const IlluminationMaps& layout, int tile);

    int tile() const { return tile_; }
    // Whether map `map` has tiles (is a quad's or a polygon's).
    bool applies(int map) const {
        return map >= 0 && size_t(map) < maps_.size() && !maps_[size_t(map)].flags.empty();
    }
    // Sets the tiles that the box [x0, x1] x [y0, y1] of level-0 texel coordinates overlaps
    // (clamped to the map). Relaxed stores of 1: what the tiles hold after concurrent marks
    // does not depend on their order.
    void mark(int map, double x0, double y0, double x1, double y1);
    // Whether any tile the box overlaps is set.
    bool any_in(int map, double x0, double y0, double x1, double y1) const;
    // Whether the tile under level-0 texel coordinates (x, y) is set.
    bool at(int map, double x, double y) const;
    // Whether any tile of map `map`, or of any map, is set.
    bool any(int map) const;
    bool any() const;

    // One flag per map of any kind, for maps without tiles (spheres, discs, cylinders, meshes):
    // set by mark_map, read by map_marked. Relaxed stores of 1, as the tiles.
    void mark_map(int map);
    bool map_marked(int map) const {
        return map >= 0 && size_t(map) < whole_.size() && whole_[size_t(map)] != 0;
    }

  private:
    struct Tiles {
        int nx = 0, ny = 0;
        std::vector<uint8_t> flags;  // empty: not a map of a quad or polygon
    };
    struct Span {
        int x0, y0, x1, y1;
    };
    Span span(const Tiles& t, double x0, double y0, double x1, double y1) const;
    int tile_;
    std::vector<Tiles> maps_;
    std::vector<uint8_t> whole_;  // per map of the layout
};

}  // namespace penumbra
