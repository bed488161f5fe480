// The illumination map sets of one two-pass render, all on one layout (ALGORITHM.md 3.8, 5).
// Built once, here, for render(), the tests and the eye pass alike:
//  - ratio form: per luminaire an occluded set O and an unoccluded set U (the eye pass takes
//    E_analytic (1 - O / U) per luminaire), and one set for the indirect light;
//  - negative form (the paper's): one set holding the negative shadow deposits and the
//    indirect light together, unless `separate_indirect` keeps the indirect light apart;
//  - with `keep_parts` (for --maps-out), two more sets take a second copy of the caustic and
//    of the interreflected deposits, so the parts can be shown alone. The sets the eye pass
//    reads are the same with or without them, so the image does not change.
#pragma once

#include <cstdint>
#include <vector>

#include "maps/sided_maps.h"
#include "scene/options.h"

namespace penumbra {

struct MapSetOptions {
    ShadowForm form = ShadowForm::Ratio;
    bool separate_indirect = false;  // negative form: indirect light in its own set
    bool keep_parts = false;         // caustic and interreflection copies (--maps-out)
};

// Statistics of every set together, the shared layout counted once.
struct MapSetTotals {
    size_t memory_bytes = 0;   // layout, texel power, and the folded maps
    size_t written_bytes = 0;  // layout, and what was written of the rest (written_bytes())
    uint64_t splats = 0, dropped_splats = 0, texel_updates = 0;
};

class MapSets {
  public:
    // The memory cap of `settings` applies to all the sets together (texel_sets is set here).
    MapSets(const TraceableScene& scene, const Camera& camera, const MapSettings& settings,
            const MapSetOptions& options);

    // How many sets share the layout for `luminaires` luminaires.
    static int set_count(size_t luminaires, const MapSetOptions& options);

    const SidedMaps& sides() const { return sides_; }
    ShadowForm form() const { return options_.form; }

    // Where luminaire `light`'s shadow lines deposit: O (ratio) or the one set (negative).
    IlluminationMaps& occluded(size_t light) { return set(occluded_[index(light)]); }
    const IlluminationMaps& occluded(size_t light) const { return set(occluded_[index(light)]); }
    // U of luminaire `light`; nullptr in the negative form.
    IlluminationMaps* unoccluded(size_t light) {
        return unoccluded_.empty() ? nullptr : &set(unoccluded_[light]);
    }
    const IlluminationMaps* unoccluded(size_t light) const {
        return unoccluded_.empty() ? nullptr : &set(unoccluded_[light]);
    }
    // Caustics and interreflection (the occluded set itself in the paper's form).
    IlluminationMaps& indirect() { return set(indirect_); }
    const IlluminationMaps& indirect() const { return set(indirect_); }
    // Whether indirect() is a set of its own, not shared with the shadow deposits.
    bool indirect_apart() const { return indirect_ != occluded_[0]; }
    // The copies kept for --maps-out; nullptr without keep_parts.
    IlluminationMaps* caustic_part() { return caustic_ < 0 ? nullptr : &set(caustic_); }
    const IlluminationMaps* caustic_part() const { return caustic_ < 0 ? nullptr : &set(caustic_); }
    IlluminationMaps* interreflection_part() { return inter_ < 0 ? nullptr : &set(inter_); }
    const IlluminationMaps* interreflection_part() const {
        return inter_ < 0 ? nullptr : &set(inter_);
    }

    MapSetTotals totals() const;

    // Folds every set's pyramids for the eye pass (IlluminationMaps::fold).
    void fold();

  private:
    IlluminationMaps& set(int k) { return k == 0 ? sides_.maps() : extra_[size_t(k - 1)]; }
    const IlluminationMaps& set(int k) const {
        return k == 0 ? sides_.maps() : extra_[size_t(k - 1)];
    }
    size_t index(size_t light) const { return occluded_.size() == 1 ? 0 : light; }
    int add_set();

    MapSetOptions options_;
    SidedMaps sides_;  // the layout, and set 0
    std::vector<IlluminationMaps> extra_;
    std::vector<int> occluded_, unoccluded_;
    int indirect_ = 0, caustic_ = -1, inter_ = -1;
};

}  // namespace penumbra
