// Deferred splat lists (ALGORITHM.md 3.7): the deposits of one sample's whole ray tree, held
// until the sample is done and then applied together. Refinement is decided before a sample
// is traced (light_pass.cpp, AdaptiveSampler), so a list is never thrown away; it keeps a
// sample's deposits in one place and applies them in the order they were made.
#pragma once

#include <vector>

#include "maps/illumination_map.h"
#include "maps/map_tiles.h"

namespace penumbra {

struct Deposit {
    IlluminationMaps* maps;
    Splat splat;
    MapTiles* reach = nullptr;  // marked with the splat's ReadBox (IlluminationMaps::splat)
};

class SplatList {
  public:
    void add(IlluminationMaps& maps, const Splat& s, MapTiles* reach = nullptr) {
        items_.push_back({&maps, s, reach});
    }
    void clear() { items_.clear(); }
    bool empty() const { return items_.empty(); }
    const std::vector<Deposit>& items() const { return items_; }
    void apply(SplatKernel kernel) const {
        for (const Deposit& d : items_) {
            if (d.reach)
                d.maps->splat(d.splat, kernel, *d.reach);
            else
                d.maps->splat(d.splat, kernel);
        }
    }

  private:
    std::vector<Deposit> items_;
};

}  // namespace penumbra
