// The light pass (ALGORITHM.md 3): pencils shot from each luminaire's centre over a
// stratified grid of directions.
//  - Shadows: at the first surface an axial ray meets, its line continues through as a
//    shadow ray, and every further surface it crosses on a lit side receives the cell's power
//    negated (the part of the analytic direct term that cannot arrive), splatted with the
//    larger of the pencil footprint and the superquadric of confusion.
//  - Caustics: from the first hit and every later specular hit the pencil reflects and
//    refracts (Fresnel split, total internal reflection, tint), its paraxial rays carried as
//    ray differentials, plus a second pair started with the luminaire's angular radius at the
//    first specular hit (the confusion of caustics); where it reaches a diffuse surface it
//    splats +power with the larger footprint.
//  - Interreflection: diffuse hits shoot cosine-distributed rays carrying reflectance times
//    power, splatted at their next diffuse hit with a kernel from the ray's solid angle and
//    distance; Russian roulette ends the chains.
#pragma once

#include <cstdint>
#include <vector>

#include "core/progress.h"
#include "core/stats.h"
#include "geometry/traceable_scene.h"
#include "lightpass/spot_diagram.h"
#include "maps/illumination_map.h"
#include "maps/sided_maps.h"
#include "scene/scene.h"

namespace penumbra {

struct LightPassSettings {
    int64_t light_rays = 1 << 20;  // pencils per luminaire on the initial grid
    SplatKernel kernel = SplatKernel::Elliptical;
    ShadowForm form = ShadowForm::Ratio;
    bool confusion = true;         // widen by the luminaire's cone (off: point source)
    double footprint_sigma = 0.6;  // kernel sigma in units of the cell spacing on the receiver
    // Jitter each pencil within its cell. Off, the pencils form a lattice and Gaussians of
    // sigma 0.6 spacing sum to a field flat to ~1e-3; jittered, the sum carries ~10% noise
    // at half the sampling frequency, which the negative form shows in full in an umbra.
    bool jitter = false;
    int max_crossings = 64;    // surfaces one shadow line may cross
    int max_specular = 12;     // specular events along one caustic path
    double min_weight = 1e-3;  // caustic branches carrying less of the cell are dropped
    int bounces = 3;           // diffuse interreflection depth (0 = none)
    // Expected number of neighbouring diffuse rays inside one interreflection kernel: larger
    // is smoother and blurrier (density estimation's bandwidth).
    double diffuse_overlap = 256;
    // About this many interreflection rays are shot per luminaire and bounce: cells shoot
    // with the probability that gives it (carrying power / probability). The noise of the
    // interreflection is set by `diffuse_overlap`, not by the ray count; fewer rays mean
    // wider kernels on coarser map levels, and each splat costs a few hundred texel writes.
    int64_t diffuse_rays = 1 << 19;
    bool caustics = true;
    // Adaptive sampling on illumination events (ALGORITHM.md 4): a cell whose paraxial rays
    // meet other surfaces, or whose caustic wavefront converges (cross-section shrinking below
    // `convergence_ratio` over its last segment), is split into four, down to `max_refine`
    // levels or until its kernels are about `refine_texels` texels. Kernels widen back to the
    // initial grid's over `refine_grading` cells around it, or over `shadow_grading` cells around a
    // shadow edge in the ratio form, whose O / U cancels the unevenness of mixed widths.
    bool adaptive = true;
    int max_refine = 3;
    double convergence_ratio = 0.5;
    double refine_grading = 8;
    double shadow_grading = 3;
    // One texel is about half a pixel at the default map resolution. Kernels narrower than
    // a texel still sharpen what the texels show (the two blurs add): at 0.5 the square
    // shadow's error fell from 0.016 to 0.004 and the ring caustic's from 0.031 to 0.026,
    // for 1.3-2x the light pass's time on the demo scenes.
    double refine_texels = 1;
    // Refine at the folds of caustics too: where neighbouring cells' pencils reach the same
    // receiver by the same path with opposite orientations, the caustic surface crosses it.
    bool refine_focus = true;
    // The feeler pass: one ray per `feeler_block` x `feeler_block` cells; only blocks where
    // it or a neighbour met geometry are sampled in full.
    bool feeler = true;
    int feeler_block = 8;
    bool record_spots = false;  // keep the samples for the spot diagram
    int threads = 0;
    uint64_t seed = 1;
};

struct LightPassResult {
    RayCounts rays;
    uint64_t shadow_splats = 0;
    uint64_t caustic_splats = 0;
    uint64_t diffuse_splats = 0;
    // Illumination events (ALGORITHM.md 4) met along the way: a paraxial ray left the surface
    // its axial ray hit (or missed), or a caustic wavefront converged.
    uint64_t edge_events = 0;
    uint64_t convergence_events = 0;
    int64_t cells = 0;          // cells of the initial grids
    int64_t skipped_cells = 0;  // left out because the feeler pass saw nothing near them
    int64_t refined_cells = 0;  // split on an event
    int64_t samples = 0;        // accepted samples (cells whose deposits were applied)
    Rgb caustic_power{0.0};     // deposited by pencils that went through specular surfaces
    Rgb diffuse_power{0.0};     // deposited by interreflection rays
    // Shadow rays (line segments) that reached each scene surface.
    std::vector<uint64_t> shadow_rays_by_surface;
    std::vector<std::vector<SpotSample>> spots;  // per luminaire, if record_spots
    double seconds = 0;
};

// Where the light pass writes. In the paper's form `occluded` has one set, which also takes
// the caustic and interreflected light (`indirect` may be the same set). In the ratio form,
// `occluded` and `unoccluded` hold one set per luminaire and `indirect` is its own set.
struct LightPassTargets {
    std::vector<IlluminationMaps*> occluded;
    std::vector<IlluminationMaps*> unoccluded;
    IlluminationMaps* indirect = nullptr;
};

LightPassResult run_light_pass(const TraceableScene& scene, const SidedMaps& sides,
                               const LightPassTargets& targets, const LightPassSettings& settings,
                               const ProgressFn& progress);

}  // namespace penumbra
