#include "maps/map_sets.h"

#include <algorithm>

namespace penumbra {

namespace {
MapSettings with_sets(MapSettings s, int sets) {
    s.texel_sets = sets;
    return s;
}
}  // namespace

int MapSets::set_count(size_t luminaires, const MapSetOptions& options) {
    bool ratio = options.form == ShadowForm::Ratio;
    size_t lights = std::max<size_t>(1, luminaires);
    int sets = ratio ? int(2 * lights) : 1;
    if (ratio || options.separate_indirect) ++sets;
    if (options.keep_parts) sets += 2;
    return sets;
}

MapSets::MapSets(const TraceableScene& scene, const Camera& camera, const MapSettings& settings,
                 const MapSetOptions& options)
    : options_(options),
      sides_(scene, camera, with_sets(settings, set_count(scene.luminaires().size(), options))) {
    bool ratio = options.form == ShadowForm::Ratio;
    size_t lights = std::max<size_t>(1, scene.luminaires().size());
    occluded_.push_back(0);
    if (ratio) {
        for (size_t i = 1; i < lights; ++i) occluded_.push_back(add_set());
        for (size_t i = 0; i < lights; ++i) unoccluded_.push_back(add_set());
    }
    indirect_ = ratio || options.separate_indirect ? add_set() : 0;
    if (options.keep_parts) {
        caustic_ = add_set();
        inter_ = add_set();
    }
}

int MapSets::add_set() {
    extra_.push_back(sides_.empty_copy());
    return int(extra_.size());
}

MapSetTotals MapSets::totals() const {
    MapSetTotals t;
    t.memory_bytes = sides_.maps().layout_bytes();
    t.written_bytes = t.memory_bytes;
    for (size_t k = 0; k <= extra_.size(); ++k) {
        const IlluminationMaps& m = set(int(k));
        t.memory_bytes += m.texel_bytes() + m.folded_bytes();
        t.written_bytes += m.written_bytes();
        t.splats += m.splats();
        t.dropped_splats += m.dropped_splats();
        t.texel_updates += m.texel_updates();
    }
    return t;
}

void MapSets::fold() {
    // Each U is folded only where its O is non-zero: the eye pass reads U nowhere else.
    std::vector<bool> is_u(extra_.size() + 1, false);
    for (int u : unoccluded_) is_u[size_t(u)] = true;
    for (size_t k = 0; k <= extra_.size(); ++k)
        if (!is_u[k]) set(int(k)).fold();
    for (size_t light = 0; light < unoccluded_.size(); ++light)
        set(unoccluded_[light]).fold(&set(occluded_[light]));
}

}  // namespace penumbra
