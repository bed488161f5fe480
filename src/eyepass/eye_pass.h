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
#include "maps/wall_tiles.h"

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
    // `max_depth`: specular bounces per camera ray (RenderSettings::max_depth). With `walls`
    // (the light pass's, LightPassResult::wall_tiles), lookups where a texel can show stay off
    // walls' feet in the tiles where the light pass found walls (off_walls): through mirrors
    // and glass, and where the map's texel is over half the camera's pixel footprint,
    // `pixel_angle` (radians; 0: never in the direct view).
    EyePass(const TraceableScene& scene, const MapSets& maps, int max_depth,
            const WallTiles* walls = nullptr, double pixel_angle = 0);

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
    // A diffuse hit's irradiance as trace() reads it: after a mirror or glass, off walls.
    Rgb seen_irradiance(const Hit& hit, Vec3 direction, int depth, RayCounts& counts) const;
    // The lookup point for p on map `map` (normal n), moved off any wall's foot to where the
    // map's bilinear taps all lie on p's side of it.
    Vec3 off_walls(const Hit& hit, int map, Vec3 n, RayCounts& counts) const;
    // Whether a wall's foot may pass within a texel and a half of some point of the level-0
    // texel of map `map` at c (the point p), looked at once per texel.
    bool may_be_near_wall(int map, MapCoord c, Vec3 p, Vec3 n, RayCounts& counts) const;
    IrradianceParts parts_at(int map, Vec3 p, int prim, Vec3 n) const;
    Rgb trace(const Ray& ray, int depth, Rgb weight, RayCounts& counts, EyeSample& out) const;

    // Specular branches weaker than this are not followed: they could change a pixel by
    // less than 1e-4 of the light they carry.
    static constexpr double kMinWeight = 1e-4;

    const TraceableScene& scene_;
    const MapSets& maps_;
    int max_depth_;
    const WallTiles* walls_;
    double pixel_angle_;
    // Per map: its texel's side where the light pass found walls, else 0 (no lookup looks).
    std::vector<double> wall_texel_;
    // Per map where walls apply, per texel of level 0: 0 not yet looked at, 1 no wall's foot
    // within reach of any point of the texel, 2 one may be. Filled as lookups need it (relaxed
    // atomics; every thread writes the same value for a texel, so the image does not depend
    // on which one does).
    mutable std::vector<std::vector<uint8_t>> near_wall_;
};

}  // namespace penumbra
