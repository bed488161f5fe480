// Which illumination map holds the light arriving on each side of each diffuse surface.
// A closed surface is seen from one side (the one a luminaire lights: outside, or inside for
// a luminaire within it); an open surface (a quad, a disc, a band) can be lit and seen from
// both, so it gets a map per side that some luminaire can reach. The maps themselves are
// IlluminationMaps over "map surfaces": the scene's surfaces, then one copy per back side.
#pragma once

#include <array>
#include <vector>

#include "geometry/traceable_scene.h"
#include "maps/illumination_map.h"

namespace penumbra {

enum Side : int { kFront = 0, kBack = 1 };

// The side of a surface a direction arrives on: the front when it travels against ng.
inline Side arrival_side(Vec3 direction, Vec3 ng) {
    return dot(direction, ng) < 0 ? kFront : kBack;
}

class SidedMaps {
  public:
    SidedMaps(const TraceableScene& scene, const Camera& camera, const MapSettings& settings);

    // The map index holding light that arrives on `side` of `surface`, or -1.
    int map_index(int surface, Side side) const { return side_map_[size_t(surface)][side]; }
    IlluminationMaps& maps() { return maps_; }
    const IlluminationMaps& maps() const { return maps_; }
    // The surface a map index belongs to, and the side.
    int surface_of(int map) const { return map_surface_[size_t(map)]; }
    Side side_of(int map) const { return map_side_[size_t(map)]; }
    int map_count() const { return int(map_surface_.size()); }

    // A second set of maps on the same layout (for the ratio form's unoccluded map).
    IlluminationMaps empty_copy() const { return maps_.empty_copy(); }

  private:
    std::vector<std::array<int, 2>> side_map_;
    std::vector<int> map_surface_;
    std::vector<Side> map_side_;
    IlluminationMaps maps_;
};

}  // namespace penumbra
