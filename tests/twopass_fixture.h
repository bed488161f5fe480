// Runs the two passes on a scene and answers irradiance queries, for the scene-level tests.
// The map sets are built as render() builds them, except that the indirect light always has
// a set of its own, so tests can weigh it alone.
#pragma once

#include <memory>

#include "eyepass/eye_pass.h"
#include "geometry/traceable_scene.h"
#include "lightpass/light_pass.h"
#include "maps/map_sets.h"
#include "render/enclosure.h"

namespace penumbra::testing {

struct TwoPass {
    std::unique_ptr<TraceableScene> scene;
    std::unique_ptr<MapSets> maps;
    std::unique_ptr<EyePass> eye;
    LightPassResult light;

    // As render() does, luminaires sealed in mirrors or glass are marked (Emitter::sealed),
    // unless `mark_sealed` is false.
    TwoPass(const Scene& s, const RenderSettings& options, MapSettings ms = {},
            const LightPassTuning& tuning = {}, bool mark_sealed = true) {
        scene = std::make_unique<TraceableScene>(s);
        if (mark_sealed) mark_sealed_luminaires(*scene);
        ms.reference_power = 1000;
        maps = std::make_unique<MapSets>(*scene, s.camera, ms,
                                         MapSetOptions{options.shadow_form, true, false});
        light = run_light_pass(*scene, *maps, options, tuning, {});
        eye = std::make_unique<EyePass>(*scene, *maps, options.max_depth, light.wall_tiles.get());
    }

    const IlluminationMaps& occluded(size_t light_index = 0) const {
        return maps->occluded(light_index);
    }
    const IlluminationMaps* unoccluded(size_t light_index = 0) const {
        return maps->unoccluded(light_index);
    }
    const IlluminationMaps& indirect() const { return maps->indirect(); }

    // Irradiance the eye pass uses at the floor point below (x, z), seen from above.
    double floor_irradiance(double x, double z, double y = 0) const {
        Ray down{{x, y + 1e-3, z}, {0, -1, 0}, INFINITY};
        Hit h = scene->intersect(down);
        return h.hit_surface() ? eye->irradiance(h, down.direction).x : -1;
    }
};

}  // namespace penumbra::testing
