// The light pass (ALGORITHM.md 3): pencils shot from each luminaire's centre over a
// stratified grid of directions, refined where the probes find illumination events.
//  - Shadows: at the first surface an axial ray meets, its line continues through as a
//    shadow ray, and every further surface it crosses on a lit side receives the cell's power
//    (the part of the analytic direct term that cannot arrive): negated in the paper's form,
//    into the occluded map O in the ratio form, splatted with the pencil footprint convolved
//    with the superquadric of confusion. In the ratio form every crossing also deposits into
//    the unoccluded map U with the pencil footprint alone.
//  - Caustics: from the first hit and every later specular hit the pencil reflects and
//    refracts (Fresnel split, total internal reflection, tint), its paraxial rays carried as
//    ray differentials, plus a second pair started with the luminaire's angular radius at the
//    first specular hit (the confusion of caustics); where it reaches a diffuse surface it
//    splats +power with the two footprints convolved.
//  - Interreflection: diffuse hits shoot cosine-distributed rays carrying reflectance times
//    power, splatted at their next diffuse hit with a kernel from the ray's solid angle and
//    distance; Russian roulette ends the chains.
#pragma once

#include <cstdint>
#include <memory>
#include <string_view>
#include <type_traits>
#include <vector>

#include "core/interrupt.h"
#include "core/progress.h"
#include "core/stats.h"
#include "geometry/traceable_scene.h"
#include "lightpass/spot_diagram.h"
#include "maps/illumination_map.h"
#include "maps/map_sets.h"
#include "maps/wall_tiles.h"
#include "scene/scene.h"

namespace penumbra {

// The light pass's internal tunings: not user options (those are RenderSettings, declared in
// scene/options.h). Each value's reason stands beside it; only tests and the adaptive study
// change them.
struct LightPassTuning {
    // Kernel sigma in units of the cell spacing on the receiver. Gaussians of 0.6 spacing, cut
    // at 3 sigma as splat.h cuts them, sum to a field that ripples with the lattice: a flat
    // mirror's caustic (near-point luminaire, 2^18 light rays, no refinement) read RMS 0.38%
    // about the image source's exact irradiance, against 1.4% at 0.5 and 0.055% at 0.8.
    double footprint_sigma = 0.6;
    int max_crossings = 64;  // surfaces one shadow line may cross
    // The shadow line's apex on a solid occluder (ALGORITHM.md 3.6): the chord's midpoint,
    // hardened at contacts (pencil_tracer.cpp); off, the last crossing (the exit), the rule
    // before issue 12, kept for measuring the two against each other.
    bool chord_midpoint = true;
    // The confusion disc's exact shape (Splat::perspective): the luminaire seen through the
    // apex, a cone's section weighed by the sheet's falloff, instead of the first-order
    // ellipse about the line's hit. It takes the wide penumbrae of the exactness family from
    // 0.90-0.96% to 0.74-0.78% L1 (tests/exactness_test.cpp), and with the shadow kernels'
    // floor (splat.cpp, kShadowMinorSigma) the shadow windows of plate1b-r025, r050 and r100
    // against path-traced references at 512 x 512 from relMSE 9.6e-4, 1.76e-3 and 7.9e-3 to
    // 8.4e-4, 9.5e-4 and 2.2e-3. But off by default: the ellipse's bias had held O / U above
    // 1 in umbrae, and without it what is left of the maps' unevenness shows there.
    // plate4-band's umbra inside its ring, direct light only at 256 x 256, read MAE 3.1e-3
    // against a path-traced 7.4e-4, in faint stripes. Part of it (to 2.4e-3) is the fold at
    // the wall's foot, whose mirror images complete a uniform field only for a kernel
    // symmetric about the fold; the box's umbra rises from 0.66% to 0.82% and the thin
    // disc's from 0.29% to 0.47%. With it on, the shadow lines are the centre's alone: the
    // pieces (shadow_pieces) are laid as first-order discs.
    bool disc_perspective = false;
    // Caustics of area luminaires (the option caustic_pieces): the luminaire's disc goes
    // through the specular chain as four pieces where some piece's centroid lands further
    // than this many of the disc's smaller radius from where the first-order map puts it
    // (pencil_tracer.cpp, scatter_pieces and bent).
    double piece_bend = 0.02;
    // Shadows of wide luminaires (the option shadow_pieces): each shadow line's O goes as four
    // parallel lines from the pieces' centroids on the luminaire's cross-section, each with its
    // own chord and a quarter of the disc (pencil_tracer.cpp, PencilTracer::ShadowPiece).
    // Weighed in by the luminaire's half-angle at the line's apex: none below a sine of
    // `shadow_pieces_from`, all above `shadow_pieces_full`, smoothly between.
    double shadow_pieces_from = 0.06, shadow_pieces_full = 0.09;
    // ... and by the disc's width: none where its minor semi-axis is under this many of the
    // initial grid's pencil spacings, all from twice that. O / U cancels the pencils' lattice
    // only where O's deposits land where U's do; a piece's land elsewhere, so its disc must
    // be wide enough to smooth the lattice itself.
    double shadow_pieces_narrow = 1;
    double min_weight = 1e-3;  // caustic branches carrying less of the cell are dropped
    // Caustic branches that their mirrors and glass fan out to more than branch_spread times the
    // pencil's width at the luminaire, and more than branch_confusion times the luminaire's
    // image through them, along either axis of the cell, are traced again as up to
    // max_branch_split x max_branch_split sub-pencils (pencil_tracer.cpp, split_branch; 1:
    // never). The ball lens of tests/caustic_profile_test.cpp (point luminaire, 2^18 light
    // rays) goes from caustic L1 0.0105 and ring RMS 0.0196 to 0.0061 and 0.0094. What it
    // costs, in texel writes of the light pass at 2^18 light rays: room-spheres 1.13x, the demo
    // 1.10x, plate4-band 1.01x, plate5-crystal none. Against branch_confusion 1 and up to 8 x 8
    // (1.73x on room-spheres, 1.57x on the demo) the lens loses nothing: 0.0060 and 0.0098.
    double branch_spread = 3;
    double branch_confusion = 2;
    int max_branch_split = 4;
    // Wide discs merged (the option disc_merge; disc_merger.cpp, DiscMerger): a
    // deposit may join another whose disc's minor semi-axis rho is at least
    // `merge_dominance` times its footprint's larger sigma, if it lies within
    // `merge_spread` rho of that one's point and its disc's second moments differ from that
    // one's by at most `merge_disc_change` of theirs (Frobenius norms).
    double merge_dominance = 4, merge_spread = 0.125, merge_disc_change = 0.25;
    // Caustic pieces whose disc is this many footprint sigmas across take their run's turn
    // (pencil_tracer.cpp, shares_turn), so that they can merge.
    double merge_share_ratio = 32;
    bool merge_shadows = true;  // shadow lines' O discs merge too (the ratio form)
    // Pieces merge where their windows (unit vectors in their discs' coordinates) lie within
    // this of the group's first: a shadow piece's window turns smoothly from line to line.
    double merge_window_change = 0.05;
    // The first sweep walks each source's grid in blocks of merge_block x merge_block cells
    // (a band of merge_block rows to a thread), so that a group takes neighbours across rows
    // as well as along them; 1 walks it row by row. The merger keeps merge_open_groups groups
    // open, laying the one joined longest ago when it needs room (disc_merger.cpp).
    int merge_block = 8;
    int merge_open_groups = 128;
    // Expected number of neighbouring diffuse rays inside one interreflection kernel: larger
    // is smoother and blurrier (density estimation's bandwidth).
    double diffuse_overlap = 256;
    // About this many interreflection rays are shot per luminaire and bounce: cells shoot
    // with the probability that gives it (carrying power / probability). The noise of the
    // interreflection is set by `diffuse_overlap`, not by the ray count; fewer rays mean
    // wider kernels on coarser map levels, and each splat costs a few hundred texel writes.
    int64_t diffuse_rays = 1 << 19;
    // Adaptive sampling on illumination events (ALGORITHM.md 4): a cell whose paraxial rays
    // meet other surfaces is split into four, down to max_refine levels or until its kernels
    // are about refine_texels texels (both options). Kernels widen back to the initial
    // grid's over `refine_grading` cells around it, or over `shadow_grading` cells around a
    // shadow edge in the ratio form, whose O / U cancels the unevenness of mixed widths.
    double refine_grading = 8;
    double shadow_grading = 3;
    // Shadow edges under a confusion disc (light_pass.cpp, mark_edges; the disc's sigma in
    // texels is measured at the cell and its four neighbours, in units of refine_texels).
    // - Behind an occluder the deposit is the disc convolved with the pencil's kernel,
    //   representable at any pencil width once the disc's sigma is refine_texels. Up to
    //   `sharp_confusion`, the pencil's own blur still widens the penumbra, so such an edge
    //   refines on until its kernels are `shadow_refine` of refine_texels. Wider discs do not
    //   need it, and there each refined child splats the whole disc: refining them too took
    //   the thin rod from 2.07% to 1.01% L1 but the light pass of the demo and of
    //   room-spheres from 10 and 57 s to 18 and 91 s. Beside such an edge the cells split
    //   their shadow lines instead (`split_edges`), which took the rod to 0.62%.
    // - O / U cancels mixed kernel widths only where O's kernels are U's: from a disc sigma of
    //   `gradual_confusion` it smooths O and not U, so the edge widens back over
    //   refine_grading. With the grading of 3 cells the exactness family's L1 was 0.72-1.71%
    //   (the rod aside); now it is 0.39-1.63% (tests/exactness_test.cpp).
    double shadow_refine = 0.5;
    double sharp_confusion = 4;
    double gradual_confusion = 2;
    // A caustic wavefront whose cross-section shrinks below this ratio over its last segment
    // converges (counted as a convergence event; it no longer triggers refinement).
    double convergence_ratio = 0.5;
    // Refine at the folds of caustics too: where neighbouring cells' pencils reach the same
    // receiver by the same path with opposite orientations, the caustic surface crosses it.
    bool refine_focus = true;
    // Ratio form: U's deposits only where a lookup beside O's can read them (PencilTracer's
    // Sweep); elsewhere U is never read. Off, U holds every unoccluded line (for tests that
    // weigh U's power).
    bool unoccluded_near_shadows = true;
    // Cells beside a shadow edge under a disc wider than `sharp_confusion` put into O the
    // share of four jittered lines across the cell that are occluded, not the centre line's
    // all or nothing (PencilTracer::split_shadow): along a rod whose shadow lines lie on a
    // row or a column of the grid, every column (row) hit it or missed it in step, and the
    // shadow carried the wrong weight all along it.
    bool split_edges = true;
    // A pass cut short by its deadline still runs the second sweep over the rows the first one
    // did, whatever the deadline, so that its partial image has its shadows. Off where such a
    // pass is thrown away (the later rounds of --time-limit), the second sweep is skipped after
    // a cut first sweep and stops at the deadline too, making the pass incomplete.
    bool finish_cut_short = true;
};

// The light pass's counters, one row each: type, member, figure name in the statistics ("" = not
// reported), and what it counts. LightPassCounts sums them with += and lists the figures.
// clang-format off
#define PENUMBRA_LIGHT_PASS_COUNTERS(X)                                                        \
    X(uint64_t, cells, "light_pass_cells", "cells of the initial grids")                       \
    X(uint64_t, shadow_splats, "shadow_splats", "splats of shadow lines (O and U)")             \
    X(uint64_t, unoccluded_skipped, "unoccluded_skipped", "U splats no lookup beside O reads")  \
    X(uint64_t, caustic_splats, "caustic_splats", "splats of light through mirrors and glass") \
    X(uint64_t, diffuse_splats, "diffuse_splats", "splats of interreflection rays")            \
    X(uint64_t, samples, "light_pass_samples", "samples traced (cells and refined children)") \
    X(uint64_t, refined_cells, "refined_cells", "cells split on an event")                     \
    X(uint64_t, split_shadows, "split_shadows", "samples whose O share four lines weighed")   \
    X(uint64_t, caustic_pieces, "caustic_pieces", "pencils whose luminaire disc went through " \
      "the glass or mirrors in four pieces")                                                   \
    X(uint64_t, caustic_cones, "caustic_cones", "caustic deposits laid as the luminaire's "    \
      "exact cone from a mirror")                                                              \
    X(uint64_t, shadow_pieces, "shadow_pieces", "O splats of shadow lines from a piece of the " \
      "luminaire")                                                                             \
    X(uint64_t, split_branches, "split_branches", "caustic branches traced again as "        \
      "sub-pencils, spread too wide by their mirrors and glass")                                \
    X(uint64_t, caustic_merged, "caustic_merged", "caustic deposits laid merged with others")  \
    X(uint64_t, merged_discs, "merged_discs", "splats that laid merged caustic deposits")      \
    X(uint64_t, shadow_merged, "shadow_merged", "O deposits of shadow lines laid merged")      \
    X(uint64_t, merged_shadow_discs, "merged_shadow_discs", "splats that laid merged O "      \
      "deposits")                                                                              \
    X(uint64_t, sealed_luminaires, "sealed_luminaires", "luminaires sealed in mirrors or "   \
      "glass (Emitter::sealed): no shadow lines, no analytic term")                           \
    X(uint64_t, skipped_cells, "feeler_skipped_cells", "cells the feeler pass found empty")    \
    X(uint64_t, edge_events, "edge_events", "cells whose corner rays met other surfaces")      \
    X(uint64_t, convergence_events, "convergence_events", "caustic wavefronts converging")     \
    X(Rgb, caustic_power, "", "power deposited through mirrors and glass")                    \
    X(Rgb, diffuse_power, "", "power deposited by interreflection rays")
// clang-format on

struct LightPassCounts {
#define PENUMBRA_COUNTER_MEMBER(type, name, figure, what) type name{};
    PENUMBRA_LIGHT_PASS_COUNTERS(PENUMBRA_COUNTER_MEMBER)
#undef PENUMBRA_COUNTER_MEMBER

    LightPassCounts& operator+=(const LightPassCounts& o) {
#define PENUMBRA_COUNTER_ADD(type, name, figure, what) name += o.name;
        PENUMBRA_LIGHT_PASS_COUNTERS(PENUMBRA_COUNTER_ADD)
#undef PENUMBRA_COUNTER_ADD
        return *this;
    }
    // f(name, value) for every reported counter, in the rows' order.
    template <typename F>
    void for_each_figure(F&& f) const {
#define PENUMBRA_COUNTER_FIGURE(type, name, figure, what) \
    if constexpr (std::is_arithmetic_v<type>)             \
        if (std::string_view(figure).size()) f(figure, double(name));
        PENUMBRA_LIGHT_PASS_COUNTERS(PENUMBRA_COUNTER_FIGURE)
#undef PENUMBRA_COUNTER_FIGURE
    }
};

struct LightPassResult {
    // Tiles of the maps where walls were found; null if none were looked for.
    std::shared_ptr<const WallTiles> wall_tiles;
    RayCounts rays;
    LightPassCounts counts;
    // Shadow rays (line segments) that reached each scene surface.
    std::vector<uint64_t> shadow_rays_by_surface;
    std::vector<std::vector<SpotSample>> spots;  // per luminaire, with RenderSettings::keep_spots
    // Rows of direction cells over all luminaires, and those skipped because the deadline
    // expired first (0 for a complete light pass).
    int64_t rows_total = 0;
    int64_t rows_skipped = 0;
    double seconds = 0;       // the whole pass, the fold included
    double fold_seconds = 0;  // folding the map pyramids for the eye pass (MapSets::fold)
    bool complete() const { return rows_skipped == 0; }
};

// The direction grid has nu rows of 2 nu cells with nu <= kMaxGridRows, so 2 nu is an int.
constexpr int kMaxGridRows = 1 << 29;
// Cells of one luminaire's initial grid for `light_rays` pencils, and an estimate of the bytes
// of per-cell state the light pass keeps for it (checked against the memory limit first).
int64_t light_pass_cells(int64_t light_rays);
double light_pass_grid_bytes(int64_t light_rays, bool record_spots);

// Fills `maps` (their form must be options.shadow_form) from every luminaire of `scene`. Uses
// the two-pass options of `options` (light_rays, kernel, confusion, caustics, bounces,
// adaptive, max_refine, refine_texels, feeler, feeler_block), its threads and seed, and
// keep_spots. Rows of directions not started when `deadline` expires (a time limit or a stop
// request) are skipped, and counted in rows_skipped.
LightPassResult run_light_pass(const TraceableScene& scene, MapSets& maps,
                               const RenderSettings& options, const LightPassTuning& tuning,
                               const ProgressFn& progress, const Deadline& deadline = {});

}  // namespace penumbra
