// The eye pass (ALGORITHM.md 6): a ray tracer from the camera. At a diffuse hit the radiance
// is reflectance / pi times the analytic unoccluded irradiance of every luminaire plus what
// the light pass recorded in the illumination map of the side seen; mirrors and glass
// recurse (Fresnel, total internal reflection, up to max_depth); luminaires are visible
// directly and in reflections. It casts no shadow rays.
#pragma once

#include <vector>

#include "core/rng.h"
#include "core/stats.h"
#include "geometry/traceable_scene.h"
#include "lightpass/light_pass.h"
#include "maps/sided_maps.h"

namespace penumbra {

struct EyePassSettings {
    int max_depth = 8;
    ShadowForm form = ShadowForm::Negative;
    double min_weight = 1e-4;  // specular branches weaker than this are not followed
};

class EyePass {
  public:
    // The maps run_light_pass filled (LightPassTargets): in the ratio form one occluded and
    // one unoccluded set per luminaire plus the indirect set; in the paper's form one set.
    EyePass(const TraceableScene& scene, const SidedMaps& sides,
            std::vector<const IlluminationMaps*> occluded,
            std::vector<const IlluminationMaps*> unoccluded, const IlluminationMaps* indirect,
            const EyePassSettings& settings);

    // Radiance along a camera ray; `first_surface` receives the surface the ray hit first.
    Rgb radiance(const Ray& ray, RayCounts& counts, int* first_surface = nullptr) const;

    // Irradiance on the diffuse side of a hit that a ray arriving along `direction` sees.
    Rgb irradiance(const Hit& hit, Vec3 direction) const;

  private:
    Rgb trace(const Ray& ray, int depth, Rgb weight, RayCounts& counts, int* first) const;

    const TraceableScene& scene_;
    const SidedMaps& sides_;
    std::vector<const IlluminationMaps*> occluded_, unoccluded_;
    const IlluminationMaps* indirect_;
    EyePassSettings settings_;
};

}  // namespace penumbra
