// The light pass (ALGORITHM.md 3): pencils shot from each luminaire's centre over a
// stratified grid of directions. At the first surface an axial ray meets, its line continues
// through as a shadow ray, and every further surface it crosses on a lit side receives the
// cell's power negated (the part of the analytic direct term that cannot arrive), splatted
// with the larger of the pencil footprint and the superquadric of confusion.
#pragma once

#include <cstdint>
#include <vector>

#include "core/stats.h"
#include "geometry/traceable_scene.h"
#include "maps/sided_maps.h"
#include "render/progressive.h"
#include "scene/scene.h"

namespace penumbra {

struct LightPassSettings {
    int64_t light_rays = 1 << 20;  // pencils per luminaire
    SplatKernel kernel = SplatKernel::Elliptical;
    ShadowForm form = ShadowForm::Negative;
    bool confusion = true;        // widen shadows by the luminaire's cone (off: point source)
    double footprint_sigma = 0.6; // kernel sigma in units of the cell spacing on the receiver
    // Jitter each pencil within its cell. Off, the pencils form a lattice and Gaussians of
    // sigma 0.6 spacing sum to a field flat to ~1e-3; jittered, the sum carries ~10% noise
    // at half the sampling frequency, which the negative form shows in full in an umbra.
    bool jitter = false;
    int max_crossings = 64;       // surfaces one shadow line may cross
    int threads = 0;
    uint64_t seed = 1;
};

struct LightPassResult {
    RayCounts rays;
    uint64_t shadow_splats = 0;
    int64_t cells = 0;
    // Shadow rays (line segments) that reached each scene surface, and the negative deposits.
    std::vector<uint64_t> shadow_rays_by_surface;
    double seconds = 0;
};

// Deposits into `occluded` (and, in the ratio form, `unoccluded`, one map set per luminaire
// in both cases for the ratio form; for the negative form `occluded` has one set).
LightPassResult run_light_pass(const TraceableScene& scene, const SidedMaps& sides,
                               std::vector<IlluminationMaps*> occluded,
                               std::vector<IlluminationMaps*> unoccluded,
                               const LightPassSettings& settings, const ProgressFn& progress);

}  // namespace penumbra
