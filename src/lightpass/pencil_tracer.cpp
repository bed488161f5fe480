#include "lightpass/pencil_tracer.h"

#include <algorithm>
#include <bit>

#include "lightpass/differentials.h"
#include "lightpass/pencil.h"
#include "optics/bsdf.h"

namespace penumbra {

namespace {

constexpr RayQuery kLightQuery{true};

// Two unit vectors across direction d.
std::array<Vec3, 2> across(Vec3 d) {
    Frame f(d);
    return {f.s, f.t};
}

// Area of the wavefront's cross-section (offsets projected across the ray) after travelling t.
double cross_section(const RayDifferentials& r, Vec3 d, double t) {
    Vec3 a = r.dp[0] + r.dd[0] * t, b = r.dp[1] + r.dd[1] * t;
    a = a - d * dot(a, d);
    b = b - d * dot(b, d);
    return length(cross(a, b));
}

// The confusion of caustics (ALGORITHM.md 3.6): seen from a first specular hit at p the
// luminaire spans an angle, so rays from all of it meet there and leave in a cone, carried as
// direction differentials of one sigma of its disc.
RayDifferentials confusion_cone(const PencilSource& source, Vec3 p, Vec3 d) {
    RayDifferentials r;
    auto e = source.cone_sigma(p, d);
    r.dd = {e[0], e[1]};
    return r;
}

// One specular event on a chain's strongest branch, for a line arriving along `in` at a
// mirror or glass hit: the way out (glass refracts where it passes at least what it
// reflects), and the differentials carried through it.
struct StrongestTurn {
    Vec3 in, d, n;
    double sign = 1, eta = 1;
    bool refracts = false;
    Rgb weight{1.0};  // the branch's reflectance, or its Fresnel weight

    RayDifferentials carry(const RayDifferentials& r, const Surface& surf) const {
        return refracts ? refract_differentials(r, in, n, eta, d, surf, sign)
                        : reflect_differentials(r, in, n, surf, sign);
    }
};

// A surface whose normal is the same everywhere: a flat mirror reflects a cone rigidly.
bool is_flat(const Surface& s) {
    return s.kind == SurfaceKind::Polygon || s.kind == SurfaceKind::Disc;
}

// The event taken the strongest way, or, with `refract`, the way a chain says (for a line that
// must follow another's choices); nullopt where that branch does not exist (a mirror asked to
// refract, total internal reflection).
std::optional<StrongestTurn> turn_at(const Material& m, const Hit& hit, Vec3 in,
                                     std::optional<bool> refract = std::nullopt) {
    StrongestTurn t;
    t.in = in;
    t.sign = dot(hit.ng, in) < 0 ? 1.0 : -1.0;
    t.n = hit.ng * t.sign;
    if (m.type == MaterialType::Mirror) {
        if (refract.value_or(false)) return std::nullopt;
        t.d = reflect(in, t.n);
        t.weight = m.reflectance;
        return t;
    }
    DielectricSplit split = split_dielectric(m, in, hit.ng);
    t.refracts = refract ? *refract
                         : split.transmitted &&
                               max_component(split.transmitted->weight) >= split.reflected.weight.x;
    if (t.refracts && !split.transmitted) return std::nullopt;
    t.d = t.refracts ? split.transmitted->direction : split.reflected.direction;
    t.weight = t.refracts ? split.transmitted->weight : split.reflected.weight;
    t.eta = t.sign > 0 ? 1.0 / m.ior : m.ior;
    return t;
}

StrongestTurn strongest_turn(const Material& m, const Hit& hit, Vec3 in) {
    return *turn_at(m, hit, in);
}

}  // namespace

FootprintPair PencilSource::disc(Vec3 apex, Vec3 axis, Vec3 n, double tau) const {
    double to_apex = length(apex - origin);
    if (!lambertian) return confusion_disc(axis, n, tau, sin_half_angle(apex));
    // A patch point at offset e from the origin is seen through the apex at offset
    // -e_perp tau / to_apex on the receiver (across the axis), then laid on its plane.
    auto through = [&](Vec3 e) {
        Vec3 perp = e - axis * dot(e, axis);
        return footprint_on_plane(axis, perp / std::max(to_apex, 1e-300), tau, n);
    };
    return {through(patch_a), through(patch_b)};
}

std::array<Vec3, 2> PencilSource::cone_sigma(Vec3 p, Vec3 d) const {
    double dist = length(p - origin);
    if (!lambertian) {
        double sin_b = sin_half_angle(p);
        double sigma = 0.5 * sin_b / std::sqrt(std::max(1e-300, 1 - sin_b * sin_b));
        auto e = across(d);
        return {e[0] * sigma, e[1] * sigma};
    }
    auto angular = [&](Vec3 e) { return (e - d * dot(e, d)) * (0.5 / std::max(dist, 1e-300)); };
    return {angular(patch_a), angular(patch_b)};
}

// A pencil in flight after its first hit: the axial ray, its paraxial differentials, and
// (for light from the luminaire through specular surfaces) the confusion pair.
struct PencilTracer::Beam {
    Ray ray;
    RayDifferentials pencil;     // light pencils: full cell extent; diffuse rays: 1 sigma
    RayDifferentials confusion;  // 1 sigma of the luminaire's disc, from the first specular hit
    bool has_confusion = false;
    bool from_diffuse = false;  // shot by interreflection
    Rgb power{0.0};
    Rgb cell_power{0.0};  // what the sample started with (for the weight cut-off)
    double kernel = 0.6;  // kernel sigma in units of the pencil's extent
    // A piece of the luminaire's disc (caustic_pieces, below): its window (Splat::window_x)
    // and its share of the pencil, by which its interreflection shoots less often.
    double window_x = 0, window_y = 0;
    double share = 1;
    // The strongest branch of the disc's chain (bit k set: refracted at its k-th specular
    // event; chain_events of them before the diffuse surface). The pieces follow it alone
    // (chain_only); the whole beam follows every branch but leaves the deposit at the chain's
    // end to them (on_chain while it is still on the chain).
    uint32_t chain = 0;
    int chain_events = -1;
    bool chain_only = false, on_chain = false;
    // The luminaire's cone from the apex (the option caustic_cone, cone_disc): set at a first
    // specular event that reflects, kept through reflections off flat surfaces. The first
    // reflection's normal on the reflected side, reflected on since like a direction; the
    // reflected axis's cosine to it there; the luminaire's half-angle there (its sine); and
    // the path length since.
    bool cone = false;
    Vec3 cone_normal{0.0};
    double cone_cos = 0, cone_sin_beta = 0, cone_tau = 0;
    int depth = 0;     // refinements of the sample it came from
    double turn = -1;  // CellSample::turn
    int specular = 0;
    int bounce = 0;
    // The beam's own branch so far (bit k set: refracted at its k-th specular event), as
    // `chain` spells a chain; and whether it is one of a wide branch's sub-pencils
    // (split_branch), which are not split again.
    uint32_t path = 0;
    bool sub_pencil = false;
};

// Where one sample's deposits, rays and counts go while it is traced.
struct PencilTracer::Sink {
    Rng& rng;
    SplatList& list;
    Tally& tally;
    SampleOutcome& out;
    PencilTracer::DiscMerger* merger = nullptr;  // takes the caustic discs it can merge
    bool converged = false;  // a caustic wavefront converged onto a diffuse surface
    // Shadow deposits take the lattice's kernel floor (Splat::lattice_floor): cells of the
    // initial grid, whose kernels refinement has not narrowed on purpose.
    bool lattice_floor = false;
    // The sample being traced, and its pencil at the luminaire (split_branch starts its
    // sub-pencils there).
    const CellSample* cell = nullptr;
    const Pencil* pencil = nullptr;
};

// Sums up the steps of a probe's path (surfaces met and specular events) as PathSummary.
class PencilTracer::PathHasher {
  public:
    // Marks between the surfaces, numbered below every surface id (a miss is -1).
    enum class Mark : int { Specular = -2, Refracted = -3, Reflected = -4 };
    void surface(int id) { add(id); }
    void mark(Mark m) {
        add(int(m));
        if (m == Mark::Specular) specular_ = true;
    }
    PathSummary summary() const { return {hash_, steps_ > 1, specular_}; }

  private:
    void add(int v) {
        hash_ = mix64(hash_ ^ uint64_t(int64_t(v)));
        ++steps_;
    }
    uint64_t hash_ = 0x9e3779b97f4a7c15ULL;
    size_t steps_ = 0;
    bool specular_ = false;
};

// What the strongest specular branch of a probe found where it ends on a diffuse surface.
struct PencilTracer::BranchProbe {
    double kernel_texels = INFINITY;
    bool focus = false;
    int orientation = 0;
};

PencilTracer::PencilTracer(const TraceableScene& scene, MapSets& maps,
                           const RenderSettings& options, const LightPassTuning& tuning,
                           size_t light_index, const PencilSource& source, double diffuse_rays,
                           double shoot_probability, const Frame& grid)
    : scene_(scene),
      sides_(maps.sides()),
      options_(options),
      tuning_(tuning),
      source_(source),
      grid_(grid),
      light_index_(light_index),
      diffuse_rays_(std::max(1.0, diffuse_rays)),
      shoot_probability_(shoot_probability) {
    occluded_ = &maps.occluded(light_index);
    unoccluded_ = maps.unoccluded(light_index);
    indirect_ = &maps.indirect();
    caustic_part_ = maps.caustic_part();
    interreflection_part_ = maps.interreflection_part();
    texel_size_.assign(size_t(sides_.map_count()), INFINITY);
    flat_map_.assign(size_t(sides_.map_count()), 0);
    for (const MapInfo& info : occluded_->info())
        if (info.surface >= 0 && info.surface < sides_.map_count()) {
            texel_size_[size_t(info.surface)] = info.texel_size;
            flat_map_[size_t(info.surface)] = info.kind == SurfaceKind::Polygon && info.charts == 1;
        }
}

Tally& Tally::operator+=(const Tally& o) {
    rays += o.rays;
    counts += o.counts;
    if (by_surface.size() < o.by_surface.size()) by_surface.resize(o.by_surface.size(), 0);
    for (size_t s = 0; s < o.by_surface.size(); ++s) by_surface[s] += o.by_surface[s];
    spots.insert(spots.end(), o.spots.begin(), o.spots.end());
    return *this;
}

Splat PencilTracer::make_splat(int map, const Hit& hit, Rgb power, const FootprintPair& fp,
                               const Walls& walls, const FootprintPair* disc, bool smooth) const {
    Splat s;
    s.walls = walls;
    s.smooth = smooth;
    s.surface = map;
    s.prim = hit.prim;
    s.p = hit.p;
    s.power = power;
    s.a = fp.a;
    s.b = fp.b;
    if (disc) {
        s.da = disc->a;
        s.db = disc->b;
        s.perspective = disc->perspective;
        s.tan_beta = disc->tan_beta;
        s.window_x = disc->window_x;
        s.window_y = disc->window_y;
        s.tilt_x = disc->tilt_x;
        s.tilt_y = disc->tilt_y;
    }
    return s;
}

// A pencil's beam at its first hit, on a mirror or glass.
PencilTracer::Beam PencilTracer::first_beam(const Pencil& pencil, const Ray& ray, const Hit& hit,
                                            Rgb power, double kernel,
                                            const CellSample& cell) const {
    Beam beam;
    beam.ray = ray;
    beam.power = beam.cell_power = power;
    beam.kernel = kernel;
    beam.depth = cell.depth;
    beam.turn = cell.turn;
    beam.pencil.dd = {pencil.du, pencil.dv};
    beam.pencil = transfer(beam.pencil, ray.direction, hit.t, hit.ng);
    if (options_.confusion) {
        beam.confusion = confusion_cone(source_, hit.p, ray.direction);
        beam.has_confusion = true;
    }
    return beam;
}

SampleOutcome PencilTracer::trace(const CellSample& cell, Rng& rng, SplatList& list, Tally& tally,
                                  DiscMerger* merger) const {
    SampleOutcome out;
    Sink sink{rng, list, tally, out};
    sink.merger = options_.disc_merge ? merger : nullptr;
    sink.lattice_floor = cell.depth == 0;
    Pencil pencil = make_pencil(grid_, cell.u, cell.v, cell.cu, cell.cv);
    Rgb cell_power = source_.cell_power(pencil.axis, cell.cu, cell.cv);
    if (max_component(cell_power) <= 0) return out;  // behind a one-sided luminaire

    Ray ray{source_.origin, pencil.axis, INFINITY};
    Hit hit = scene_.intersect(ray, kLightQuery);
    ++(sweep_ == Sweep::Unoccluded ? tally.rays.unoccluded : tally.rays.light);
    if (!hit.hit_surface()) return out;
    out.hit = true;
    const double kernel = tuning_.footprint_sigma * cell.kernel_scale;
    const Vec3 du = pencil.du * kernel, dv = pencil.dv * kernel;
    if (!source_.sealed) shadow(cell, pencil.axis, du, dv, hit, cell_power, sink);
    if (sweep_ == Sweep::Unoccluded) return out;

    const Material& m = scene_.material_of(hit.surface);
    if (m.type == MaterialType::Diffuse) {
        // The direct light here is the eye pass's analytic term; what it reflects is not.
        // Refinement sharpens the direct light's shadows, not the interreflection: a cell
        // refined `depth` times shoots with 4^-depth of the probability, so the rays per
        // initial cell (and their kernels) do not change.
        double p = std::ldexp(shoot_probability_, -2 * cell.depth);
        if (options_.bounces > 0 && rng.uniform() < p) {
            Side side = arrival_side(pencil.axis, hit.ng);
            Vec3 n = side == kFront ? hit.ng : -hit.ng;
            // A shooting cell stands for 1 / p cells' worth of surface.
            double k = tuning_.footprint_sigma / std::sqrt(p);
            FootprintPair origin{footprint_on_plane(pencil.axis, pencil.du * k, hit.t, n),
                                 footprint_on_plane(pencil.axis, pencil.dv * k, hit.t, n)};
            shoot_diffuse(hit, n, origin, cell_power / p, m.reflectance, 1, cell.initial, sink);
        }
    } else if (options_.caustics) {
        sink.cell = &cell;
        sink.pencil = &pencil;
        Beam beam = first_beam(pencil, ray, hit, cell_power, kernel, cell);
        if (beam.has_confusion && options_.confusion_kernel == ConfusionKernel::Disc &&
            options_.caustic_pieces)
            scatter_pieces(beam, hit, sink);
        else
            scatter_specular(beam, hit, sink);
    }

    if (cell.report_convergence && sink.converged) ++tally.counts.convergence_events;
    return out;
}

Probe PencilTracer::probe(double u, double v, double cu, double cv, Tally& tally) const {
    Probe p;
    std::optional<Pencil> pencil = make_pencil(grid_, u, v, cu, cv);
    PathHasher path;
    Hit first = follow_line(pencil->axis, pencil, path, p.kernel_texels, p.confusion_texels, tally);
    if (first.hit_surface() && options_.caustics &&
        scene_.material_of(first.surface).type != MaterialType::Diffuse) {
        BranchProbe b = follow_strongest_branch(first, pencil->axis, pencil, path, tally);
        if (std::isfinite(b.kernel_texels))
            p.kernel_texels =
                std::max(std::isfinite(p.kernel_texels) ? p.kernel_texels : 0.0, b.kernel_texels);
        p.focus = b.focus;
        p.orientation = b.orientation;
    }
    p.centre = path.summary();
    if (p.focus) ++tally.counts.convergence_events;
    return p;
}

PathSummary PencilTracer::probe_corner(Vec3 dir, Tally& tally) const {
    PathHasher path;
    double unused = INFINITY;
    double unused_confusion = 0;
    Hit first = follow_line(dir, std::nullopt, path, unused, unused_confusion, tally);
    if (first.hit_surface() && options_.caustics &&
        scene_.material_of(first.surface).type != MaterialType::Diffuse)
        follow_strongest_branch(first, dir, std::nullopt, path, tally);
    return path.summary();
}

// The apex of the confusion cone (ALGORITHM.md 3.6) on a line that crossed a solid occluder,
// for a receiver at `receiver`: the chord's midpoint between the occluder's entry and exit,
// hardened at contacts.
// - Why the midpoint. The penumbra is the luminaire's view of the occluder's silhouette, and
//   lines up to rho inside the silhouette feed it. Treating the occluder as a thin sheet at the
//   apex, the sheet must lie where the silhouette is: for a sphere the chord midpoints of all
//   lines from the centre lie exactly in the plane of the silhouette circle (the plane through
//   the occluder's centre across the line to the luminaire's centre), whatever the line's depth
//   inside it. The exit point lies below that plane by half the chord, so deep lines get a tau
//   too short (30% at 40% of the radius inside, under a luminaire of radius 0.6) and the entry
//   point one too long. confusion_model.py: mean error of the blocked fraction 0.019 -> 0.009,
//   0.042 -> 0.018, 0.079 -> 0.027 on plate1b's r025, r050 and r100 (Gaussian kernels);
//   tests/exactness_test.cpp measures the renderer.
// - Why hardened. Where the receiver is closer to the occluder's back than half the chord (a
//   box on the floor, a sphere resting on it), the occluder's near part fills the receiver's
//   view of the luminaire and the sheet model fails: a box's far wall next to its foot hides
//   the whole luminaire, but the midpoint of a line that enters the box's top and leaves by
//   that wall sits half the box up, and its wide kernel would pull light into the umbra at the
//   foot. So tau is at most twice the distance from the exit: min(tau_mid, 2 tau_exit), which
//   is the midpoint rule wherever the receiver is at least half a chord behind the occluder,
//   continuous, and zero at a contact.
// - Open surfaces (a disc, a quad) have no inside: entry and exit are the one crossing.
namespace {
constexpr double kContactHardening = 2;
}

// The last solid a line crossed: where it entered it and where it left (open surfaces have
// no inside: entry and exit are the one crossing).
struct PencilTracer::Chord {
    Vec3 entry, exit;
    explicit Chord(Vec3 p) : entry(p), exit(p) {}
    void cross(const TraceableScene& scene, const Hit& h, Vec3 dir) {
        if (!scene.surface(h.surface).closed || dot(dir, h.ng) < 0) entry = h.p;
        exit = h.p;
    }
};

PencilTracer::Apex PencilTracer::apex_on(const Chord& chord, Vec3 p) const {
    Apex a{chord.exit, length(p - chord.exit)};
    if (tuning_.chord_midpoint) {
        a.p = (chord.entry + chord.exit) * 0.5;
        a.tau = std::min(length(p - a.p), kContactHardening * a.tau);
    }
    return a;
}

// The shadow discs' perspective (tuning.disc_perspective) is held to 0.5, where the kernels
// were measured, below the caustic cones' bound (splat.h, kMaxPerspective).
constexpr double kMaxShadowPerspective = 0.5;

FootprintPair PencilTracer::confusion_at(const Apex& apex, Vec3 axis, Vec3 n) const {
    FootprintPair disc = source_.disc(apex.p, axis, n, apex.tau);
    if (!tuning_.disc_perspective) disc.perspective = disc.tan_beta = 0;
    disc.perspective = std::clamp(disc.perspective, -kMaxShadowPerspective, kMaxShadowPerspective);
    return disc;
}

// The reach of a deposit's kernel in world units: 3 sigma of its Gaussian (a bound on the
// major axis) plus the confusion disc's larger semi-axis.
double PencilTracer::kernel_reach(const FootprintPair& fp, const FootprintPair* disc) {
    double r = 3 * std::sqrt(length_squared(fp.a) + length_squared(fp.b));
    if (disc) {
        double major = std::sqrt(std::max(length_squared(disc->a), length_squared(disc->b)));
        r += major * perspective_reach(disc->perspective);
        if (disc->window_x != 0 || disc->window_y != 0) r += kPieceCentroid * major;
    }
    return r;
}

// Four rays along the tangent plane, just above it, look for a wall: a hit on another surface
// steeper than 60 degrees to the receiver. Its foot is taken as the straight line through the
// hit along the wall's own tangent, which is exact for a plane and close for a wall curved on
// a scale above the kernel's (the band's ring). A straight foot within `reach` is always met:
// the nearest of the four directions is within 45 degrees of its normal, hence the rays'
// length of reach sqrt(2). Two more rays, cast back at the foot line a reach to either side,
// make sure the wall goes on past the kernel: a thin post or a box's corner is not cut as if it
// were an endless wall. There the kernel spreads as it did without walls, on both sides alike
// (a corner seen from inside the box too), so the field stays even around it. Costly kernels
// only: below 1.5 texels of reach the splat takes the bilinear taps, which walls do not clip.
Walls PencilTracer::walls_near(const Hit& h, int map, Vec3 n, double reach, Tally& tally) const {
    Walls out;
    if (!wall_tiles_ || !wall_tiles_->applies(map)) return out;
    double texel = texel_size_[size_t(map)];
    if (!(reach > 1.5 * texel)) return out;
    // The kernel as laid on the map is a little wider than its footprint: the minor-axis
    // floor and coarser pyramid levels.
    reach = 1.25 * reach + 2 * texel;
    // A beam that met a surface at a grazing angle can carry a footprint far wider than the
    // scene (transfer divides by the cosine); no wall lies further than the scene is wide, and
    // the rays cast back at a wall's foot a reach along it must stay within what Embree takes
    // (at --bounces 12 in room-spheres they started 1e15 away and failed its ray check).
    reach = std::min(reach, 2 * scene_.extent());
    Vec3 origin = h.p + n * scene_.offset_scale(h.p);
    Frame f(n);
    struct Found {
        double distance;
        Wall wall;
    };
    std::array<Found, 4> found{};
    int count = 0;
    // A wall, its foot point brought down to the tangent plane at h.
    auto wall_at = [&](Vec3 from, Vec3 d, double tmax) {
        std::optional<Wall> w = wall_along(scene_, h.surface, Ray{from, d, tmax}, n, tally.rays);
        if (w) w->q = w->q - n * dot(w->q - h.p, n);
        return w;
    };
    for (const Vec3& d : {f.s, -f.s, f.t, -f.t}) {
        std::optional<Wall> wall = wall_at(origin, d, reach * std::sqrt(2.0));
        if (!wall) continue;
        double distance = dot(h.p - wall->q, wall->w);
        if (distance < reach) found[size_t(count++)] = {std::max(distance, 0.0), *wall};
    }
    if (count == 0) return out;
    out.reach = reach;
    for (int k = 1; k < count; ++k)  // nearest first
        for (int q = k; q > 0 && found[size_t(q)].distance < found[size_t(q - 1)].distance; --q)
            std::swap(found[size_t(q)], found[size_t(q - 1)]);
    for (int k = 0; k < count && out.count < kMaxWalls; ++k) {
        const Wall& c = found[size_t(k)].wall;
        bool kept = true;
        for (int q = 0; q < out.count; ++q) {
            const Wall& o = out.wall[size_t(q)];
            // The same wall again, or one hidden behind a wall already kept.
            if (std::abs(dot(c.w, o.w)) > 0.9 || dot(c.q - o.q, o.w) < 0) kept = false;
        }
        if (!kept) continue;
        Vec3 along = cross(n, c.w);
        bool extends = true;
        for (double side : {1.0, -1.0}) {
            // A ray back at the foot from a quarter of the reach in front of it, a reach along:
            // it must meet the same wall (on the foot line within a quarter of the reach,
            // facing the same way). Round a box's corner, or past a post, it does not.
            Vec3 from = c.q + along * (side * reach) + c.w * (0.25 * reach) + (origin - h.p);
            std::optional<Wall> there = extends ? wall_at(from, -c.w, 0.5 * reach) : std::nullopt;
            extends = there && std::abs(dot(there->q - c.q, c.w)) < 0.25 * reach &&
                      dot(there->w, c.w) > 0.9;
        }
        if (extends) out.wall[size_t(out.count++)] = c;
    }
    if (out.count > 0)
        wall_tiles_->mark(map, to_map(*occluded_->map(map), h.p, h.prim), reach / texel + 2);
    return out;
}

// Where a shadow line starts (a wide luminaire's shadow in pieces; the argument is at
// PencilTracer::shadow).
struct PencilTracer::ShadowPiece {
    Vec3 origin;  // where the line starts: the luminaire's centre, or a piece's centroid
    Vec3 out;     // unit, from the centre towards the piece's centroid; zero on the centre's line
    // The initial grid's spacing in units of the cell's kernel sigma: 2^depth / (footprint_sigma
    // kernel_scale).
    double spacing = 1;
    bool is_centre() const { return out.x == 0 && out.y == 0 && out.z == 0; }
};

// One crossing of a shadow line, and its deposits: O's (with its confusion disc) where the
// line is occluded, or for a split cell where part of it is (`o_share`); U's where the ratio
// form keeps one.
struct PencilTracer::LineDeposit {
    int map;
    Hit hit;
    Vec3 n;
    Rgb power;
    FootprintPair pencil, fp, disc;  // U's kernel; O's, and its disc where has_disc
    bool has_disc, occluded, to_o, to_u;
    double o_share = 1;  // of the power that goes to O
    // A wide luminaire's shadow in pieces: the line's piece (null: the centre alone), and
    // sin(beta) at the apex, which weighs the piece in (piece_weight).
    const ShadowPiece* piece = nullptr;
    double sin_beta = 0;
    // The share of the deposit whose occluder is a solid (1), not an open surface (0): behind
    // a sheet every piece sees the same sheet, and the pieces would only cost.
    double solid = 1;
};

// Gives d the confusion disc `disc` behind its occluder: its own kernel (the option's disc), or
// the Gaussian of its variance folded into the pencil's (sigma is half the semi-axis).
void PencilTracer::set_disc(LineDeposit& d, const FootprintPair& disc) const {
    d.disc = disc;
    d.fp = d.pencil;
    d.has_disc = options_.confusion_kernel == ConfusionKernel::Disc;
    if (!d.has_disc) d.fp = combine_footprints(d.fp, {disc.a * 0.5, disc.b * 0.5}, d.n);
}

// A deposit whose U alone no lookup beside O's can read is skipped (the second sweep).
bool PencilTracer::unread(const LineDeposit& d, Sink& sink) const {
    if (!d.to_u || sweep_ != Sweep::Unoccluded) return false;
    Splat s = make_splat(d.map, d.hit, d.power, d.pencil, Walls{});
    s.lattice_floor = sink.lattice_floor;
    if (unoccluded_->reaches(s, options_.kernel, *reach_)) return false;
    ++sink.tally.counts.unoccluded_skipped;
    return true;
}

void PencilTracer::make_deposits(const LineDeposit& d, Sink& sink) const {
    double share = d.o_share;
    if (d.piece) {
        double w = piece_weight(d);
        share *= d.piece->is_centre() ? 1 - w : 0.25 * w;
    }
    // Where the pieces take all of O (or none), the centre's O (the piece's) is not laid.
    const bool to_o = d.to_o && share > 0;
    if (!to_o && !d.to_u) return;
    Rgb p = d.power * share;
    if (options_.shadow_form == ShadowForm::Negative) p = -p;
    // O's disc may merge with its neighbours' (DiscMerger), which look for walls where the
    // merged deposit lies.
    const bool merged = to_o && tuning_.merge_shadows && d.has_disc && sink.merger &&
                        options_.shadow_form != ShadowForm::Negative &&
                        sink.merger->offer(d.map, d.hit, d.n, p, d.fp, d.disc, sink.tally, true);
    // O and U share the walls (found for the wider of their kernels), so O / U stays
    // exact up to a wall's foot. U's are the same whether O merged or not: the Unoccluded
    // sweep, which merges nothing, must lay the same U.
    Walls walls = Walls{};
    if (!merged || d.to_u)
        walls = walls_near(d.hit, d.map, d.n, kernel_reach(d.fp, d.has_disc ? &d.disc : nullptr),
                           sink.tally);
    if (to_o) {
        if (merged) {
            ++sink.tally.counts.shadow_merged;
        } else {
            Splat s = make_splat(d.map, d.hit, p, d.fp, walls, d.has_disc ? &d.disc : nullptr);
            s.lattice_floor = sink.lattice_floor;
            sink.list.add(*occluded_, s, sweep_ == Sweep::Occluded ? reach_ : nullptr);
        }
        ++sink.tally.counts.shadow_splats;
        if (d.piece && !d.piece->is_centre()) ++sink.tally.counts.shadow_pieces;
    }
    if (d.to_u) {
        Splat s = make_splat(d.map, d.hit, d.power, d.pencil, walls);
        s.lattice_floor = sink.lattice_floor;
        sink.list.add(*unoccluded_, s);
        ++sink.tally.counts.shadow_splats;
    }
}

namespace {
double smoothstep(double x, double from, double to) {
    x = std::clamp((x - from) / (to - from), 0.0, 1.0);
    return x * x * (3 - 2 * x);
}
}  // namespace

// The pieces' share of a deposit's O: by the luminaire's half-angle at its apex (0 below
// shadow_pieces_from, 1 above shadow_pieces_full), and by how wide its disc is against the
// initial grid's spacing there (0 under shadow_pieces_narrow spacings, 1 from twice that).
double PencilTracer::piece_weight(const LineDeposit& d) const {
    double w =
        d.solid * smoothstep(d.sin_beta, tuning_.shadow_pieces_from, tuning_.shadow_pieces_full);
    if (!(w > 0) || !d.has_disc) return 0;
    double spacing = minor_sigma(d.pencil) * d.piece->spacing;
    double disc = minor_sigma(FootprintPair{d.disc.a, d.disc.b});
    double n = tuning_.shadow_pieces_narrow;
    return spacing > 0 ? w * smoothstep(disc / spacing, n, 2 * n) : w;
}

// A piece's window on its disc: the direction away from the piece, in the disc's own
// coordinates (confusion_frame).
void PencilTracer::set_window(LineDeposit& d, Vec3 axis) const {
    if (!d.has_disc || d.piece->is_centre()) return;
    auto f = confusion_frame(axis, d.n);
    double x = -dot(d.piece->out, f[0]), y = -dot(d.piece->out, f[1]);
    double r = std::sqrt(x * x + y * y);
    if (!(r > 0)) return;
    d.disc.window_x = x / r;
    d.disc.window_y = y / r;
}

// A wide luminaire's shadow in pieces (the option shadow_pieces). A sphere luminaire of radius
// R sends, in each direction d, the same light along every line of direction d through its
// cross-section, the disc of radius R across d at its centre. The shadow lines from the centre
// stand for all of them with one chord through the occluder each. Under a wide luminaire that
// is not enough for a thick occluder: each point of the luminaire sees another silhouette
// (ALGORITHM.md 3.6), and the single centre's penumbra missed quadrature by 1.67% L1 for a
// ball of radius 0.3 at height 0.5 under R/d = 0.3 (tests/exactness_test.cpp); in pieces,
// 0.65%.
//
// So the cross-section is cut into the four windowed pieces of the caustics (Splat::window_x),
// and each piece's line starts at its centroid, kPieceCentroid R out, parallel to the centre's.
// It follows its own chord through the occluder, and its O deposit is the disc behind its own
// apex times the window facing away from the piece (the luminaire's side at +w is seen through
// the apex at -w), laid at the line's landing (the piece's centroid on the receiver) with a
// quarter of the power. U stays the centre's: the line density the analytic term stands for.
//
// - The pieces' lines are the centre's grid moved sideways. Summed over the grid they lay what
//   the centre's lines lay behind a thin occluder; line by line they do not (a piece's deposit
//   stands for another point of the occluder, up to kPieceCentroid (R + rho) away). So a line
//   is never swapped for its pieces on a test of its own: the pieces are weighed in smoothly by
//   the half-angle at each deposit's apex (piece_weight), which varies slowly over a scene.
// - A piece's O lands away from U's deposits, so O / U no longer cancels the pencils' lattice
//   where its disc is narrow: under a ball resting on the floor it rippled by +-10% and let 9%
//   of the light into the umbra. piece_weight also weighs the pieces out there
//   (shadow_pieces_narrow).
// - Behind an open surface (a quad, a disc: no chord) every piece sees the same sheet, and the
//   pieces would lay what the centre's line does. They are laid behind solids only
//   (LineDeposit::solid), which is again a property of the occluder point.
// - The windows face along a frame that turns smoothly with the direction: about the grid's
//   pole, which sees little of the scene (light_pass.cpp, grid_frame). In a noise-free model
//   (the blocked fraction along the shadow's axis, mean error) with a fixed frame, the ball at
//   height 0.5 and 1.0 under R/d = 0.3 went from 2.0% and 1.6% to 0.6%, and at R/d = 0.1 from
//   0.32% to 0.21%. With the windows turned at random from line to line the error became
//   noise: 1.4% at R/d = 0.1.
void PencilTracer::shadow(const CellSample& cell, Vec3 axis, const Vec3& du, const Vec3& dv,
                          const Hit& hit, Rgb power, Sink& sink) const {
    const bool split = cell.split_shadow && tuning_.split_edges;
    const bool pieces = options_.shadow_pieces && options_.confusion &&
                        options_.confusion_kernel == ConfusionKernel::Disc &&
                        !tuning_.disc_perspective && !source_.lambertian && source_.radius > 0 &&
                        sweep_ != Sweep::Unoccluded;
    if (!pieces) {
        if (split)
            split_shadow(cell, axis, du, dv, hit, power, sink);
        else
            shadow_line(axis, du, dv, hit, power, sink);
        return;
    }
    auto line = [&](const ShadowPiece& piece, const Hit& first) {
        if (split)
            split_shadow(cell, axis, du, dv, first, power, sink, &piece);
        else
            shadow_line(axis, du, dv, first, power, sink, nullptr, &piece);
    };
    const double spacing =
        std::ldexp(1.0, cell.depth) / (tuning_.footprint_sigma * cell.kernel_scale);
    line(ShadowPiece{source_.origin, {0, 0, 0}, spacing}, hit);
    // A piece's deposits weigh in only behind an apex that sees the luminaire wider than
    // shadow_pieces_from, so nearer than R / shadow_pieces_from; a line whose first hit lies
    // further off has none.
    const double reach = source_.radius / tuning_.shadow_pieces_from;
    const auto [w1, w2] = confusion_frame(axis, grid_.n);
    for (Vec3 out : {-w1, w2, w1, -w2}) {
        ShadowPiece piece{source_.origin + out * (kPieceCentroid * source_.radius), out, spacing};
        Hit first = scene_.intersect(Ray{piece.origin, axis, reach}, kLightQuery);
        ++sink.tally.rays.shadow;
        if (first.hit_surface()) line(piece, first);
    }
}

void PencilTracer::shadow_line(const Vec3& axis, const Vec3& du, const Vec3& dv, Hit hit, Rgb power,
                               Sink& sink, std::vector<LineDeposit>* gathered,
                               const ShadowPiece* piece) const {
    const Vec3 origin = piece ? piece->origin : source_.origin;
    const bool centre = !piece || piece->is_centre();
    // `du` and `dv` are the kernel's sigma vectors in direction, already scaled.
    // The last crossing before the receiver (the exit), and where the solid it left was entered.
    Chord chord(hit.p);
    // Splats the line's power where it crosses a lit side: negated into the occluded map in
    // the paper's form, with the pencil footprint convolved with the confusion disc (or the
    // Gaussian of its variance). In the ratio form the occluded map O gets it positive, and
    // the unoccluded map U gets every crossing, occluded or not, with the pencil footprint
    // alone: U is the line density the analytic term stands for, so it must not depend on
    // occlusion; and where refined and unrefined cells meet (there the confusion is narrow
    // and O's kernels are the pencil's too) the uneven overlap of kernels of different widths
    // is the same in O and U and cancels in O / U.
    auto deposit = [&](const Hit& h, bool occluded_line) {
        Side side = arrival_side(axis, h.ng);
        int map = sides_.map_index(h.surface, side);
        if (map < 0) return false;
        LineDeposit d;
        d.occluded = occluded_line;
        d.to_o = occluded_line && sweep_ != Sweep::Unoccluded;
        d.to_u = unoccluded_ && sweep_ != Sweep::Occluded && centre;
        // A split cell's lines keep every crossing: the centre line's unoccluded ones may
        // still get some of O, and the jittered lines' tell what share.
        if (!d.to_o && !d.to_u && !gathered) return true;
        d.map = map;
        d.hit = h;
        d.n = side == kFront ? h.ng : -h.ng;
        d.power = power;
        double t = length(h.p - origin);
        d.pencil = {footprint_on_plane(axis, du, t, d.n), footprint_on_plane(axis, dv, t, d.n)};
        if (!gathered && unread(d, sink)) return true;
        d.fp = d.pencil;
        d.has_disc = false;
        d.piece = piece;
        if (occluded_line && options_.confusion) {
            const Apex apex = apex_on(chord, h.p);
            set_disc(d, confusion_at(apex, axis, d.n));
            if (piece) {
                d.sin_beta = source_.sin_half_angle(apex.p);
                d.solid = length_squared(chord.exit - chord.entry) > 0 ? 1 : 0;
                set_window(d, axis);
            }
        }
        if (gathered)
            gathered->push_back(d);
        else
            make_deposits(d, sink);
        return true;
    };
    deposit(hit, false);
    chord.cross(scene_, hit, axis);
    for (int crossing = 1; crossing < tuning_.max_crossings; ++crossing) {
        Ray ray = scene_.spawn_ray(hit, axis);
        hit = scene_.intersect(ray, kLightQuery);
        if (sweep_ == Sweep::Unoccluded) {
            ++sink.tally.rays.unoccluded;
            if (!hit.hit_surface()) return;
        } else {
            ++sink.tally.rays.shadow;
            if (!hit.hit_surface()) return;
            ++sink.tally.by_surface[size_t(hit.surface)];
        }
        if (deposit(hit, true)) sink.out.shadow = true;
        chord.cross(scene_, hit, axis);
    }
}

// Whether a wall stands on the receiver between a deposit at d and a point q beside it: the
// segment between them, lifted off the surface by a tenth of their distance, is blocked.
bool PencilTracer::apart(const LineDeposit& d, Vec3 q, Tally& tally) const {
    Vec3 lift = d.n * std::max(scene_.offset_scale(d.hit.p), 0.1 * length(q - d.hit.p));
    Vec3 from = d.hit.p + lift, to = q + lift;
    double distance = length(to - from);
    if (!(distance > 0)) return false;
    ++tally.rays.shadow;
    return scene_.occluded(Ray{from, (to - from) / distance, distance}, kLightQuery);
}

// The shadow line of a cell beside a shadow edge (CellSample::split_shadow). The centre line
// either crosses a thin occluder or misses it; where the occluder lies along a row of the
// grid (a rod, a box's edge) every column does the same, and the shadow carried the wrong
// weight all along it, by up to half a cell, whatever the confusion disc. So four more lines,
// one in each quarter of the cell at a jittered point, say what share of the cell is
// occluded: each of the centre line's crossings puts that share of its power into O, the
// lines' own discs averaged. The share is right on average, and what is left is noise that
// the confusion disc spreads.
// - A jittered line counts at a crossing of the centre line where it crosses the same map
//   (the nearest of its crossings there): occluded if it met a surface before. One that never
//   crosses that map (it passed the receiver's edge) does not count.
// - Every deposit stays where the centre line puts it, so U, and O where all five lines
//   agree, are as they were: in an umbra O / U is 1, up to a wall's foot (the line landing
//   outside the foot and the lines landing inside have both crossed the wall's solid).
// - Both sweeps trace the same lines, so O and U look for walls with the same kernels.
void PencilTracer::split_shadow(const CellSample& cell, Vec3 axis, const Vec3& du, const Vec3& dv,
                                const Hit& hit, Rgb power, Sink& sink,
                                const ShadowPiece* piece) const {
    if (sweep_ != Sweep::Unoccluded && (!piece || piece->is_centre()))
        ++sink.tally.counts.split_shadows;
    const Vec3 origin = piece ? piece->origin : source_.origin;
    std::vector<LineDeposit> centre, lines[4];
    shadow_line(axis, du, dv, hit, power, sink, &centre, piece);
    Rng jitter(options_.seed, 0x73706c6974ULL + source_.key, cell.stream);
    for (auto& line : lines) {
        int k = int(&line - lines);
        Vec2 x = jitter.uniform2();
        double su = ((k & 1) + x.x) * 0.5 - 0.5, sv = ((k >> 1) + x.y) * 0.5 - 0.5;
        Vec3 dir = direction(cell.u + su * cell.cu, cell.v + sv * cell.cv);
        Hit first = scene_.intersect(Ray{origin, dir, INFINITY}, kLightQuery);
        ++(sweep_ == Sweep::Unoccluded ? sink.tally.rays.unoccluded : sink.tally.rays.shadow);
        if (first.hit_surface()) shadow_line(dir, du, dv, first, power, sink, &line, piece);
    }
    for (LineDeposit& d : centre) {
        int reached = 0, occluded = 0;
        FootprintPair disc{{0, 0, 0}, {0, 0, 0}};
        double sin_beta = 0, solid = 0;
        for (const auto& line : lines) {
            const LineDeposit* near = nullptr;
            for (const LineDeposit& g : line)
                if (g.map == d.map && (!near || length_squared(g.hit.p - d.hit.p) <
                                                    length_squared(near->hit.p - d.hit.p)))
                    near = &g;
            if (!near) continue;
            // Across a wall's foot the lines disagree, and only the centre line's side counts.
            if (near->occluded != d.occluded && apart(d, near->hit.p, sink.tally)) continue;
            ++reached;
            if (!near->occluded) continue;
            ++occluded;
            disc = {disc.a + near->disc.a, disc.b + near->disc.b,
                    disc.perspective + near->disc.perspective, disc.tan_beta + near->disc.tan_beta};
            sin_beta += near->sin_beta;
            solid += near->solid;
        }
        if (reached > 0) {
            d.o_share = double(occluded) / reached;
            // An occluded centre line keeps its own disc, so a contact stays hard: the lines
            // that landed beside it inside the solid have their apex far up its side.
            if (!d.occluded && occluded > 0 && options_.confusion) {
                set_disc(d, {disc.a / occluded, disc.b / occluded, disc.perspective / occluded,
                             disc.tan_beta / occluded});
                d.sin_beta = sin_beta / occluded;
                d.solid = solid / occluded;
                if (piece) set_window(d, axis);
            }
        } else {
            d.o_share = d.occluded ? 1 : 0;
        }
        d.to_o = d.o_share > 0 && sweep_ != Sweep::Unoccluded;
        if (!d.to_o && !d.to_u) continue;
        if (unread(d, sink)) continue;
        make_deposits(d, sink);
        if (d.to_o) sink.out.shadow = true;
    }
}

double PencilTracer::footprint_texels(const Hit& h, Vec3 dir, const Pencil& pencil,
                                      double t) const {
    Side side = arrival_side(dir, h.ng);
    int map = sides_.map_index(h.surface, side);
    if (map < 0) return INFINITY;
    double texel = texel_size_[size_t(map)];
    if (!(texel > 0) || !std::isfinite(texel)) return INFINITY;
    Vec3 n = side == kFront ? h.ng : -h.ng;
    double k = tuning_.footprint_sigma;
    FootprintPair fp{footprint_on_plane(dir, pencil.du * k, t, n),
                     footprint_on_plane(dir, pencil.dv * k, t, n)};
    return minor_sigma(fp) / texel;
}

double PencilTracer::disc_texels(const Hit& h, Vec3 dir, const Chord& chord) const {
    Side side = arrival_side(dir, h.ng);
    int map = sides_.map_index(h.surface, side);
    if (map < 0) return 0;
    double texel = texel_size_[size_t(map)];
    if (!(texel > 0) || !std::isfinite(texel)) return 0;
    Vec3 n = side == kFront ? h.ng : -h.ng;
    FootprintPair disc = confusion_at(apex_on(chord, h.p), dir, n);
    return minor_sigma({disc.a * 0.5, disc.b * 0.5}) / texel;
}

namespace {

// The wider of a measure so far (infinite: none yet) and a new one (infinite: none).
void widen(double& widest, double measure) {
    if (std::isfinite(measure)) widest = std::max(std::isfinite(widest) ? widest : 0.0, measure);
}

}  // namespace

Hit PencilTracer::follow_line(Vec3 dir, const std::optional<Pencil>& pencil, PathHasher& path,
                              double& kernel_texels, double& confusion_texels, Tally& tally) const {
    Hit hit = scene_.intersect(Ray{source_.origin, dir, INFINITY}, kLightQuery);
    ++tally.rays.light;
    path.surface(hit.surface);
    if (!hit.hit_surface()) return hit;
    Hit first = hit;
    // The pencil's footprint, in texels, where the line crosses a mapped side: the widest
    // says how far refinement can go before kernels shrink below a texel.
    if (pencil) widen(kernel_texels, footprint_texels(hit, dir, *pencil, hit.t));
    Chord chord(hit.p);
    chord.cross(scene_, hit, dir);
    double t = hit.t;
    for (int crossing = 1; crossing < tuning_.max_crossings; ++crossing) {
        hit = scene_.intersect(scene_.spawn_ray(hit, dir), kLightQuery);
        ++tally.rays.light;
        if (!hit.hit_surface()) break;
        t += hit.t;
        if (pencil) {
            // Behind an occluder the deposit is the pencil's kernel convolved with the
            // confusion disc. A disc past sharp_confusion refine_texels needs no refinement
            // (light_pass.h; the cells beside such an edge split their lines instead), so
            // there refining past the disc's width gains nothing, as for a caustic
            // (follow_strongest_branch). Narrower discs, and a diffuse surface the line met
            // first, keep their footprints' cap.
            double disc = options_.confusion ? disc_texels(hit, dir, chord) : 0.0;
            double shrink = disc >= tuning_.sharp_confusion * options_.refine_texels
                                ? options_.refine_texels / disc
                                : 1.0;
            widen(kernel_texels, footprint_texels(hit, dir, *pencil, t) * shrink);
            confusion_texels = std::max(confusion_texels, disc);
        }
        chord.cross(scene_, hit, dir);
        path.surface(hit.surface);
    }
    return first;
}

PencilTracer::BranchProbe PencilTracer::follow_strongest_branch(const Hit& first, Vec3 dir,
                                                                const std::optional<Pencil>& pencil,
                                                                PathHasher& path,
                                                                Tally& tally) const {
    // The pencil's differentials are carried along (zero without a pencil): a wavefront
    // converging onto the diffuse surface at the end is a focus event.
    BranchProbe found;
    path.mark(PathHasher::Mark::Specular);
    Hit hit = first;
    Vec3 d = dir;
    RayDifferentials diff;
    if (pencil) diff.dd = {pencil->du, pencil->dv};
    diff = transfer(diff, d, first.t, first.ng);
    RayDifferentials conf;
    if (options_.confusion) conf = confusion_cone(source_, first.p, dir);
    for (int k = 0; k < kMaxSpecularEvents && hit.hit_surface(); ++k) {
        const Material& m = scene_.material_of(hit.surface);
        const Surface& surf = scene_.surface(hit.surface);
        StrongestTurn turn = strongest_turn(m, hit, d);
        d = turn.d;
        diff = turn.carry(diff, surf);
        conf = turn.carry(conf, surf);
        if (m.type != MaterialType::Mirror)
            path.mark(turn.refracts ? PathHasher::Mark::Refracted : PathHasher::Mark::Reflected);
        hit = scene_.intersect(scene_.spawn_ray(hit, d), kLightQuery);
        ++tally.rays.light;
        path.surface(hit.surface);
        if (!hit.hit_surface()) break;
        double before = cross_section(diff, d, 0), after = cross_section(diff, d, hit.t);
        diff = transfer(diff, d, hit.t, hit.ng);
        conf = transfer(conf, d, hit.t, hit.ng);
        if (scene_.material_of(hit.surface).type != MaterialType::Diffuse) continue;
        found.focus = after < tuning_.convergence_ratio * before;
        Side side = arrival_side(d, hit.ng);
        Vec3 nn = side == kFront ? hit.ng : -hit.ng;
        double signed_area = dot(cross(diff.dp[0], diff.dp[1]), nn);
        found.orientation = signed_area > 0 ? 1 : signed_area < 0 ? -1 : 0;
        int map = sides_.map_index(hit.surface, side);
        if (pencil && map >= 0) {
            double k = tuning_.footprint_sigma;
            double texel = texel_size_[size_t(map)];
            double sigma = minor_sigma({diff.dp[0] * k, diff.dp[1] * k}) / texel;
            // Where the confusion is wider than refine_texels, refining past it gains
            // nothing: the deposit convolves the two, so it is never narrower. (A patch's
            // deposits add up to its luminaire's, as wide as the luminaire's confusion.)
            double floor = minor_sigma({conf.dp[0], conf.dp[1]}) * source_.confusion_scale / texel;
            sigma *= std::min(1.0, options_.refine_texels / std::max(1e-300, floor));
            if (texel > 0 && std::isfinite(texel)) found.kernel_texels = sigma;
        }
        break;
    }
    return found;
}

// The luminaire's image through curved glass or mirrors is the disc of directions at the first
// specular hit p carried through the chain. Its differentials carry it to first order, an
// ellipse about the axis's landing point, but a ball lens bends it by much more than that. In a
// noise-free model of lens-r050 (the luminaire's radius a fifth of its distance; the refracted
// light alone, binned at 0.04), the ellipse misses the exact caustic by relMSE 0.0055, its
// core too bright and its skirt too dim.
//
// So the disc is cut into four pieces by windows max(0, u . w)^2 / |u|^2, w turned by an angle
// of the pencil's own (piece_windows) and then along +-a and +-b; they sum to one. Each piece
// goes through the chain on its own: its axis towards its centroid (kPieceCentroid of the
// radius out), the differentials there, and its share of the power, by its cosine at p. Each
// piece is then mapped to first order about its own centroid. In the same model that leaves
// relMSE 0.0005. Hard quadrants did as well (0.0004) but need straight edges the kernels do not
// have; two pieces with linear windows, (1 +- u . w) / 2, left 0.0034.
//
// Only the strongest branch goes in pieces (the refracted light of a ball lens): the pieces
// follow its chain of choices alone, and the whole disc follows every branch as before but
// leaves that chain's deposit to them. The weak branches (a ball's reflection and its inner
// reflections) stay whole, which keeps the cost down: on room-spheres at 256 x 256 the light
// pass takes 15% longer, against 66% when every branch went in pieces.
//
// Where the chain maps the disc nearly linearly (a luminaire small for its distance) the pieces
// cost rays and deposits for nothing. So the strongest branch is followed
// first, for the axis and for each piece's centroid, to the diffuse surface where they land
// (land), and the pieces are laid only where some centroid lands further from where the
// differentials put it than tuning.piece_bend of the disc's smaller radius there (bent).
constexpr double kPieceMinAngle = 0.005;

// The four pieces' windows, turned by an angle drawn from the pencil's direction: pieces of
// every disc facing the same ways would leave what is left of their error in a pattern of four
// lobes around a caustic (ring RMS up to 1.8% about a ball lens's axis), the same in every
// disc. Turned at random, it averages out over the discs that overlap. The angle comes from
// the direction's bits, not the sample's stream, so it is the same at any thread count.
double piece_turn(Vec3 d) {
    uint64_t h = 0x2545f4914f6cdd1dULL;
    for (double c : {d.x, d.y, d.z}) h = mix64(h ^ std::bit_cast<uint64_t>(c));
    return double(h >> 11) * 0x1.0p-53;
}

using PieceWindows = std::array<std::array<double, 2>, 4>;
// With the caustic discs merged (DiscMerger), the samples of a refined cell take the turn
// of its centre's direction instead (CellSample::turn): their pieces face alike and can merge.
PieceWindows piece_windows(Vec3 d, double quarters) {
    double turn = 0.5 * kPi * (quarters >= 0 ? quarters : piece_turn(d));
    double c = std::cos(turn), s = std::sin(turn);
    return {{{c, s}, {-s, c}, {-c, -s}, {s, -c}}};
}

struct PencilTracer::Landing {
    int surface = -1;
    Vec3 p, n;
    RayDifferentials conf;
    RayDifferentials pencil;  // with a pencil to carry (land's `pencil`)
    uint32_t chain = 0;       // Beam::chain
    int events = 0;
    Rgb throughput{1.0};  // the product of the chain's branch weights
    bool rigid = true;    // every event a reflection, all but the first off flat surfaces
};

PencilTracer::Landing PencilTracer::land(const Hit& first, Vec3 dir, const RayDifferentials* conf,
                                         Tally& tally, const RayDifferentials* pencil,
                                         const Landing* along) const {
    Landing out;
    Hit hit = first;
    Vec3 d = dir;
    RayDifferentials c = conf ? *conf : RayDifferentials{};
    RayDifferentials pen = pencil ? *pencil : RayDifferentials{};
    for (int k = 0; k < kMaxSpecularEvents && hit.hit_surface(); ++k) {
        const Material& m = scene_.material_of(hit.surface);
        if (m.type == MaterialType::Diffuse) {
            out.surface = hit.surface;
            out.p = hit.p;
            out.n = hit.ng;
            out.conf = c;
            out.pencil = pen;
            out.events = k;
            return out;
        }
        // Along another line's chain, the line stops where it cannot follow it: it has more
        // events than the chain, or is totally reflected where the chain refracts.
        std::optional<bool> way;
        if (along) {
            if (k >= along->events) return out;
            way = ((along->chain >> k) & 1u) != 0;
        }
        std::optional<StrongestTurn> taken = turn_at(m, hit, d, way);
        if (!taken) return out;
        const StrongestTurn& turn = *taken;
        d = turn.d;
        out.throughput = out.throughput * turn.weight;
        if (turn.refracts) out.chain |= 1u << k;
        if (turn.refracts || (k > 0 && !is_flat(scene_.surface(hit.surface)))) out.rigid = false;
        if (conf) c = turn.carry(c, scene_.surface(hit.surface));
        if (pencil) pen = turn.carry(pen, scene_.surface(hit.surface));
        // As advance() casts them: a luminaire met on the way absorbs the line.
        hit = scene_.intersect(scene_.spawn_ray(hit, d));
        ++tally.rays.caustic;
        if (conf && hit.hit_surface()) c = transfer(c, d, hit.t, hit.ng);
        if (pencil && hit.hit_surface()) pen = transfer(pen, d, hit.t, hit.ng);
    }
    return out;
}

void PencilTracer::scatter_pieces(const Beam& beam, const Hit& hit, Sink& sink) const {
    const Vec3 d = beam.ray.direction;
    const std::array<Vec3, 2> e = beam.confusion.dd;  // one sigma: half the disc's radius
    // A luminaire under kPieceMinAngle (radians) across, seen from the hit, is mapped by any
    // chain nearly linearly, and the pieces are not looked for.
    if (2 * std::sqrt(std::max(length_squared(e[0]), length_squared(e[1]))) < kPieceMinAngle) {
        scatter_specular(beam, hit, sink);
        return;
    }
    // The centre's landing, with the disc's and the pencil's differentials carried there.
    RayDifferentials cone;
    cone.dd = beam.confusion.dd;
    Landing centre = land(hit, d, &cone, sink.tally, &beam.pencil);
    if (centre.surface < 0) {
        scatter_specular(beam, hit, sink);
        return;
    }
    // Reflections alone: the whole disc is the luminaire's cone, exactly (cone_disc).
    if (centre.rigid && cone_starts(hit)) {
        scatter_specular(beam, hit, sink);
        return;
    }
    const PieceWindows windows = piece_windows(d, shares_turn(beam, centre) ? beam.turn : -1);
    std::array<Vec3, 4> dirs;
    std::array<double, 4> weight{}, length_of{};
    double total = 0;
    double side = dot(d, hit.ng);
    for (size_t k = 0; k < 4; ++k) {
        Vec3 v = d + (e[0] * windows[k][0] + e[1] * windows[k][1]) * (2 * kPieceCentroid);
        length_of[k] = length(v);
        dirs[k] = v / length_of[k];
        // The light through p from the piece's part of the luminaire goes as its cosine there.
        double c = dot(dirs[k], hit.ng) / side;
        weight[k] = c > 0 ? c : 0.0;
        total += weight[k];
    }
    std::array<Rgb, 4> throughput;
    if (!(total > 0) || !bent(hit, windows, dirs, centre, throughput, sink.tally)) {
        scatter_specular(beam, hit, sink);
        return;
    }
    // The whole beam (rest, below) withholds what the centre's chain carries, the power times
    // its branch weights. Each piece goes with its own weights, which differ from the centre's
    // where they change fast across the disc: near the critical angle the pieces' mean
    // transmittance is well under the centre's, and a piece beyond it is totally reflected.
    // Its power is scaled so that the pieces lay what the whole beam withheld, no more and no
    // less; without that, a luminaire sealed in a glass cylinder lost 9% of the light on the
    // floor (tests/sealed_luminaire_test.cpp).
    Rgb carried(0.0);
    for (size_t k = 0; k < 4; ++k) carried += throughput[k] * (weight[k] / total);
    Rgb scale(0.0);
    for (int c = 0; c < 3; ++c)
        if (carried[c] > 0) scale[c] = centre.throughput[c] / carried[c];
    if (!(max_component(scale) > 0)) {
        scatter_specular(beam, hit, sink);
        return;
    }
    ++sink.tally.counts.caustic_pieces;
    // The whole disc's other branches (a ball's reflection, its inner reflections): weak,
    // and laid whole.
    Beam rest = beam;
    rest.chain = centre.chain;
    rest.chain_events = centre.events;
    rest.on_chain = true;
    scatter_specular(rest, hit, sink);
    for (size_t k = 0; k < 4; ++k) {
        if (!(weight[k] > 0)) continue;
        Beam piece = beam;
        piece.chain = centre.chain;
        piece.chain_events = centre.events;
        piece.chain_only = true;
        double share = weight[k] / total;
        piece.share = beam.share * share;
        piece.power = beam.power * scale * share;
        piece.cell_power = beam.cell_power * share;
        piece.window_x = windows[k][0];
        piece.window_y = windows[k][1];
        piece.ray.direction = dirs[k];
        // The disc's direction differentials at the piece's axis: those of
        // normalize(d + 2 (u0 e0 + u1 e1)), taken across it.
        for (size_t i = 0; i < 2; ++i)
            piece.confusion.dd[i] = (e[i] - dirs[k] * dot(dirs[k], e[i])) / length_of[k];
        scatter_specular(piece, hit, sink);
    }
}

// Whether a pencil's pieces take the turn its run of cells shares (CellSample::turn): where the
// centre's disc on the receiver is at least merge_share_ratio of its pencil's footprint sigmas
// across. There a receiver point lies under the discs of many runs, whose turns differ, and
// the lobes of the pieces' errors still average out; the pieces of the run then face alike,
// and can merge (DiscMerger). Below it every pencil keeps its own turn: on the wide
// luminaire's ball lens (tests/caustic_profile_test.cpp), whose discs are mostly under 8
// footprint sigmas, runs of 8 cells sharing one turn everywhere raised the ring RMS from
// 0.0198-0.0201 to 0.0224-0.0248 over three draws of the turns.
bool PencilTracer::shares_turn(const Beam& beam, const Landing& centre) const {
    if (!(beam.turn >= 0) || !options_.disc_merge) return false;
    const Vec3 n = normalize(centre.n);
    auto across = [&](Vec3 v) { return v - n * dot(v, n); };
    double rho =
        2 * minor_sigma(FootprintPair{across(centre.conf.dp[0]), across(centre.conf.dp[1])});
    double sigma = beam.kernel * major_sigma(FootprintPair{across(centre.pencil.dp[0]),
                                                           across(centre.pencil.dp[1])});
    return rho >= tuning_.merge_share_ratio * sigma;
}

// Each piece's centroid followed along the centre's chain: whether some piece lands elsewhere
// than the differentials put it, and every piece's throughput (its branch weights' product;
// zero where it cannot follow the chain).
bool PencilTracer::bent(const Hit& hit, const PieceWindows& windows,
                        const std::array<Vec3, 4>& dirs, const Landing& centre,
                        std::array<Rgb, 4>& throughput, Tally& tally) const {
    const Vec3 n = normalize(centre.n);
    auto across = [&](Vec3 v) { return v - n * dot(v, n); };
    Vec3 a = across(centre.conf.dp[0]), b = across(centre.conf.dp[1]);
    double radius = 2 * minor_sigma(FootprintPair{a, b});
    if (!(radius > 0)) return false;
    bool bends = false;
    for (size_t k = 0; k < 4; ++k) {
        Landing piece = land(hit, dirs[k], nullptr, tally, nullptr, &centre);
        throughput[k] = piece.surface >= 0 ? piece.throughput : Rgb(0.0);
        Vec3 linear = centre.p + (a * windows[k][0] + b * windows[k][1]) * (2 * kPieceCentroid);
        if (piece.surface != centre.surface ||
            length(across(piece.p - linear)) > tuning_.piece_bend * radius)
            bends = true;
    }
    return bends;
}

// Caustics by reflection, exactly. Light from a sphere luminaire reaches a point p of a mirror
// from the directions of a cone of half-angle beta, sin(beta) = R / |p - c|, all of one
// radiance, and leaves it in the reflected cone, a rigid copy; flat mirrors after it copy it
// rigidly again. So a pencil that hits p carries the power E(p) dA_p, and lays it over the
// cone's section on the receiver, weighted by the power through the apex p towards each
// receiver point q: L cos(theta_p) dA_p cos(theta_q) / |q - p|^2, theta_p taken at the first
// mirror. That is a shadow sheet's weight (Splat::perspective) with the mirror's cosine in
// place of the sheet's (Splat::tilt_x), and the sum over the pencils is the mirror's caustic
// with no approximation in the disc: its conic section and its falloff are the luminaire's
// own. (Curved mirrors after the first, and refraction, bend the cone; those chains keep the
// first-order ellipse and its pieces.)
//
// Against quadrature of the mirror image (tests/caustic_cone_test.cpp: three flat mirrors,
// upright, leaning and turned, under luminaires whose radius is 0.2-0.35 of their distance)
// the floor's caustic went from L1 0.039, 0.017 and 0.058 as first-order discs in pieces to
// 0.008, 0.005 and 0.018. Outside a mirror band (a convex mirror, one reflection), against
// quadrature by rays, from 0.051 to 0.035.
namespace {
// The luminaire's image through a refraction near the critical angle. The differentials grow
// there without bound (the Jacobian goes as 1 / cos(theta_t)), so the first-order disc about
// the refracted axis reaches far past the surface's tangent plane on one side, towards
// directions no light leaves in, while the light near grazing is in fact piled up against that
// plane and the rest of the cone is totally reflected. On a floor under a glass cylinder
// those discs crossed the cylinder's own footprint as radial streaks, where only the light
// through its bottom cap can land, and made a bright spot on its axis. So the disc's extent
// towards the surface is held to the room the axis has before it grazes it: the offsets x m
// across the axis, m towards the exit side's normal n_out, stay within tan(90 deg - theta_t).
// A luminaire of radius 0.06 in a capped glass cylinder (sealed_luminaire_test.cpp), the
// floor against light tracing: L1 0.077 -> 0.047 out to r = 3, the axis 2.1 -> 1.4 times too
// bright; holding it to half that room did worse (0.054).
void hold_above_surface(RayDifferentials& conf, Vec3 dir, Vec3 n_out) {
    const double ct = dot(dir, n_out);
    Vec3 m = n_out - dir * ct;
    const double st = length(m);
    if (!(ct > 0) || !(st > 1e-9)) return;
    m = m / st;
    const double a = dot(conf.dd[0], m), b = dot(conf.dd[1], m);
    const double extent = 2 * std::sqrt(a * a + b * b);
    const double room = ct / st;
    if (!(extent > room)) return;
    const double keep = room / extent;
    for (Vec3& dd : conf.dd) dd = dd - m * (dot(dd, m) * (1 - keep));
}
}  // namespace

bool PencilTracer::cone_starts(const Hit& hit) const {
    return options_.caustic_cone && options_.confusion && !source_.lambertian &&
           source_.radius > 0 && options_.confusion_kernel == ConfusionKernel::Disc &&
           scene_.material_of(hit.surface).type == MaterialType::Mirror;
}

void PencilTracer::carry_cone(Beam& child, const Hit& hit, Vec3 n, Vec3 dir, bool refracted) const {
    if (child.from_diffuse || refracted) {
        child.cone = false;
    } else if (child.specular == 1) {
        child.cone = cone_starts(hit);
        child.cone_normal = n;
        child.cone_cos = dot(dir, n);
        child.cone_sin_beta = source_.sin_half_angle(hit.p);
        child.cone_tau = 0;
        if (!(child.cone_cos > 0) || !(child.cone_sin_beta < 1)) child.cone = false;
    } else if (child.cone && is_flat(scene_.surface(hit.surface))) {
        child.cone_normal = reflect(child.cone_normal, n);
    } else {
        child.cone = false;
    }
}

FootprintPair PencilTracer::cone_disc(const Beam& beam, Vec3 d, Vec3 n) const {
    FootprintPair disc = confusion_disc(d, n, beam.cone_tau, beam.cone_sin_beta);
    // The mirror's cosine along the direction d + tan(beta) (u_x w1 + u_y w2) through the apex,
    // over its cosine along the axis and the sheet's cos(psi): 1 + tan(beta) u . (w . n') /
    // cos(theta_p), with n' the first mirror's normal carried on like the light.
    auto [w1, w2] = confusion_frame(d, n);
    double k = disc.tan_beta / beam.cone_cos;
    disc.tilt_x = k * dot(w1, beam.cone_normal);
    disc.tilt_y = k * dot(w2, beam.cone_normal);
    return disc;
}

void PencilTracer::scatter_specular(const Beam& beam, const Hit& hit, Sink& sink) const {
    if (beam.specular >= kMaxSpecularEvents) return;
    const Surface& surf = scene_.surface(hit.surface);
    const Material& m = scene_.material_of(hit.surface);
    Vec3 d = beam.ray.direction;
    double sign = dot(hit.ng, d) < 0 ? 1.0 : -1.0;
    Vec3 n = hit.ng * sign;
    const bool chain_refracts = (beam.chain >> std::min(beam.specular, 31)) & 1u;
    if (beam.chain_only && beam.specular >= beam.chain_events) return;  // off its chain
    auto branch = [&](Vec3 dir, Rgb weight, bool refracted, double eta) {
        bool on_chain = refracted == chain_refracts;
        if (beam.chain_only && !on_chain) return;
        Beam child = beam;
        child.on_chain = beam.on_chain && on_chain;
        child.power = beam.power * weight;
        if (max_component(child.power) < tuning_.min_weight * max_component(beam.cell_power))
            return;
        child.specular = beam.specular + 1;
        if (refracted) {
            child.path |= 1u << std::min(beam.specular, 31);
            child.pencil = refract_differentials(beam.pencil, d, n, eta, dir, surf, sign);
            child.confusion = refract_differentials(beam.confusion, d, n, eta, dir, surf, sign);
            if (beam.has_confusion) hold_above_surface(child.confusion, dir, -n);
        } else {
            child.pencil = reflect_differentials(beam.pencil, d, n, surf, sign);
            child.confusion = reflect_differentials(beam.confusion, d, n, surf, sign);
        }
        child.ray = scene_.spawn_ray(hit, dir);
        carry_cone(child, hit, n, dir, refracted);
        advance(child, sink);
    };
    if (m.type == MaterialType::Mirror) {
        branch(reflect(d, n), m.reflectance, false, 1);
    } else if (m.type == MaterialType::Dielectric) {
        DielectricSplit split = split_dielectric(m, d, hit.ng);
        double eta = sign > 0 ? 1.0 / m.ior : m.ior;
        branch(split.reflected.direction, split.reflected.weight, false, 1);
        if (split.transmitted)
            branch(split.transmitted->direction, split.transmitted->weight, true, eta);
    }
}

// A branch whose mirrors and glass fan its pencil out (a ball's outer reflection and its
// transmitted light towards the rim, where the directions spread without bound; a convex
// mirror) would land as kernels as wide as that fan. They cross what its light has to show: a
// ball's reflection puts nothing in the ball's own shadow, and its rays there are blocked, but
// kernels of sigma 0.9 laid one unit below a lens of radius 0.5 spread 0.008 of irradiance over
// all of that shadow (tests/caustic_profile_test.cpp). The pencils' lattice shows through the
// sheets they make, as spokes around a lens's caustic. Refinement does not see these fans: the
// probes follow the strongest branch, and only to find edges and folds.
//
// So a branch that lands fanned out is traced again as n_u x n_v sub-pencils of its cell,
// along its own turns (chain_only), each from the luminaire with its part of the cell's power
// and its own Fresnel weights. Along each axis of the cell, the fan is the length of the
// branch's direction differential over the pencil's at the luminaire; the sub-pencils make it
// at most `branch_spread` of the pencil's width, or `branch_confusion` of the luminaire's image
// through the chain (the confusion disc's sigma there, over the kernel's sigma per unit of
// extent), whichever is wider: under the luminaire's image a narrower kernel sharpens nothing.
// n is at most `max_branch_split`. A sub-pencil's kernel is widened from its own extent to
// that width, as refinement widens kernels between its levels, so kernels do not jump in
// width from a cell split in two to one split in three. A sub-pencil that meets no mirror or
// glass first, or leaves the branch, carries none of its light, as that part of the cell
// does not. Returns whether the branch was split; its own deposit is then not made.
bool PencilTracer::split_branch(const Beam& beam, Sink& sink) const {
    if (beam.sub_pencil || beam.from_diffuse || beam.chain_only || beam.specular == 0 ||
        !sink.pencil || tuning_.max_branch_split < 2)
        return false;
    const Pencil& pencil = *sink.pencil;
    const CellSample& cell = *sink.cell;
    struct Parts {
        int n = 1;
        double widen = 1;  // the sub-pencil's kernel over its extent's, along this axis
    };
    auto parts = [&](Vec3 dd, Vec3 d0) {
        const double fan = length(dd);
        double width = tuning_.branch_spread * length(d0);
        if (beam.has_confusion && fan > 0) {
            Vec3 e = dd / fan;
            double c0 = dot(beam.confusion.dd[0], e), c1 = dot(beam.confusion.dd[1], e);
            width = std::max(width,
                             tuning_.branch_confusion * std::sqrt(c0 * c0 + c1 * c1) / beam.kernel);
        }
        double ratio = fan / std::max(width, 1e-300);
        Parts p;
        if (!(ratio > 1)) return p;  // narrow enough, or differentials gone to NaN at a graze
        p.n = int(std::clamp(std::ceil(ratio - 1e-9), 1.0, double(tuning_.max_branch_split)));
        if (p.n > 1) p.widen = std::max(1.0, p.n / ratio);
        return p;
    };
    const Parts pu = parts(beam.pencil.dd[0], pencil.du), pv = parts(beam.pencil.dd[1], pencil.dv);
    if (pu.n * pv.n == 1) return false;
    ++sink.tally.counts.split_branches;
    const double cu = cell.cu / pu.n, cv = cell.cv / pv.n;
    for (int a = 0; a < pu.n; ++a)
        for (int b = 0; b < pv.n; ++b) {
            double u = cell.u + cell.cu * ((a + 0.5) / pu.n - 0.5);
            double v = cell.v + cell.cv * ((b + 0.5) / pv.n - 0.5);
            Pencil sub = make_pencil(grid_, u, v, cu, cv);
            Rgb power = source_.cell_power(sub.axis, cu, cv);
            if (max_component(power) <= 0) continue;
            sub.du = sub.du * pu.widen;
            sub.dv = sub.dv * pv.widen;
            Ray ray{source_.origin, sub.axis, INFINITY};
            Hit hit = scene_.intersect(ray, kLightQuery);
            ++sink.tally.rays.caustic;
            if (!hit.hit_surface() || scene_.material_of(hit.surface).type == MaterialType::Diffuse)
                continue;
            Beam part = first_beam(sub, ray, hit, power, beam.kernel, cell);
            part.chain = beam.path;
            part.chain_events = beam.specular;
            part.chain_only = true;
            part.sub_pencil = true;
            part.share = beam.share / (pu.n * pv.n);
            scatter_specular(part, hit, sink);
        }
    return true;
}

void PencilTracer::advance(Beam& beam, Sink& sink) const {
    // Scattered light does meet luminaires, and ends there: they absorb what reaches them,
    // as in the reference path tracer. (Lines from a luminaire's centre pass through them.)
    Hit hit = scene_.intersect(beam.ray);
    ++(beam.from_diffuse ? sink.tally.rays.diffuse : sink.tally.rays.caustic);
    if (!hit.hit_surface()) return;
    Vec3 d = beam.ray.direction;
    double before = cross_section(beam.pencil, d, 0);
    double after = cross_section(beam.pencil, d, hit.t);
    beam.pencil = transfer(beam.pencil, d, hit.t, hit.ng);
    if (beam.has_confusion) beam.confusion = transfer(beam.confusion, d, hit.t, hit.ng);
    beam.cone_tau += hit.t;
    const Material& m = scene_.material_of(hit.surface);
    if (m.type != MaterialType::Diffuse) {
        scatter_specular(beam, hit, sink);
        return;
    }
    if (!beam.from_diffuse && after < tuning_.convergence_ratio * before) sink.converged = true;
    if (beam.on_chain && beam.specular == beam.chain_events) return;  // the pieces' deposit
    if (split_branch(beam, sink)) return;
    Side side = arrival_side(d, hit.ng);
    int map = sides_.map_index(hit.surface, side);
    Vec3 nn = side == kFront ? hit.ng : -hit.ng;
    FootprintPair fp, disc, spread;  // spread: the whole deposit's, as one Gaussian
    bool has_disc = false;
    if (beam.from_diffuse) {
        // The spread of the emitting patch and the ray's cone, convolved.
        fp = combine_footprints({beam.pencil.dp[0], beam.pencil.dp[1]},
                                {beam.confusion.dp[0], beam.confusion.dp[1]}, nn);
    } else {
        double k = beam.kernel;
        fp = {beam.pencil.dp[0] * k, beam.pencil.dp[1] * k};
        if (beam.has_confusion) {
            // The luminaire's image through the chain: the disc its 1-sigma differentials
            // carry (twice them), or the Gaussian of its variance.
            FootprintPair conf{beam.confusion.dp[0], beam.confusion.dp[1]};
            if (options_.confusion_kernel == ConfusionKernel::Disc) {
                if (beam.cone) {
                    disc = cone_disc(beam, d, nn);
                    ++sink.tally.counts.caustic_cones;
                } else {
                    disc = {conf.a * 2.0, conf.b * 2.0};
                    disc.window_x = beam.window_x;
                    disc.window_y = beam.window_y;
                }
                has_disc = true;
                spread = combine_footprints(fp, conf, nn);
            } else {
                fp = combine_footprints(fp, conf, nn);
            }
        }
    }
    if (!has_disc) spread = fp;
    const FootprintPair* disc_or_none = has_disc ? &disc : nullptr;
    if (map >= 0) {
        const bool merged = has_disc && !beam.from_diffuse && sink.merger &&
                            sink.merger->offer(map, hit, nn, beam.power, fp, disc, sink.tally);
        if (!merged) {
            Walls walls = walls_near(hit, map, nn, kernel_reach(fp, disc_or_none), sink.tally);
            add(*indirect_, map, hit, beam.power, fp, sink.list, walls, disc_or_none,
                beam.from_diffuse);
            // The copy --maps-out shows alone (not read by the eye pass).
            if (IlluminationMaps* part = beam.from_diffuse ? interreflection_part_ : caustic_part_)
                add(*part, map, hit, beam.power, fp, sink.list, walls, disc_or_none,
                    beam.from_diffuse);
        }
        LightPassCounts& c = sink.tally.counts;
        if (beam.from_diffuse) {
            ++c.diffuse_splats;
            c.diffuse_power += beam.power;
        } else {
            ++c.caustic_splats;
            if (merged) ++c.caustic_merged;
            c.caustic_power += beam.power;
            sink.out.caustic = true;
        }
    }
    if (beam.bounce < options_.bounces) {
        Rgb power = beam.power;
        if (!beam.from_diffuse || beam.specular > 0) {
            // Glass splits a beam into branches that all land (a crystal, many weak ones; an
            // interreflection ray meeting a glass ball, its reflection and its refraction);
            // those under a quarter of what the beam set out with go on diffusely only by
            // Russian roulette, so glass does not multiply the interreflection's chains.
            double q = std::min(1.0, 4 * max_component(beam.power) /
                                         std::max(1e-300, max_component(beam.cell_power)));
            // A pencil's landing, besides: a refined sample's share is 4^-depth of its initial
            // cell's, as in trace(); a piece of the luminaire's disc shoots with its share of
            // the probability; and the cell shoots with the same probability as a diffuse
            // first hit (the budget of diffuse rays counts the cells whose first hit is
            // specular too, light_pass.cpp), standing for 1 / p cells' worth of surface as
            // there.
            if (!beam.from_diffuse)
                q = beam.share * shoot_probability_ * std::ldexp(q, -2 * beam.depth);
            if (sink.rng.uniform() >= q) return;
            power = power / q;
            if (!beam.from_diffuse) {
                double widen = 1 / std::sqrt(shoot_probability_);
                spread = {spread.a * widen, spread.b * widen};
            }
        }
        shoot_diffuse(hit, nn, spread, power, m.reflectance, beam.bounce + 1, std::nullopt, sink);
    }
}

// Interreflection: a cosine-distributed ray carrying the reflected power. Its kernel
// convolves two spreads, both widened to hold `diffuse_overlap` neighbours (density
// estimation): the patch it leaves (the footprint `origin` of the light that arrived), which
// bounds kernels near corners and contacts, and the solid angle it stands for,
// pi / (N cos theta) for N rays of this luminaire's diffuse shooting, which sets them far away.
void PencilTracer::shoot_diffuse(const Hit& hit, Vec3 n, const FootprintPair& origin, Rgb incoming,
                                 Rgb rho, int bounce, std::optional<CellSample::Position> stratum,
                                 Sink& sink) const {
    Rgb power = incoming * rho;
    if (max_component(power) <= 0) return;
    if (bounce > 1) {
        // Russian roulette on the reflectance: survivors carry power / q.
        double q = std::min(1.0, max_component(rho));
        if (sink.rng.uniform() >= q) return;
        power = power / q;
    }
    Vec2 u = sink.rng.uniform2();
    if (stratum) {
        // First bounce: stratify over 8 x 8 blocks of neighbouring cells, each cell a stratum
        // of the hemisphere (scrambled per block so strata do not line up).
        int i = stratum->i, j = stratum->j;
        uint64_t block = mix64(uint64_t(i / 8) * 0x9e3779b97f4a7c15ULL + uint64_t(j / 8));
        int k = int((uint64_t((i % 8) * 8 + (j % 8)) + block) % 64);
        u = Vec2((k % 8 + u.x) / 8, (k / 8 + u.y) / 8);
    }
    Vec3 dir = sample_cosine_hemisphere(n, u);
    double cos = std::max(dot(dir, n), 0.05);
    double omega = kPi / (diffuse_rays_ * cos);
    double widen = std::sqrt(tuning_.diffuse_overlap / (2 * kPi));
    double sigma = widen * std::sqrt(omega);
    auto e = across(dir);
    Beam beam;
    beam.ray = scene_.spawn_ray(hit, dir);
    // The origin's spread is carried with no direction offset: it is moved along the ray and
    // laid on the receiver's plane like any paraxial offset.
    beam.pencil.dp = {origin.a * widen, origin.b * widen};
    beam.confusion.dd = {e[0] * sigma, e[1] * sigma};
    beam.has_confusion = true;
    beam.from_diffuse = true;
    beam.power = beam.cell_power = power;
    beam.bounce = bounce;
    advance(beam, sink);
}

}  // namespace penumbra
