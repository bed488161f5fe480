// One light-pass sample: a pencil from a luminaire's centre over one cell of directions,
// traced through everything it meets (ALGORITHM.md 3, steps 3-6), its deposits collected in
// a splat list, and the illumination events it found reported (ALGORITHM.md 4).
#pragma once

#include <vector>

#include "core/rng.h"
#include "core/stats.h"
#include "geometry/traceable_scene.h"
#include "lightpass/light_pass.h"
#include "lightpass/pencil.h"
#include "lightpass/splat_list.h"
#include "lightpass/spot_diagram.h"

namespace penumbra {

// What one row of cells counted; rows are summed in order afterwards.
struct Tally {
    RayCounts rays;
    std::vector<uint64_t> by_surface;
    uint64_t shadow_splats = 0, caustic_splats = 0, diffuse_splats = 0;
    uint64_t edge_events = 0, convergence_events = 0;
    uint64_t refined_cells = 0, accepted_cells = 0;
    Rgb caustic_power{0.0}, diffuse_power{0.0};
    std::vector<SpotSample> spots;
};

struct SampleOutcome {
    bool convergence = false;  // a caustic wavefront converged onto a diffuse surface
    bool hit = false;          // the axial ray met a surface
    bool shadow = false;       // it deposited negative power (or occluded line power)
    bool caustic = false;      // it deposited light through mirrors or glass
    // Counts of what `list` holds, added to the tally only if the sample is accepted.
    uint64_t shadow_splats = 0, caustic_splats = 0, diffuse_splats = 0;
    Rgb caustic_power{0.0}, diffuse_power{0.0};
};

// The sequence of surfaces an exact ray from the luminaire's centre meets (its shadow line,
// then the strongest branch of any specular chain), summed up for comparing neighbours:
// an edge event (ALGORITHM.md 4) is two rays of one cell with different sequences.
struct PathSummary {
    uint64_t hash = 0;
    // Crosses more than one surface or goes on through mirrors or glass: only then is a
    // difference a shadow or caustic boundary, not one between two plainly lit surfaces.
    bool layered = false;
    bool specular = false;  // goes on through mirrors or glass
};

// What the cheap look before sampling found at a cell's centre.
struct Probe {
    PathSummary centre;
    bool focus = false;  // its caustic wavefront converges onto a diffuse surface
    // The widest kernel the cell's pencil would deposit along its line, in texels (for a
    // caustic, shrunk by how much wider than `refine_texels` its confusion is: refinement
    // cannot narrow that).
    double kernel_texels = INFINITY;
    // The orientation of the pencil's footprint where the centre's specular branch ends on a
    // diffuse surface (+1 or -1; 0 for no such path). Neighbours on the same path with
    // opposite orientations straddle a fold of the caustic (its focus lies on the receiver).
    int orientation = 0;
};

class PencilTracer {
  public:
    PencilTracer(const TraceableScene& scene, const SidedMaps& sides,
                 const LightPassTargets& targets, const LightPassSettings& settings,
                 size_t light_index, double diffuse_rays, double shoot_probability);

    // The exact ray at the centre of the cell centred at (u, v) of extent (cu, cv), followed
    // through every crossing and along the strongest branch of any specular chain, with its
    // pencil's differentials.
    Probe probe(double u, double v, double cu, double cv, Tally& tally) const;
    // The same for a corner of the grid (shared by four cells), without differentials.
    PathSummary probe_corner(Vec3 dir, Tally& tally) const;

    // Traces the cell centred at (u, v) of extent (cu, cv); its kernels are `kernel_scale`
    // times the usual footprint (ALGORITHM.md 4: wider where refinement grades off).
    // `events` asks for convergence events to be reported. Deposits go to `list`.
    // `depth` is how many times the cell was refined.
    SampleOutcome trace(double u, double v, double cu, double cv, double kernel_scale, int depth,
                        int i, int j, bool events, Rng& rng, SplatList& list, Tally& tally) const;

    const SphereLuminaire& light() const { return light_; }

  private:
    struct Beam;
    struct Path;

    void shadow_line(const Vec3& axis, const Vec3& du, const Vec3& dv, Hit hit, Rgb power,
                     SampleOutcome& out, SplatList& list, Tally& tally) const;
    void scatter_specular(const Beam& beam, const Hit& hit, Rng& rng, SampleOutcome& out,
                          SplatList& list, Tally& tally) const;
    void advance(Beam& beam, Rng& rng, SampleOutcome& out, SplatList& list, Tally& tally) const;
    void shoot_diffuse(const Hit& hit, Vec3 n, const struct FootprintPair& origin, Rgb incoming,
                       Rgb rho, int bounce, int i, int j, Rng& rng, SampleOutcome& out,
                       SplatList& list, Tally& tally) const;
    void add(IlluminationMaps& maps, int map, const Hit& hit, Rgb power,
             const struct FootprintPair& fp, SplatList& list) const;
    // The surfaces an exact ray from the centre meets: its shadow line, then the strongest
    // branch of its specular chain. Edges show as differences between neighbours.
    // With `kernel_texels`, also the widest footprint of `pencil` along the line.
    std::vector<int> path_signature(Vec3 dir, Tally& tally, double* kernel_texels = nullptr,
                                    const Pencil& pencil = {}, bool* converging = nullptr,
                                    int* orientation = nullptr) const;

    const TraceableScene& scene_;
    const SidedMaps& sides_;
    const LightPassSettings& settings_;
    const SphereLuminaire& light_;
    size_t light_index_;
    double diffuse_rays_;
    double shoot_probability_;        // of a first diffuse hit shooting an interreflection ray
    std::vector<double> texel_size_;  // per map
    IlluminationMaps* occluded_ = nullptr;
    IlluminationMaps* unoccluded_ = nullptr;
    IlluminationMaps* indirect_ = nullptr;
};

}  // namespace penumbra
