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
#include "maps/map_sets.h"

namespace penumbra {

// What a diffuse point's irradiance is made of, for --maps-out.
struct IrradianceParts {
    Rgb total{0.0};            // what the eye pass reads
    Rgb unoccluded{0.0};       // the analytic direct light, as if nothing were in the way
    Rgb direct{0.0};           // the direct light that arrives (the shadows taken off)
    Rgb caustic{0.0};          // through mirrors and glass
    Rgb interreflection{0.0};  // diffuse interreflection
};

// One camera ray's answer: its radiance and what it saw.
struct EyeSample {
    Rgb radiance{0.0};
    int first_surface = -1;  // the surface the camera ray hit first (-1: a luminaire, nothing)
    // A hash of what the ray and its specular continuations hit, surface or luminaire, in
    // order: two samples with different hashes see different things (an outline, a luminaire's
    // edge, a specular boundary), which adaptive anti-aliasing looks for.
    uint64_t path = 0;
};

class EyePass {
  public:
    // `max_depth`: specular bounces per camera ray (RenderSettings::max_depth).
    EyePass(const TraceableScene& scene, const MapSets& maps, int max_depth);

    // Radiance along a camera ray, with what it hit.
    EyeSample sample(const Ray& ray, RayCounts& counts) const;

    // Irradiance on the diffuse side of a hit that a ray arriving along `direction` sees.
    Rgb irradiance(const Hit& hit, Vec3 direction) const;

    // Every map's texels as the eye pass reads them, and their parts (the caustic and
    // interreflection parts need MapSetOptions::keep_parts). One image set per part, in the
    // order of IrradianceParts' members.
    struct PartImages {
        std::vector<MapImage> total, visible, caustic, interreflection;
    };
    PartImages map_images() const;

  private:
    // Irradiance on map `map` (one side of a surface) at p, with normal n.
    Rgb irradiance_at(int map, Vec3 p, int prim, Vec3 n) const;
    IrradianceParts parts_at(int map, Vec3 p, int prim, Vec3 n) const;
    Rgb trace(const Ray& ray, int depth, Rgb weight, RayCounts& counts, EyeSample& out) const;

    // Specular branches weaker than this are not followed: they could change a pixel by
    // less than 1e-4 of the light they carry.
    static constexpr double kMinWeight = 1e-4;

    const TraceableScene& scene_;
    const MapSets& maps_;
    int max_depth_;
};

}  // namespace penumbra
