// One light-pass sample: a pencil from a luminaire's centre over one cell of directions,
// traced through everything it meets (ALGORITHM.md 3, steps 3-6), its deposits collected in
// a splat list; and the probes that look for illumination events first (ALGORITHM.md 4).
#pragma once

#include <optional>
#include <vector>

#include "core/rng.h"
#include "core/stats.h"
#include "geometry/traceable_scene.h"
#include "lightpass/light_pass.h"
#include "lightpass/pencil.h"
#include "lightpass/splat_list.h"
#include "lightpass/spot_diagram.h"

namespace penumbra {

// Specular events followed along one caustic path, by the light pass and its probes alike.
// A chain of a dozen mirrors and glass crossings carries little light; 12 covers the crystal
// and band scenes' paths with room to spare.
inline constexpr int kMaxSpecularEvents = 12;

// What one row of cells counted; rows are summed in order afterwards.
struct Tally {
    RayCounts rays;
    LightPassCounts counts;
    std::vector<uint64_t> by_surface;  // shadow-line segments ending on each surface
    std::vector<SpotSample> spots;

    explicit Tally(size_t surfaces = 0) : by_surface(surfaces, 0) {}
    Tally& operator+=(const Tally& o);
};

// What one sample found, for its spot in the diagram.
struct SampleOutcome {
    bool hit = false;      // the axial ray met a surface
    bool shadow = false;   // it deposited negative power (or occluded line power)
    bool caustic = false;  // it deposited light through mirrors or glass
};

// One cell to sample: centred at (u, v) with extent (cu, cv), its kernels `kernel_scale` times
// the usual footprint (ALGORITHM.md 4: wider where refinement grades off), refined `depth`
// times. An initial cell also gives its grid position, which stratifies the first diffuse
// bounce over blocks of neighbouring cells.
struct CellSample {
    double u = 0, v = 0, cu = 1, cv = 1;
    double kernel_scale = 1;
    int depth = 0;
    struct Position {
        int i, j;
    };
    std::optional<Position> initial;
    bool report_convergence = false;  // count converging caustic wavefronts
    // Beside a shadow edge: the shadow line's deposits come from four jittered lines across
    // the cell (PencilTracer::split_shadow), not from its centre line. `stream` keys the
    // cell's random numbers.
    bool split_shadow = false;
    uint64_t stream = 0;
    // The turn its run of cells along the row shares for their caustic pieces' windows, in
    // quarter turns (pencil_tracer.cpp, shares_turn): pieces that face alike can be merged
    // (DiscMerger). Negative: every pencil's own, drawn from its direction.
    double turn = -1;
};

// The turn of the caustic pieces' windows of a pencil along d, in quarter turns: drawn from
// the direction's bits (pencil_tracer.cpp, piece_windows).
double piece_turn(Vec3 d);

// The surfaces an exact ray from the luminaire's centre meets (its shadow line, then the
// strongest branch of any specular chain), summed up for comparing neighbours: an edge event
// (ALGORITHM.md 4) is two rays of one cell with different sequences.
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
    // caustic, shrunk by how much wider than refine_texels its confusion is: refinement
    // cannot narrow that); infinite where it crosses no mapped side.
    double kernel_texels = INFINITY;
    // The widest confusion disc behind an occluder along its line, as a sigma in texels (0
    // for none): where it is wide, O's kernels are wider than U's and O / U no longer
    // cancels the unevenness of mixed kernel widths (light_pass.h, shadow_grading).
    double confusion_texels = 0;
    // The orientation of the pencil's footprint where the centre's specular branch ends on a
    // diffuse surface (+1 or -1; 0 for no such path). Neighbours on the same path with
    // opposite orientations straddle a fold of the caustic (its focus lies on the receiver).
    int orientation = 0;
};

// Where one grid of pencils starts and what it carries: a sphere luminaire's centre, or one
// patch of a planar luminaire (light_pass.cpp, pencil_sources; ALGORITHM.md 3.6 and the
// paper's slices of a polygonal source). Its confusion is what the luminaire, or the patch,
// looks like from an occluder point: a sphere's cone, or the uniform ellipse with the patch's
// second moments (exact for a disc, the nearest ellipse for a parallelogram or triangle).
struct PencilSource {
    Vec3 origin;
    Rgb power{0.0};  // emitted by this source in all
    bool lambertian = false;
    Vec3 normal{0, 0, 1};  // the emitting face (lambertian)
    bool two_sided = false;
    double radius = 0;      // sphere
    Vec3 patch_a, patch_b;  // lambertian: the patch's ellipse, semi-axis vectors in its plane
    uint64_t key = 0;       // the sampling streams' key: differs between the sources
    // Its luminaire is sealed in mirrors or glass (Emitter::sealed): it has no direct light to
    // shadow, so its lines lay no shadow deposits (no O, no U).
    bool sealed = false;
    // How much wider the luminaire's confusion is than this source's: the patches a side.
    // A caustic refines until the pencil's kernel is below the luminaire's, not the patch's,
    // confusion: the patches' deposits sum to the luminaire's image, and only the sum is
    // seen. Shadow edges keep the patch's own disc: O / U cancels mixed widths patch by
    // patch (light_pass.h).
    double confusion_scale = 1;

    // Power of the direction cell of extent (cu, cv) of the equal-area sphere grid whose
    // centre is `axis` (its solid angle is 4 pi cu cv).
    Rgb cell_power(Vec3 axis, double cu, double cv) const {
        if (!lambertian) return power * (cu * cv);
        double c = dot(axis, normal);
        if (two_sided) return power * (2 * std::abs(c) * cu * cv);
        return c > 0 ? power * (4 * c * cu * cv) : Rgb(0.0);
    }
    bool emits(Vec3 axis) const { return !lambertian || two_sided || dot(axis, normal) > 0; }
    // The confusion disc on the plane with normal n of a receiver `tau` behind `apex` along
    // `axis`: the source seen through the apex (pencil.h, confusion_disc).
    struct FootprintPair disc(Vec3 apex, Vec3 axis, Vec3 n, double tau) const;
    // A sphere's half-angle seen from p, as its sine (1 from inside it).
    double sin_half_angle(Vec3 p) const {
        return std::min(1.0, radius / std::max(length(p - origin), radius));
    }
    // The same source's angular extent seen from p across direction d, as one-sigma direction
    // differentials (the confusion of caustics).
    std::array<Vec3, 2> cone_sigma(Vec3 p, Vec3 d) const;
};

// The sources of luminaire `e`: a sphere's centre, or `patches` x `patches` patches of a
// planar luminaire (0: the default, 3), fewer where that would make more than kMaxPatches
// (pencil_sources.cpp).
inline constexpr size_t kMaxPatches = 1024;
std::vector<PencilSource> pencil_sources(const Emitter& e, int patches);

// Which deposits trace() makes. The ratio form's U is read only where O is non-zero
// (EyePass::irradiance_at), so the light pass can sweep the grid twice (light_pass.cpp): first
// everything but U, marking where O's deposits can be read; then the shadow lines alone again,
// depositing into U only what can be read there.
enum class Sweep : uint8_t {
    All,         // every deposit
    Occluded,    // all but U's; O's deposits mark their ReadBox in the reach tiles
    Unoccluded,  // the shadow line's U deposits alone, those that reach a marked tile
};

class PencilTracer {
  public:
    // `grid` turns the direction grid's pole (light_pass.cpp, grid_frame). The pencils start
    // at `source`; their deposits go to luminaire `light_index`'s maps.
    PencilTracer(const TraceableScene& scene, MapSets& maps, const RenderSettings& options,
                 const LightPassTuning& tuning, size_t light_index, const PencilSource& source,
                 double diffuse_rays, double shoot_probability, const Frame& grid = Frame());

    // The exact ray at the centre of the cell centred at (u, v) of extent (cu, cv), followed
    // through every crossing and along the strongest branch of any specular chain, with its
    // pencil's differentials.
    Probe probe(double u, double v, double cu, double cv, Tally& tally) const;
    // The same for a corner of the grid (shared by four cells), without differentials.
    PathSummary probe_corner(Vec3 dir, Tally& tally) const;

    // Wide confusion discs of neighbouring pencils (caustics, shadow lines' O) laid as one (the
    // option disc_merge; argued in disc_merger.cpp above DiscMerger::offer). One merger serves
    // one band of the grid's rows, whose samples are traced in a fixed order on one thread
    // (light_pass.cpp), so what it merges does not depend on the threads. flush() lays what it
    // still holds; call it before the band's tallies are read.
    class DiscMerger {
      public:
        explicit DiscMerger(const PencilTracer& tracer) : tracer_(tracer) {}
        // Takes a deposit (its power, 1-sigma footprint fp and confusion disc, at hit
        // on map `map` whose side faces n) if it may join others; false: lay it as usual.
        // With `shadow`, the deposit is a shadow line's O (the occluded set), else a caustic.
        bool offer(int map, const Hit& hit, Vec3 n, Rgb power, const FootprintPair& fp,
                   const FootprintPair& disc, Tally& tally, bool shadow = false);
        void flush(Tally& tally);
        // The grid row of the cells traced next: O's deposits merge only along a row.
        void set_row(int row) { row_ = row; }

      private:
        struct Group {
            int map = -1;
            bool shadow = false;  // O's deposits, not caustics
            int row = -1;         // the grid row of its first deposit
            Hit hit;              // the first deposit's, where the merged one is laid from
            Vec3 n, s, t;
            double limit2 = 0;                 // how far from the first a deposit may join, squared
            double axx = 0, axy = 0, ayy = 0;  // the first disc's second moments
            double tolerance2 = 0;             // how far another disc's may differ, squared
            // Weighted sums: weight, offset from the first point, offset's and footprint's
            // second moments, and discs' second moments (all in the frame s, t).
            double w = 0, x = 0, y = 0, xx = 0, xy = 0, yy = 0, dxx = 0, dxy = 0, dyy = 0;
            Rgb power{0.0};
            // A group of pieces: their window (the same for all), the first piece's disc
            // vectors, and the weighted sums of theirs (a window is set in the disc's own
            // coordinates, so pieces merge by their vectors, not their second moments).
            bool piece = false;
            double window_x = 0, window_y = 0;
            Vec3 ea, eb, sa, sb;
            double swx = 0, swy = 0;   // the windows' weighted sum
            uint64_t last_joined = 0;  // the offer() that last joined it (its age)
        };
        void lay(const Group& g, Tally& tally) const;
        const PencilTracer& tracer_;
        std::vector<Group> open_;
        uint64_t offers_ = 0;
        int row_ = -1;
    };

    // Traces one cell; its deposits go to `list` (and, with a merger, the caustic discs it
    // takes), its rays and counts to `tally`.
    SampleOutcome trace(const CellSample& cell, Rng& rng, SplatList& list, Tally& tally,
                        DiscMerger* merger = nullptr) const;

    const PencilSource& source() const { return source_; }
    // Where deposits found walls is marked there; null: walls are not looked for.
    void set_wall_tiles(WallTiles* tiles) { wall_tiles_ = tiles; }
    // The deposits trace() makes, and the tiles of where O's deposits can be read (marked in
    // the Occluded sweep, read in the Unoccluded one; unused in All).
    void set_sweep(Sweep sweep, MapTiles* reach) {
        sweep_ = sweep;
        reach_ = reach;
    }
    Sweep sweep() const { return sweep_; }
    // The direction at (u, v) of the luminaire's grid.
    Vec3 direction(double u, double v) const { return grid_.to_world(sphere_direction(u, v)); }

  private:
    struct Beam;
    struct Sink;
    struct Chord;
    // A shadow line's apex on `chord` for a receiver point p (ALGORITHM.md 3.6; the rule is
    // argued in pencil_tracer.cpp), and the distance tau from it to p.
    struct Apex {
        Vec3 p;
        double tau;
    };
    Apex apex_on(const Chord& chord, Vec3 p) const;
    // The confusion disc behind that apex on the plane with normal n.
    struct FootprintPair confusion_at(const Apex& apex, Vec3 axis, Vec3 n) const;
    class PathHasher;
    struct BranchProbe;
    // The reach of a deposit's kernel in world units (pencil_tracer.cpp).
    static double kernel_reach(const FootprintPair& fp, const FootprintPair* disc);

    // A shadow line's deposits at one crossing (pencil_tracer.cpp).
    struct LineDeposit;
    // Where a shadow line starts when a wide luminaire's shadow goes in pieces
    // (pencil_tracer.cpp); null: the centre's line alone.
    struct ShadowPiece;
    // Deposits along the shadow line from the first hit on: made, or with `gathered` kept
    // there unmade, every crossing (a split cell's lines, weighed by split_shadow).
    void shadow_line(const Vec3& axis, const Vec3& du, const Vec3& dv, Hit hit, Rgb power,
                     Sink& sink, std::vector<LineDeposit>* gathered = nullptr,
                     const ShadowPiece* piece = nullptr) const;
    // The shadow line of a cell beside a shadow edge, its share of O from four jittered
    // lines (pencil_tracer.cpp).
    void split_shadow(const CellSample& cell, Vec3 axis, const Vec3& du, const Vec3& dv,
                      const Hit& hit, Rgb power, Sink& sink,
                      const ShadowPiece* piece = nullptr) const;
    // The cell's shadow, its lines split (split_shadow) or not, from the centre alone or in
    // pieces (shadow_pieces).
    void shadow(const CellSample& cell, Vec3 axis, const Vec3& du, const Vec3& dv, const Hit& hit,
                Rgb power, Sink& sink) const;
    // What the pieces take of a deposit's O (0 to 1; pencil_tracer.cpp).
    double piece_weight(const LineDeposit& d) const;
    void set_disc(LineDeposit& d, const struct FootprintPair& disc) const;
    void set_window(LineDeposit& d, Vec3 axis) const;
    bool unread(const LineDeposit& d, Sink& sink) const;
    bool apart(const LineDeposit& d, Vec3 q, Tally& tally) const;
    void make_deposits(const LineDeposit& d, Sink& sink) const;
    Beam first_beam(const Pencil& pencil, const Ray& ray, const Hit& hit, Rgb power, double kernel,
                    const CellSample& cell) const;
    bool split_branch(const Beam& beam, Sink& sink) const;
    void scatter_specular(const Beam& beam, const Hit& hit, Sink& sink) const;
    void scatter_pieces(const Beam& beam, const Hit& hit, Sink& sink) const;
    void carry_cone(Beam& child, const Hit& hit, Vec3 n, Vec3 dir, bool refracted) const;
    struct FootprintPair cone_disc(const Beam& beam, Vec3 d, Vec3 n) const;
    bool cone_starts(const Hit& hit) const;
    struct Landing;
    Landing land(const Hit& first, Vec3 dir, const struct RayDifferentials* conf, Tally& tally,
                 const struct RayDifferentials* pencil = nullptr,
                 const Landing* along = nullptr) const;
    bool shares_turn(const Beam& beam, const Landing& centre) const;
    bool bent(const Hit& hit, const std::array<std::array<double, 2>, 4>& windows,
              const std::array<Vec3, 4>& dirs, const Landing& centre,
              std::array<Rgb, 4>& throughput, Tally& tally) const;
    void advance(Beam& beam, Sink& sink) const;
    void shoot_diffuse(const Hit& hit, Vec3 n, const struct FootprintPair& origin, Rgb incoming,
                       Rgb rho, int bounce, std::optional<CellSample::Position> stratum,
                       Sink& sink) const;
    Splat make_splat(int map, const Hit& hit, Rgb power, const struct FootprintPair& fp,
                     const Walls& walls, const struct FootprintPair* disc = nullptr,
                     bool smooth = false) const;
    void add(IlluminationMaps& maps, int map, const Hit& hit, Rgb power,
             const struct FootprintPair& fp, SplatList& list, const Walls& walls,
             const struct FootprintPair* disc = nullptr, bool smooth = false) const {
        list.add(maps, make_splat(map, hit, power, fp, walls, disc, smooth));
    }
    // Walls standing on the receiver within `reach` of a deposit at h (Wall, splat.h), on map
    // `map` whose side faces n; none where walls do not apply to the map (WallTiles::applies)
    // or the kernel is too small.
    Walls walls_near(const Hit& h, int map, Vec3 n, double reach, Tally& tally) const;

    // The probes' pieces: the shadow line of an exact ray from the centre (every surface it
    // crosses, and with a pencil the widest footprint along it), then the strongest branch of
    // the specular chain from its first hit.
    Hit follow_line(Vec3 dir, const std::optional<Pencil>& pencil, PathHasher& path,
                    double& kernel_texels, double& confusion_texels, Tally& tally) const;
    BranchProbe follow_strongest_branch(const Hit& first, Vec3 dir,
                                        const std::optional<Pencil>& pencil, PathHasher& path,
                                        Tally& tally) const;
    // The pencil's footprint on the side of `h` that `dir` arrives on, in that map's texels;
    // infinite where the side has no map.
    double footprint_texels(const Hit& h, Vec3 dir, const Pencil& pencil, double t) const;
    // The confusion disc's sigma (its minor axis) in texels where a line that last crossed
    // the solid of `chord` meets h; 0 where the side has no map.
    double disc_texels(const Hit& h, Vec3 dir, const Chord& chord) const;

    const TraceableScene& scene_;
    const SidedMaps& sides_;
    const RenderSettings& options_;
    const LightPassTuning& tuning_;
    PencilSource source_;
    Frame grid_;
    size_t light_index_;
    double diffuse_rays_;
    double shoot_probability_;         // of a first diffuse hit shooting an interreflection ray
    std::vector<double> texel_size_;   // per map
    std::vector<uint8_t> flat_map_;    // per map: one flat chart (a quad's or a polygon's)
    WallTiles* wall_tiles_ = nullptr;  // null: no walls looked for (--no-clip-walls)
    Sweep sweep_ = Sweep::All;
    MapTiles* reach_ = nullptr;
    IlluminationMaps* occluded_ = nullptr;
    IlluminationMaps* unoccluded_ = nullptr;
    IlluminationMaps* indirect_ = nullptr;
    IlluminationMaps* caustic_part_ = nullptr;  // copies for --maps-out, or nullptr
    IlluminationMaps* interreflection_part_ = nullptr;
};

}  // namespace penumbra
