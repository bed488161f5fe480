#include "lightpass/light_pass.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>

#include "core/parallel.h"
#include "core/rng.h"
#include "lightpass/pencil.h"
#include "lightpass/pencil_tracer.h"

namespace penumbra {

namespace {

// A grid of cells over the (u, v) directions of the unit square: nu rows of nv cells, v (phi)
// wrapping around. Owns the index and wrap arithmetic of the light pass's per-cell arrays.
struct Grid {
    int nu = 1, nv = 1;
    int64_t cells() const { return int64_t(nu) * nv; }
    bool has_row(int i) const { return i >= 0 && i < nu; }
    int wrap(int j) const { return ((j % nv) + nv) % nv; }
    // Cell (i, j), j already in [0, nv).
    size_t index(int i, int j) const { return size_t(i) * size_t(nv) + size_t(j); }
    // Cell (i, j) for any j: v wraps around.
    size_t wrapped(int i, int j) const { return index(i, wrap(j)); }
    // The grid of this grid's corners: nu + 1 rows of nv (v wraps around).
    Grid corners() const { return {nu + 1, nv}; }
};

// Equal-solid-angle cells: v spans phi's 2 pi and u spans z's 2, so twice as many columns as
// rows keeps cells roughly square at the equator.
Grid grid_for(int64_t pencils) {
    Grid g;
    // render's limits keep pencils far below this; the clamp keeps nv = 2 nu an int regardless.
    double nu = std::clamp(std::round(std::sqrt(double(pencils) / 2)), 1.0, double(kMaxGridRows));
    g.nu = int(nu);
    g.nv = 2 * g.nu;
    return g;
}

// The feeler pass (ALGORITHM.md 3.2): one ray per block of feeler_block x feeler_block cells.
// A block is sampled in full if its feeler, or a neighbour's, met geometry, so silhouettes
// between feelers survive.
struct Feeler {
    int block = 8;
    Grid blocks;
    std::vector<uint8_t> active;
    int diffuse_hits = 0, specular_hits = 0, rays = 0;

    Feeler(const TraceableScene& scene, const PencilSource& source, const Frame& frame, Grid g,
           int block_size, bool enabled)
        : block(std::max(1, block_size)) {
        blocks = {(g.nu + block - 1) / block, (g.nv + block - 1) / block};
        std::vector<uint8_t> hit(size_t(blocks.cells()), 0);
        for (int i = 0; i < blocks.nu; ++i)
            for (int j = 0; j < blocks.nv; ++j) {
                // The block's centre, in the fine grid's parameters.
                double u = std::min(1.0, (i + 0.5) * block / g.nu);
                double v = std::min(1.0, (j + 0.5) * block / g.nv);
                Hit h = scene.intersect(
                    Ray{source.origin, frame.to_world(sphere_direction(u, v)), INFINITY},
                    RayQuery{true});
                ++rays;
                if (h.hit_surface()) {
                    hit[blocks.index(i, j)] = 1;
                    if (scene.material_of(h.surface).type == MaterialType::Diffuse)
                        ++diffuse_hits;
                    else
                        ++specular_hits;
                }
            }
        // Blocks wholly behind a one-sided luminaire emit nothing: their corners and centre
        // all face away (a block spans a few degrees, so a sliver of a cell can slip by, and
        // carries cos of about zero).
        std::vector<uint8_t> emits(hit.size(), 1);
        if (source.lambertian && !source.two_sided)
            for (int i = 0; i < blocks.nu; ++i)
                for (int j = 0; j < blocks.nv; ++j) {
                    bool any = false;
                    for (double di : {0.0, 0.5, 1.0})
                        for (double dj : {0.0, 0.5, 1.0}) {
                            double u = std::min(1.0, (i + di) * block / g.nu);
                            double v = std::min(1.0, (j + dj) * block / g.nv);
                            any = any || source.emits(frame.to_world(sphere_direction(u, v)));
                        }
                    emits[blocks.index(i, j)] = any;
                }
        active.assign(hit.size(), enabled ? 0 : 1);
        for (int i = 0; i < blocks.nu; ++i)
            for (int j = 0; j < blocks.nv; ++j) {
                bool any = !enabled;
                for (int di = -1; di <= 1 && !any; ++di)
                    for (int dj = -1; dj <= 1 && !any; ++dj)
                        any = blocks.has_row(i + di) && hit[blocks.wrapped(i + di, j + dj)] != 0;
                active[blocks.index(i, j)] = any && emits[blocks.index(i, j)];
            }
    }
    bool sampled(int i, int j) const { return active[blocks.index(i / block, j / block)] != 0; }
    double diffuse_fraction() const { return rays ? double(diffuse_hits) / rays : 0; }
    double specular_fraction() const { return rays ? double(specular_hits) / rays : 0; }
};

// The refinement field (ALGORITHM.md 4): how narrow kernels should be around the events the
// probes found. At an event cell kernels are f = 2^-L of the initial grid's (L levels, capped
// where they would shrink below about `refine_texels` texels); away from it they widen back
// to f = 1 over `grading` cells, as f^2 = f_e^2 + (1 - f_e^2) S(d / grading), with d the
// distance to the event's cell in initial cells and S the smoothstep of least curvature,
// 2 t^2 up to t = 1/2 and 1 - 2 (1 - t)^2 after. Where events are near each other the
// smallest f wins.
//
// Why so gradual: kernels of different widths do not sum to a flat field where they meet.
// Halving the width from one cell to the next leaves ripples of about +-16% of the local
// light; the ratio form's O / U cancels them in shadows, but nothing normalises a caustic.
// A width that changes smoothly leaves instead a bias of the order of (sigma^2)'' / 2 (the
// variable-bandwidth term of kernel density estimation), a few percent here: where the
// smallest f switches from one event to another, f has a crease and the bias peaks
// (Adaptive.RefinedKernelsMeetWithoutRipples measures it).
// The event found at one cell of the initial grid: the levels of refinement it asks for
// (0: none), what kind it is, and whether kernels widen back over the long grading.
struct CellEvent {
    uint8_t level = 0;
    SpotKind kind = SpotKind::EdgeAdded;
    bool gradual = false;
    bool caustic = false;  // on a specular path: widens back over `caustic_grading`
    bool split = false;    // a shadow edge under a wide disc: split_shadow beside it
};

// The pole of a luminaire's direction grid. The grid is uniform in cos theta, so near its
// poles the cells are long thin wedges and the first rows span several degrees (6 degrees at
// 2^18 light rays): a lens seen there is sampled by a few wide rings of cells, and its
// caustic came out a quarter off (tests/caustic_profile_test.cpp). So the pole goes along the
// axis (z, x or y) whose two poles see the least geometry: directions within 15 degrees of
// each pole are cast, and each hit counts 1 / t^2 (the solid angle density of the surface it
// meets). z, the grid as it always was, is kept unless another axis sees under half of it.
Frame grid_frame(const TraceableScene& scene, Vec3 origin) {
    const Vec3 axes[3] = {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}};
    const double cos_cone = std::cos(15 * kPi / 180);
    const int n = 16;  // n x 2n directions per pole
    double cost[3] = {0, 0, 0};
    for (int a = 0; a < 3; ++a)
        for (double sign : {1.0, -1.0}) {
            Frame f(axes[a] * sign);
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < 2 * n; ++j) {
                    double c = 1 - (1 - cos_cone) * (i + 0.5) / n, s = std::sqrt(1 - c * c);
                    double phi = 2 * kPi * (j + 0.5) / (2 * n);
                    Vec3 d = f.to_world({s * std::cos(phi), s * std::sin(phi), c});
                    Hit h = scene.intersect(Ray{origin, d, INFINITY}, RayQuery{true});
                    if (h.hit_surface()) cost[a] += 1 / std::max(h.t * h.t, 1e-12);
                }
        }
    int best = 0;
    for (int a = 1; a < 3; ++a)
        if (cost[a] < 0.5 * cost[0] && cost[a] < cost[best]) best = a;
    // Cyclic, so the frame is a rotation and z maps to itself exactly.
    const Vec3 s[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, t[3] = {{0, 1, 0}, {0, 0, 1}, {1, 0, 0}};
    return Frame(s[best], t[best], axes[best]);
}

class RefinementField {
  public:
    struct Event {
        double u, v;  // the event cell's centre, in initial cells, v unwrapped
        double f2;    // its f^2
        double grading;
        SpotKind kind;
        bool split;
    };

    // `long_grading` and `short_grading`: cells over which kernels widen back, for events
    // that need it gradual and for those that do not; `caustic_grading` for caustics.
    RefinementField(Grid g, double long_grading, double short_grading, double caustic_grading,
                    int max_level)
        : grid_(g),
          long_(std::max(1e-9, long_grading)),
          short_(std::max(1e-9, short_grading)),
          caustic_(std::max(1e-9, caustic_grading)),
          max_level_(max_level) {}

    void build(std::vector<CellEvent> events, int threads) {
        events_ = std::move(events);
        near_.assign(events_.size(), 0);
        if (std::none_of(events_.begin(), events_.end(),
                         [](const CellEvent& e) { return e.level; }))
            return;
        // Cells within reach of an event: a separable dilation (v wraps around), each axis by
        // a running count over the window, so a cell costs the same whatever the reach.
        const int reach = this->reach();
        std::vector<uint8_t> rows(events_.size(), 0);
        // Along u, in blocks of columns (each row of a block is contiguous).
        constexpr int kBlock = 64;
        const int blocks = (grid_.nv + kBlock - 1) / kBlock;
        parallel_for(size_t(blocks), threads, [&](size_t b) {
            const int j0 = int(b) * kBlock, j1 = std::min(grid_.nv, j0 + kBlock);
            std::vector<int> count(size_t(j1 - j0), 0);
            auto add = [&](int i, int sign) {
                if (!grid_.has_row(i)) return;
                for (int j = j0; j < j1; ++j)
                    if (events_[grid_.index(i, j)].level) count[size_t(j - j0)] += sign;
            };
            for (int i = -reach; i < reach; ++i) add(i, 1);
            for (int i = 0; i < grid_.nu; ++i) {
                add(i + reach, 1);  // the window is now [i - reach, i + reach]
                for (int j = j0; j < j1; ++j) rows[grid_.index(i, j)] = count[size_t(j - j0)] > 0;
                add(i - reach, -1);
            }
        });
        // Along v, round the wrap: a window of 2 reach + 1 cells, or the whole row.
        parallel_for(size_t(grid_.nu), threads, [&](size_t i) {
            const int n = grid_.nv, w = std::min(2 * reach + 1, n);
            const uint8_t* r = &rows[grid_.index(int(i), 0)];
            uint8_t* out = &near_[grid_.index(int(i), 0)];
            if (w == n) {
                bool any = std::any_of(r, r + n, [](uint8_t x) { return x != 0; });
                std::fill(out, out + n, uint8_t(any));
                return;
            }
            int count = 0;
            for (int d = -reach; d <= reach; ++d) count += r[grid_.wrap(d)];
            for (int j = 0; j < n; ++j) {
                out[j] = count > 0;
                count += r[grid_.wrap(j + reach + 1)] - r[grid_.wrap(j - reach)];
            }
        });
    }

    bool near(int i, int j) const { return near_[grid_.index(i, j)] != 0; }

    // The events that can matter inside initial cell (i, j).
    std::vector<Event> events_near(int i, int j) const {
        std::vector<Event> out;
        int reach = this->reach();
        for (int di = -reach; di <= reach; ++di) {
            int ii = i + di;
            if (!grid_.has_row(ii)) continue;
            for (int dj = -reach; dj <= reach; ++dj) {
                const CellEvent& e = events_[grid_.wrapped(ii, j + dj)];
                if (!e.level) continue;
                double f = std::ldexp(1.0, -int(e.level));
                double grading = e.caustic ? caustic_ : e.gradual ? long_ : short_;
                out.push_back({ii + 0.5, j + dj + 0.5, f * f, grading, e.kind, e.split});
            }
        }
        return out;
    }

    // The smallest f over the rectangle centred at (u, v) with half extents (hu, hv), in
    // initial cells, and the kind of the event that sets it.
    struct Width {
        double f = 1;
        SpotKind kind = SpotKind::EdgeAdded;
    };
    Width f_min(const std::vector<Event>& events, double u, double v, double hu, double hv) const {
        double best = 1;
        SpotKind kind = SpotKind::EdgeAdded;
        for (const Event& e : events) {
            double gu = std::max(0.0, std::abs(u - e.u) - hu - 0.5);
            double gv = std::max(0.0, std::abs(v - e.v) - hv - 0.5);
            double t = std::min(1.0, std::sqrt(gu * gu + gv * gv) / e.grading);
            double s = t < 0.5 ? 2 * t * t : 1 - 2 * (1 - t) * (1 - t);
            double f2 = e.f2 + (1 - e.f2) * s;
            if (f2 < best) {
                best = f2;
                kind = e.kind;
            }
        }
        return {std::sqrt(best), kind};
    }

    // Whether the point (u, v) lies in an edge event's cell or one of its eight neighbours:
    // where a shadow's edge can cross a cell (PencilTracer::split_shadow).
    bool beside_edge(const std::vector<Event>& events, double u, double v) const {
        for (const Event& e : events)
            if (e.split && std::abs(u - e.u) < 1.5 && std::abs(v - e.v) < 1.5) return true;
        return false;
    }

    int max_level() const { return max_level_; }

  private:
    int reach() const { return int(std::ceil(std::max({long_, short_, caustic_}))) + 1; }

    Grid grid_;
    double long_, short_, caustic_;
    int max_level_;
    std::vector<CellEvent> events_;
    std::vector<uint8_t> near_;
};

// Samples a cell of the initial grid (ALGORITHM.md 4). Far from events it is one pencil.
// Near them it is split as a quadtree wherever its spacing is wider than the field's f, each
// child carrying a quarter of its parent's power, so the total is unchanged; every sample's
// kernels are f at its centre, in its own spacing (between 1 and about 2.8 times the usual
// footprint). Deciding before tracing means no sample's deposits ever have to be thrown away;
// the splat list still holds each sample's whole ray tree until the sample is done.
// Cells along a row that offer their caustic pieces one turn (CellSample::turn).
constexpr int kTurnRun = 8;

class AdaptiveSampler {
  public:
    // `block`: the side of the blocks the first sweep walks (LightPassTuning::merge_block).
    AdaptiveSampler(const PencilTracer& tracer, const RenderSettings& options, Grid g,
                    const RefinementField* field, int block)
        : tracer_(tracer), options_(options), grid_(g), field_(field), block_(block) {}

    // `merger`, if given, takes the caustic discs it can merge (PencilTracer::DiscMerger).
    void sample_cell(int i, int j, Tally& tally, PencilTracer::DiscMerger* merger = nullptr) const {
        std::vector<RefinementField::Event> events;
        if (field_ && field_->near(i, j)) events = field_->events_near(i, j);
        sample(i, j, 0, events, i, j, tally, merger);
    }

  private:
    // Cell (iu, iv) of the grid refined `depth` times (2^depth finer than the initial grid).
    void sample(int64_t iu, int64_t iv, int depth, const std::vector<RefinementField::Event>& ev,
                int i, int j, Tally& tally, PencilTracer::DiscMerger* merger) const {
        double scale = std::ldexp(1.0, -depth);
        // Centre and half extent in initial cells.
        double pu = (double(iu) + 0.5) * scale, pv = (double(iv) + 0.5) * scale;
        double kernel = 1;
        SpotKind added = SpotKind::EdgeAdded;
        bool split = false;
        if (!ev.empty()) {
            if (depth < field_->max_level() &&
                scale > field_->f_min(ev, pu, pv, 0.5 * scale, 0.5 * scale).f * (1 + 1e-9)) {
                if (first_sweep()) ++tally.counts.refined_cells;
                for (int k = 0; k < 4; ++k)
                    sample(2 * iu + (k & 1), 2 * iv + (k >> 1), depth + 1, ev, i, j, tally, merger);
                return;
            }
            RefinementField::Width w = field_->f_min(ev, pu, pv, 0, 0);
            kernel = w.f / scale;
            added = w.kind;
            split = field_->beside_edge(ev, pu, pv);
        }
        CellSample cell;
        cell.cu = scale / grid_.nu;
        cell.cv = scale / grid_.nv;
        cell.u = pu / grid_.nu;
        cell.v = pv / grid_.nv;
        cell.kernel_scale = kernel;
        cell.depth = depth;
        if (depth == 0) cell.initial = CellSample::Position{i, j};
        cell.report_convergence = options_.adaptive && depth < options_.max_refine;
        // One stream per cell at every depth.
        cell.stream = mix64(uint64_t(depth) * 0x9e3779b97f4a7c15ULL + uint64_t(iu)) ^ uint64_t(iv);
        cell.split_shadow = split;
        // With merged caustics, the cells of a block of the first sweep's walk (merge_block,
        // or a run of kTurnRun along the row where the walk goes by rows) offer their pieces
        // one turn, their middle cell's (CellSample::turn), refined children with them.
        if (options_.disc_merge) {
            const int b = block_ > 1 ? block_ : kTurnRun;
            const int mid_j = (j / b) * b + b / 2;
            const int mid_i = block_ > 1 ? std::min((i / b) * b + b / 2, grid_.nu - 1) : i;
            cell.turn =
                piece_turn(tracer_.direction((mid_i + 0.5) / grid_.nu, (mid_j + 0.5) / grid_.nv));
        }
        Rng rng(options_.seed, 0x6c69676874ULL + tracer_.source().key, cell.stream);
        SplatList list;
        SampleOutcome out = tracer_.trace(cell, rng, list, tally, merger);
        list.apply(options_.kernel);
        if (!first_sweep()) return;
        ++tally.counts.samples;
        if (options_.keep_spots && out.hit) {
            SpotKind kind = depth > 0     ? added
                            : out.caustic ? SpotKind::Caustic
                            : out.shadow  ? SpotKind::Shadow
                                          : SpotKind::Lit;
            tally.spots.push_back({float(cell.u), float(cell.v), float(cell.cu), float(cell.cv),
                                   kind, uint8_t(depth)});
        }
    }

    // The second sweep retraces the cells of the first: they are counted once.
    bool first_sweep() const { return tracer_.sweep() != Sweep::Unoccluded; }

    const PencilTracer& tracer_;
    const RenderSettings& options_;
    Grid grid_;
    const RefinementField* field_;
    int block_;
};

// What the probe found at one cell of the initial grid (ALGORITHM.md 4).
struct CellProbe {
    PathSummary centre;
    uint8_t cap = 0;  // levels of refinement worth having: 0 needs no corners traced
    int8_t orientation = 0;
    bool edge = false;
    float confusion_texels = 0;
    bool gradual = false;
    bool specular = false;  // the centre's or a corner's path goes through mirrors or glass
    bool split = false;     // an edge under a disc too wide to refine further for
};

// The probe at every sampled cell's centre; its rays are counted in `rows`.
std::vector<CellProbe> probe_cells(const PencilTracer& tracer, const Feeler& feeler, Grid grid,
                                   const RenderSettings& options, const Deadline& deadline,
                                   std::vector<Tally>& rows) {
    std::vector<CellProbe> cells(size_t(grid.cells()));
    double cu = 1.0 / grid.nu, cv = 1.0 / grid.nv;
    parallel_for(size_t(grid.nu), options.threads, [&](size_t i) {
        if (deadline.expired()) return;  // no refinement for rows not probed in time
        for (int j = 0; j < grid.nv; ++j) {
            if (!feeler.sampled(int(i), j)) continue;
            if (!tracer.source().emits(tracer.direction((i + 0.5) * cu, (j + 0.5) * cv))) continue;
            Probe p = tracer.probe((i + 0.5) * cu, (j + 0.5) * cv, cu, cv, rows[i]);
            CellProbe& c = cells[grid.index(int(i), j)];
            // Halving the cell halves the kernel: levels until it is about refine_texels
            // texels.
            double levels =
                std::isfinite(p.kernel_texels)
                    ? std::floor(std::log2(std::max(1.0, p.kernel_texels / options.refine_texels)))
                    : options.max_refine;
            c.cap = uint8_t(std::clamp<double>(levels, 0, options.max_refine));
            c.centre = p.centre;
            c.orientation = int8_t(p.orientation);
            c.confusion_texels = float(p.confusion_texels);
        }
    });
    return cells;
}

// The grid's corners, each traced once for the four cells that share it, where one of them
// is worth refining. Their rays are added to `rays`.
std::vector<PathSummary> probe_corners(const PencilTracer& tracer, Grid grid,
                                       const std::vector<CellProbe>& cells, int threads,
                                       size_t surfaces, RayCounts& rays) {
    Grid corners = grid.corners();
    std::vector<uint8_t> need(size_t(corners.cells()), 0);
    for (int i = 0; i < grid.nu; ++i)
        for (int j = 0; j < grid.nv; ++j)
            if (cells[grid.index(i, j)].cap > 0)
                for (int c = 0; c < 4; ++c) need[corners.wrapped(i + (c & 1), j + (c >> 1))] = 1;
    std::vector<PathSummary> out(need.size());
    std::vector<Tally> rows(size_t(corners.nu), Tally(surfaces));
    double cu = 1.0 / grid.nu, cv = 1.0 / grid.nv;
    parallel_for(size_t(corners.nu), threads, [&](size_t ci) {
        for (int cj = 0; cj < corners.nv; ++cj) {
            size_t c = corners.index(int(ci), cj);
            if (need[c]) out[c] = tracer.probe_corner(tracer.direction(ci * cu, cj * cv), rows[ci]);
        }
    });
    for (const Tally& t : rows) rays += t.rays;
    return out;
}

// Edges: the centre ray of a cell and one of its four corner rays meet different sequences
// of surfaces. Counted in `rows`.
void mark_edges(Grid grid, std::vector<CellProbe>& cells, const std::vector<PathSummary>& corners,
                const RenderSettings& options, const LightPassTuning& tuning,
                std::vector<Tally>& rows) {
    Grid cg = grid.corners();
    // The widest confusion disc of a cell's shadow line and its four neighbours', in texels.
    std::vector<float> conf(cells.size(), 0);
    parallel_for(size_t(grid.nu), options.threads, [&](size_t i) {
        for (int j = 0; j < grid.nv; ++j) {
            float w = cells[grid.index(int(i), j)].confusion_texels;
            for (int d = -1; d <= 1; d += 2) {
                w = std::max(w, cells[grid.wrapped(int(i), j + d)].confusion_texels);
                if (grid.has_row(int(i) + d))
                    w = std::max(w, cells[grid.wrapped(int(i) + d, j)].confusion_texels);
            }
            conf[grid.index(int(i), j)] = w;
        }
    });
    const int extra = int(std::lround(std::log2(1 / tuning.shadow_refine)));
    parallel_for(size_t(grid.nu), options.threads, [&](size_t i) {
        for (int j = 0; j < grid.nv; ++j) {
            CellProbe& cell = cells[grid.index(int(i), j)];
            if (cell.cap == 0) continue;
            bool specular = cell.centre.specular;
            for (int c = 0; c < 4; ++c) {
                const PathSummary& o = corners[cg.wrapped(int(i) + (c & 1), j + (c >> 1))];
                specular = specular || o.specular;
                if (o.hash != cell.centre.hash && (o.layered || cell.centre.layered))
                    cell.edge = true;
            }
            if (cell.edge) ++rows[i].counts.edge_events;
            // Without a U to divide by, a caustic (or a shadow in the paper's
            // negative form) shows any unevenness of mixed kernel widths; so does a
            // shadow whose confusion disc makes O's kernels wider than U's. An edge under
            // a disc of a few texels also refines further: its deposits are wide whatever
            // the pencil's width, and the pencil's own blur widens its sharp penumbra.
            double c = cell.edge ? conf[grid.index(int(i), j)] : 0.0;
            if (c >= options.refine_texels && c < tuning.sharp_confusion * options.refine_texels)
                cell.cap = uint8_t(std::min(int(cell.cap) + extra, options.max_refine));
            cell.specular = specular;
            cell.gradual = specular || options.shadow_form == ShadowForm::Negative ||
                           c >= tuning.gradual_confusion * options.refine_texels;
            cell.split = c >= tuning.sharp_confusion * options.refine_texels;
        }
    });
}

// The events of every cell: its edges, and with `refine_focus` its folds (neighbours on the
// same specular path whose footprints have opposite orientations: the caustic surface
// crosses the receiver between them).
std::vector<CellEvent> events_of(Grid grid, const std::vector<CellProbe>& cells, bool refine_focus,
                                 int threads) {
    std::vector<CellEvent> events(cells.size());
    auto fold = [&](const CellProbe& c, int ii, int jj) {
        if (!grid.has_row(ii)) return false;
        const CellProbe& o = cells[grid.wrapped(ii, jj)];
        return c.orientation != 0 && o.orientation == -c.orientation &&
               o.centre.hash == c.centre.hash;
    };
    parallel_for(size_t(grid.nu), threads, [&](size_t i) {
        for (int j = 0; j < grid.nv; ++j) {
            size_t k = grid.index(int(i), j);
            const CellProbe& c = cells[k];
            int ii = int(i);
            bool focus = refine_focus && (fold(c, ii - 1, j) || fold(c, ii + 1, j) ||
                                          fold(c, ii, j - 1) || fold(c, ii, j + 1));
            if (!c.edge && !focus) continue;
            events[k] = {c.cap, c.edge ? SpotKind::EdgeAdded : SpotKind::FocusAdded,
                         c.gradual || focus, c.specular || focus, c.edge && c.split};
        }
    });
    return events;
}

// Finds the illumination events of one luminaire's initial grid (ALGORITHM.md 4) and builds
// the refinement field from them.
void find_events(const PencilTracer& tracer, const Feeler& feeler, Grid grid,
                 const RenderSettings& options, const LightPassTuning& tuning,
                 const Deadline& deadline, std::vector<Tally>& rows, RayCounts& corner_rays,
                 RefinementField& field) {
    std::vector<CellProbe> cells = probe_cells(tracer, feeler, grid, options, deadline, rows);
    std::vector<PathSummary> corners = probe_corners(tracer, grid, cells, options.threads,
                                                     rows.front().by_surface.size(), corner_rays);
    mark_edges(grid, cells, corners, options, tuning, rows);
    field.build(events_of(grid, cells, tuning.refine_focus, options.threads), options.threads);
}

}  // namespace

int64_t light_pass_cells(int64_t light_rays) { return grid_for(light_rays).cells(); }

double light_pass_grid_bytes(int64_t light_rays, bool record_spots) {
    // find_events keeps, per initial cell: its CellProbe, a corner's PathSummary and the
    // refinement field's levels, kinds and flags (8 bytes); spots add a sample.
    double per_cell = double(sizeof(CellProbe) + sizeof(PathSummary)) + 8 +
                      (record_spots ? double(sizeof(SpotSample)) : 0);
    double nu = std::max(1.0, std::round(std::sqrt(double(light_rays) / 2)));
    return 2 * nu * nu * per_cell;
}

namespace {

// One grid of pencils to trace: a source of luminaire `light`, and its direction grid. A
// planar luminaire's patches share its light_rays: each of its P patches gets light_rays / P
// pencils that carry power, on a sphere grid twice that for a one-sided luminaire (whose back
// half is skipped).
struct SourceGrid {
    size_t light;
    PencilSource source;
    Grid grid;
    size_t sources;  // of its luminaire
};

std::vector<SourceGrid> source_grids(const TraceableScene& scene, const RenderSettings& options) {
    std::vector<SourceGrid> out;
    const auto& lights = scene.luminaires();
    for (size_t li = 0; li < lights.size(); ++li) {
        std::vector<PencilSource> sources = pencil_sources(lights[li], options.area_patches);
        for (size_t k = 0; k < sources.size(); ++k) {
            PencilSource& src = sources[k];
            // The first source of each luminaire keeps the key it always had.
            src.key = uint64_t(li) + (k == 0 ? 0 : (uint64_t(k) << 32));
            src.sealed = lights[li].sealed;
            double pencils = double(options.light_rays);
            if (src.lambertian)
                pencils = pencils / double(sources.size()) * (src.two_sided ? 1.0 : 2.0);
            out.push_back(
                {li, src, grid_for(int64_t(std::max(2.0, std::round(pencils)))), sources.size()});
        }
    }
    return out;
}

}  // namespace

namespace {

// The tiles of where O's deposits can be read (the ratio form's two sweeps), in level-0 texels:
// finer tiles keep fewer of U's deposits far from a shadow, and cost a byte per tile.
constexpr int kReachTile = 8;

// One source grid's pass: its pencil tracer, feeler, refinement field and sampler, kept for both
// sweeps of the ratio form (PencilTracer's Sweep), and which rows its first sweep did.
struct SourceRun {
    // The feeler's view also sizes the interreflection kernels. A luminaire's patches share
    // its interreflection rays, and their kernels are sized for all of them: the patches'
    // deposits add up to one density estimate. `rays` of them, each diffuse hit shooting with
    // probability `shoot`.
    struct DiffuseBudget {
        double rays, shoot;
    };
    static DiffuseBudget diffuse_budget(const LightPassTuning& tuning, const SourceGrid& g,
                                        const Feeler& feeler, bool caustics) {
        double hits = double(g.grid.cells()) * feeler.diffuse_fraction();
        // A cell whose first hit is a mirror or glass shoots about once from where its light
        // lands (PencilTracer::advance), with the same probability.
        if (caustics) hits += double(g.grid.cells()) * feeler.specular_fraction();
        double rays = double(tuning.diffuse_rays) / double(g.sources);
        double shoot = hits > 0 ? std::min(1.0, rays / hits) : 1.0;
        return {hits * shoot * double(g.sources), shoot};
    }

    const SourceGrid& sg;
    Frame frame;
    Feeler feeler;
    DiffuseBudget diffuse;
    PencilTracer tracer;
    RefinementField field;
    bool refine;
    AdaptiveSampler sampler;
    std::vector<uint8_t> row_done;

    SourceRun(const TraceableScene& scene, MapSets& maps, const RenderSettings& options,
              const LightPassTuning& tuning, const SourceGrid& g, WallTiles* wall_tiles,
              const Deadline& deadline, LightPassResult& out)
        : sg(g),
          frame(grid_frame(scene, g.source.origin)),
          feeler(scene, g.source, frame, g.grid, options.feeler_block, options.feeler),
          diffuse(diffuse_budget(tuning, g, feeler, options.caustics)),
          tracer(scene, maps, options, tuning, g.light, g.source, diffuse.rays, diffuse.shoot,
                 frame),
          // A patch's grid is sqrt(P) times coarser than its luminaire's would be: its
          // caustics' kernels widen back over as many of the luminaire's cells, the same
          // angle. (Caustics only: shadow edges keep their gradings, which the ratio form's
          // O / U relies on patch by patch; widening them over fewer cells too made the pass
          // 2.5 times faster on room-panel but took a box's penumbra under a quad from 0.74%
          // to 1.07% L1. With the caustic floor of PencilSource::confusion_scale, room-panel
          // at 64 px and 2^16 light rays: light pass 49 -> 41 s, caustic rays 550 k -> 424 k;
          // the disc's caustic in tests/area_luminaire_test.cpp 6.2% -> 6.4% L1.)
          field(g.grid, tuning.refine_grading, tuning.shadow_grading,
                tuning.refine_grading / std::sqrt(double(g.sources)), options.max_refine),
          refine(options.adaptive && options.max_refine > 0 && !deadline.expired()),
          sampler(tracer, options, g.grid, refine ? &field : nullptr,
                  std::max(1, tuning.merge_block)),
          row_done(size_t(g.grid.nu), 0) {
        out.rays.feeler += uint64_t(feeler.rays);
        tracer.set_wall_tiles(wall_tiles);
    }
};

}  // namespace

LightPassResult run_light_pass(const TraceableScene& scene, MapSets& maps,
                               const RenderSettings& options, const LightPassTuning& tuning,
                               const ProgressFn& progress, const Deadline& deadline) {
    auto t0 = std::chrono::steady_clock::now();
    LightPassResult out;
    out.shadow_rays_by_surface.assign(scene.surfaces().size(), 0);
    std::shared_ptr<WallTiles> wall_tiles;
    if (options.clip_walls) wall_tiles = std::make_shared<WallTiles>(maps.occluded(0));
    out.wall_tiles = wall_tiles;
    const auto& lights = scene.luminaires();
    std::vector<SourceGrid> sources = source_grids(scene, options);
    // The ratio form's two sweeps (PencilTracer's Sweep): U's deposits wait for O's.
    const bool two_sweeps = tuning.unoccluded_near_shadows && maps.unoccluded(0) != nullptr;
    int64_t rows_total = 0;
    for (const SourceGrid& sg : sources) rows_total += sg.grid.nu;
    // Progress counts the rows of both sweeps.
    const int64_t progress_rows = rows_total * (two_sweeps ? 2 : 1);
    std::atomic<int64_t> rows_done{0};
    std::mutex progress_mutex;
    auto row_finished = [&] {
        int64_t done = ++rows_done;
        if (progress && (done % 16 == 0 || done == progress_rows)) {
            std::lock_guard<std::mutex> lock(progress_mutex);
            progress("light pass", double(done) / double(progress_rows));
        }
    };
    out.spots.resize(lights.size());

    std::atomic<int64_t> rows_skipped{0};
    // Rows of tallies, summed in order: the sums do not depend on the threads.
    auto add_tallies = [&](const std::vector<Tally>& rows, size_t li) {
        Tally sum(scene.surfaces().size());
        for (const Tally& t : rows) sum += t;
        out.rays += sum.rays;
        out.counts += sum.counts;
        for (size_t s = 0; s < sum.by_surface.size(); ++s)
            out.shadow_rays_by_surface[s] += sum.by_surface[s];
        auto& spots = out.spots[li];
        spots.insert(spots.end(), sum.spots.begin(), sum.spots.end());
    };
    for (const Emitter& l : scene.luminaires())
        if (l.sealed) ++out.counts.sealed_luminaires;
    for (size_t first = 0; first < sources.size();) {
        // The sources of one luminaire: [first, last).
        const size_t li = sources[first].light;
        size_t last = first;
        while (last < sources.size() && sources[last].light == li) ++last;
        std::unique_ptr<MapTiles> reach;
        if (two_sweeps) reach = std::make_unique<MapTiles>(maps.occluded(li), kReachTile);
        std::vector<std::unique_ptr<SourceRun>> runs;
        for (size_t k = first; k < last; ++k) {
            const SourceGrid& sg = sources[k];
            const Grid grid = sg.grid;
            out.counts.cells += uint64_t(grid.cells());
            if (deadline.expired()) {
                // Out of time (or asked to stop) before this source: it deposits nothing.
                rows_skipped += grid.nu;
                for (int i = 0; i < grid.nu * (two_sweeps ? 2 : 1); ++i) row_finished();
                continue;
            }
            auto run = std::make_unique<SourceRun>(scene, maps, options, tuning, sg,
                                                   wall_tiles.get(), deadline, out);
            run->tracer.set_sweep(two_sweeps ? Sweep::Occluded : Sweep::All, reach.get());
            std::vector<Tally> rows(size_t(grid.nu), Tally(scene.surfaces().size()));
            if (run->refine)
                find_events(run->tracer, run->feeler, grid, options, tuning, deadline, rows,
                            out.rays, run->field);
            SourceRun& r = *run;
            // Bands of `block` rows, each walked in blocks of block x block cells (block by
            // block along the band, each block row by row), so that the disc merger's groups
            // take neighbours across rows too: on plate5-crystal, where a luminaire inside a
            // glass icosahedron throws discs a fifth of the room across, merging along rows
            // alone laid 6.0 M caustic deposits as 1.66 M splats.
            const int block = std::max(1, tuning.merge_block);
            const int bands = (grid.nu + block - 1) / block;
            parallel_for(size_t(bands), options.threads, [&](size_t b) {
                const int i0 = int(b) * block, i1 = std::min(grid.nu, i0 + block);
                // Bands are the unit a time limit or a stop request cuts at: a band not
                // started deposits nothing (its directions cast no shadows and carry no
                // caustics).
                if (deadline.expired()) {
                    for (int i = i0; i < i1; ++i) {
                        ++rows_skipped;
                        row_finished();
                    }
                    return;
                }
                PencilTracer::DiscMerger merger(r.tracer);
                for (int j0 = 0; j0 < grid.nv; j0 += block)
                    for (int i = i0; i < i1; ++i) {
                        merger.set_row(i);
                        Tally& t = rows[size_t(i)];
                        for (int j = j0; j < std::min(grid.nv, j0 + block); ++j) {
                            if (!r.feeler.sampled(i, j)) {
                                ++t.counts.skipped_cells;
                                continue;
                            }
                            r.sampler.sample_cell(i, j, t, &merger);
                        }
                    }
                merger.flush(rows[size_t(i0)]);
                for (int i = i0; i < i1; ++i) {
                    r.row_done[size_t(i)] = 1;
                    row_finished();
                }
            });
            add_tallies(rows, li);
            runs.push_back(std::move(run));
        }
        // The second sweep: every row the first one did, whatever the deadline (U must have
        // what can be read beside O; it costs the shadow lines' rays again and the U deposits
        // that are kept, a small part of the first), unless a pass cut short is not kept.
        const bool cut = rows_skipped > 0;  // the pass is incomplete
        if (!two_sweeps || (cut && !tuning.finish_cut_short)) runs.clear();
        for (std::unique_ptr<SourceRun>& run : runs) {
            SourceRun& r = *run;
            r.tracer.set_sweep(Sweep::Unoccluded, reach.get());
            const Grid grid = r.sg.grid;
            if (r.sg.source.sealed) {  // no U to lay
                for (int i = 0; i < grid.nu; ++i) row_finished();
                continue;
            }
            std::vector<Tally> rows(size_t(grid.nu), Tally(scene.surfaces().size()));
            parallel_for(size_t(grid.nu), options.threads, [&](size_t i) {
                // A pass that is thrown away when cut short stops here too, and is incomplete:
                // a round of --time-limit must not run past its deadline into the eye pass's.
                if (!tuning.finish_cut_short && deadline.expired()) {
                    ++rows_skipped;
                    row_finished();
                    return;
                }
                if (r.row_done[i])
                    for (int j = 0; j < grid.nv; ++j)
                        if (r.feeler.sampled(int(i), j)) r.sampler.sample_cell(int(i), j, rows[i]);
                row_finished();
            });
            add_tallies(rows, li);
        }
        first = last;
    }
    // The eye pass reads one folded level per map instead of summing the pyramid.
    auto t_fold = std::chrono::steady_clock::now();
    maps.fold();
    out.fold_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_fold).count();
    out.rows_total = rows_total;
    out.rows_skipped = rows_skipped;
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

}  // namespace penumbra
