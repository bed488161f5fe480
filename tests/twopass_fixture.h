// Runs the two passes on a scene and answers irradiance queries, for the scene-level tests.
#pragma once

#include <memory>

#include "eyepass/eye_pass.h"
#include "geometry/traceable_scene.h"
#include "lightpass/light_pass.h"
#include "maps/sided_maps.h"

namespace penumbra::testing {

struct TwoPass {
    std::unique_ptr<TraceableScene> scene;
    std::unique_ptr<SidedMaps> sides;
    std::vector<IlluminationMaps> extra;
    std::vector<IlluminationMaps*> occluded, unoccluded;
    IlluminationMaps* indirect = nullptr;
    std::unique_ptr<EyePass> eye;
    LightPassResult light;

    TwoPass(const Scene& s, LightPassSettings lps, MapSettings ms = {}) {
        scene = std::make_unique<TraceableScene>(s);
        ms.reference_power = 1000;
        sides = std::make_unique<SidedMaps>(*scene, s.camera, ms);
        occluded.push_back(&sides->maps());
        // The indirect light always gets its own set here, so tests can weigh it alone.
        extra.reserve(2);
        if (lps.form == ShadowForm::Ratio)
            unoccluded.push_back(&extra.emplace_back(sides->empty_copy()));
        indirect = &extra.emplace_back(sides->empty_copy());
        light = run_light_pass(*scene, *sides, LightPassTargets{occluded, unoccluded, indirect},
                               lps, {});
        EyePassSettings es;
        es.form = lps.form;
        eye = std::make_unique<EyePass>(
            *scene, *sides, std::vector<const IlluminationMaps*>(occluded.begin(), occluded.end()),
            std::vector<const IlluminationMaps*>(unoccluded.begin(), unoccluded.end()), indirect,
            es);
    }

    // Irradiance the eye pass uses at the floor point below (x, z), seen from above.
    double floor_irradiance(double x, double z, double y = 0) const {
        Ray down{{x, y + 1e-3, z}, {0, -1, 0}, INFINITY};
        Hit h = scene->intersect(down);
        return h.hit_surface() ? eye->irradiance(h, down.direction).x : -1;
    }
};

}  // namespace penumbra::testing
