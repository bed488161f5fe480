// The reference integrator (--method path): an unbiased path tracer with next-event
// estimation over the cone each spherical luminaire subtends, combined with BSDF sampling by
// multiple importance sampling (power heuristic), and Russian roulette. It is the ground
// truth every two-pass result is checked against, and the "gathering" baseline the paper
// compares with, so it counts its shadow rays.
#pragma once

#include "core/rng.h"
#include "core/stats.h"
#include "geometry/traceable_scene.h"

namespace penumbra {

struct PathSettings {
    int max_depth = 8;       // scattering events per path
    int roulette_depth = 3;  // Russian roulette starts after this many events
};

// Radiance arriving along `ray`. If `shadow_by_surface` is given, each shadow ray is also
// counted against the surface it was cast from.
Rgb trace_path(const TraceableScene& scene, const Ray& ray, Rng& rng, const PathSettings& s,
               RayCounts& counts, uint64_t* shadow_by_surface = nullptr);

}  // namespace penumbra
