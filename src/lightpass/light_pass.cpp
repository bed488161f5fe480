#include "lightpass/light_pass.h"

#include <atomic>
#include <chrono>
#include <mutex>

#include "core/parallel.h"
#include "core/rng.h"
#include "lightpass/pencil.h"
#include "lightpass/pencil_tracer.h"

namespace penumbra {

namespace {

struct Grid {
    int nu = 1, nv = 1;
    int64_t cells() const { return int64_t(nu) * nv; }
};

// Equal-solid-angle cells: v spans phi's 2 pi and u spans z's 2, so twice as many columns as
// rows keeps cells roughly square at the equator.
Grid grid_for(int64_t pencils) {
    Grid g;
    g.nu = std::max(1, int(std::lround(std::sqrt(double(pencils) / 2))));
    g.nv = 2 * g.nu;
    return g;
}

// The feeler pass (ALGORITHM.md 3.2): one ray per block of cells. A block is sampled in full
// if its feeler, or a neighbour's, met geometry, so silhouettes between feelers survive.
struct Feeler {
    int block = 8;
    int bu = 1, bv = 1;
    std::vector<uint8_t> active;
    int diffuse_hits = 0, rays = 0;

    Feeler(const TraceableScene& scene, const SphereLuminaire& l, Grid g, int block_size,
           bool enabled)
        : block(std::max(1, block_size)) {
        bu = (g.nu + block - 1) / block;
        bv = (g.nv + block - 1) / block;
        std::vector<uint8_t> hit(size_t(bu) * size_t(bv), 0);
        for (int i = 0; i < bu; ++i)
            for (int j = 0; j < bv; ++j) {
                // The block's centre, in the fine grid's parameters.
                double u = std::min(1.0, (i + 0.5) * block / g.nu);
                double v = std::min(1.0, (j + 0.5) * block / g.nv);
                Hit h = scene.intersect(Ray{l.center, sphere_direction(u, v), INFINITY},
                                        RayQuery{true});
                ++rays;
                if (h.hit_surface()) {
                    hit[size_t(i) * size_t(bv) + size_t(j)] = 1;
                    if (scene.material_of(h.surface).type == MaterialType::Diffuse) ++diffuse_hits;
                }
            }
        active.assign(hit.size(), enabled ? 0 : 1);
        if (!enabled) return;
        for (int i = 0; i < bu; ++i)
            for (int j = 0; j < bv; ++j) {
                bool any = false;
                for (int di = -1; di <= 1 && !any; ++di)
                    for (int dj = -1; dj <= 1 && !any; ++dj) {
                        int ii = i + di, jj = ((j + dj) % bv + bv) % bv;  // v wraps around
                        if (ii < 0 || ii >= bu) continue;
                        any = hit[size_t(ii) * size_t(bv) + size_t(jj)] != 0;
                    }
                active[size_t(i) * size_t(bv) + size_t(j)] = any;
            }
    }
    bool sampled(int i, int j) const {
        return active[size_t(i / block) * size_t(bv) + size_t(j / block)] != 0;
    }
    double diffuse_fraction() const { return rays ? double(diffuse_hits) / rays : 0; }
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
class RefinementField {
  public:
    struct Event {
        double u, v;  // the event cell's centre, in initial cells, v unwrapped
        double f2;    // its f^2
        double grading;
        SpotKind kind;
    };

    // `long_grading` and `short_grading`: cells over which kernels widen back, for events
    // that need it gradual and for those that do not.
    RefinementField(Grid g, double long_grading, double short_grading, int max_level)
        : grid_(g),
          long_(std::max(1e-9, long_grading)),
          short_(std::max(1e-9, short_grading)),
          max_level_(max_level) {}

    // `level`, `kind` and `gradual` per initial cell: L (0 = no event), what it was, and
    // whether it takes the long grading.
    void build(const std::vector<uint8_t>& level, const std::vector<SpotKind>& kind,
               const std::vector<uint8_t>& gradual, int threads) {
        level_ = level;
        kind_ = kind;
        gradual_ = gradual;
        // Cells within reach of an event: a separable dilation (v wraps around).
        int reach = int(std::ceil(std::max(long_, short_))) + 1;
        std::vector<uint8_t> rows(level.size(), 0);
        near_.assign(level.size(), 0);
        parallel_for(size_t(grid_.nu), threads, [&](size_t i) {
            for (int j = 0; j < grid_.nv; ++j)
                for (int di = -reach; di <= reach; ++di) {
                    int ii = int(i) + di;
                    if (ii >= 0 && ii < grid_.nu && level[index(ii, j)]) {
                        rows[index(int(i), j)] = 1;
                        break;
                    }
                }
        });
        parallel_for(size_t(grid_.nu), threads, [&](size_t i) {
            for (int j = 0; j < grid_.nv; ++j)
                for (int dj = -reach; dj <= reach; ++dj)
                    if (rows[index(int(i), wrap(j + dj))]) {
                        near_[index(int(i), j)] = 1;
                        break;
                    }
        });
    }

    bool near(int i, int j) const { return near_[index(i, j)] != 0; }

    // The events that can matter inside initial cell (i, j).
    std::vector<Event> events_near(int i, int j) const {
        std::vector<Event> out;
        int reach = int(std::ceil(std::max(long_, short_))) + 1;
        for (int di = -reach; di <= reach; ++di) {
            int ii = i + di;
            if (ii < 0 || ii >= grid_.nu) continue;
            for (int dj = -reach; dj <= reach; ++dj) {
                size_t k = index(ii, wrap(j + dj));
                if (!level_[k]) continue;
                double f = std::ldexp(1.0, -int(level_[k]));
                out.push_back(
                    {ii + 0.5, j + dj + 0.5, f * f, gradual_[k] ? long_ : short_, kind_[k]});
            }
        }
        return out;
    }

    // The smallest f over the rectangle centred at (u, v) with half extents (hu, hv), in
    // initial cells; `kind` gets the event that sets it.
    double f_min(const std::vector<Event>& events, double u, double v, double hu, double hv,
                 SpotKind* kind = nullptr) const {
        double best = 1;
        for (const Event& e : events) {
            double gu = std::max(0.0, std::abs(u - e.u) - hu - 0.5);
            double gv = std::max(0.0, std::abs(v - e.v) - hv - 0.5);
            double t = std::min(1.0, std::sqrt(gu * gu + gv * gv) / e.grading);
            double s = t < 0.5 ? 2 * t * t : 1 - 2 * (1 - t) * (1 - t);
            double f2 = e.f2 + (1 - e.f2) * s;
            if (f2 < best) {
                best = f2;
                if (kind) *kind = e.kind;
            }
        }
        return std::sqrt(best);
    }

    int max_level() const { return max_level_; }

  private:
    size_t index(int i, int j) const { return size_t(i) * size_t(grid_.nv) + size_t(j); }
    int wrap(int j) const { return ((j % grid_.nv) + grid_.nv) % grid_.nv; }

    Grid grid_;
    double long_, short_;
    int max_level_;
    std::vector<uint8_t> level_, near_, gradual_;
    std::vector<SpotKind> kind_;
};

// Samples a cell of the initial grid (ALGORITHM.md 4). Far from events it is one pencil.
// Near them it is split as a quadtree wherever its spacing is wider than the field's f, each
// child carrying a quarter of its parent's power, so the total is unchanged; every sample's
// kernels are f at its centre, in its own spacing (between 1 and about 2.8 times the usual
// footprint). Deciding before tracing means no sample's deposits ever have to be thrown away;
// the splat list still holds each sample's whole ray tree until the sample is done.
class AdaptiveSampler {
  public:
    AdaptiveSampler(const PencilTracer& tracer, const LightPassSettings& s, Grid g, size_t light,
                    const RefinementField* field)
        : tracer_(tracer), s_(s), grid_(g), light_(light), field_(field) {}

    void sample_cell(int i, int j, Tally& tally) const {
        std::vector<RefinementField::Event> events;
        if (field_ && field_->near(i, j)) events = field_->events_near(i, j);
        sample(i, j, 0, events, i, j, tally);
    }

  private:
    // Cell (iu, iv) of the grid refined `depth` times (2^depth finer than the initial grid).
    void sample(int64_t iu, int64_t iv, int depth, const std::vector<RefinementField::Event>& ev,
                int i, int j, Tally& tally) const {
        double scale = std::ldexp(1.0, -depth);
        // Centre and half extent in initial cells.
        double pu = (double(iu) + 0.5) * scale, pv = (double(iv) + 0.5) * scale;
        double kernel = 1;
        SpotKind added = SpotKind::EdgeAdded;
        if (!ev.empty()) {
            if (depth < field_->max_level() &&
                scale > field_->f_min(ev, pu, pv, 0.5 * scale, 0.5 * scale) * (1 + 1e-9)) {
                ++tally.refined_cells;
                for (int k = 0; k < 4; ++k)
                    sample(2 * iu + (k & 1), 2 * iv + (k >> 1), depth + 1, ev, i, j, tally);
                return;
            }
            kernel = field_->f_min(ev, pu, pv, 0, 0, &added) / scale;
        }
        double cu = scale / grid_.nu, cv = scale / grid_.nv;
        double u = pu / grid_.nu, v = pv / grid_.nv;
        // One stream per cell at every depth.
        Rng rng(s_.seed, 0x6c69676874ULL + light_,
                mix64(uint64_t(depth) * 0x9e3779b97f4a7c15ULL + uint64_t(iu)) ^ uint64_t(iv));
        SplatList list;
        bool events = s_.adaptive && depth < s_.max_refine;
        SampleOutcome out = tracer_.trace(u, v, cu, cv, kernel, depth, depth == 0 ? i : -1,
                                          depth == 0 ? j : -1, events, rng, list, tally);
        list.apply(s_.kernel);
        ++tally.accepted_cells;
        tally.shadow_splats += out.shadow_splats;
        tally.caustic_splats += out.caustic_splats;
        tally.diffuse_splats += out.diffuse_splats;
        tally.caustic_power += out.caustic_power;
        tally.diffuse_power += out.diffuse_power;
        if (s_.record_spots && out.hit) {
            SpotKind kind = depth > 0     ? added
                            : out.caustic ? SpotKind::Caustic
                            : out.shadow  ? SpotKind::Shadow
                                          : SpotKind::Lit;
            tally.spots.push_back({float(u), float(v), float(cu), float(cv), kind, uint8_t(depth)});
        }
    }

    const PencilTracer& tracer_;
    const LightPassSettings& s_;
    Grid grid_;
    size_t light_;
    const RefinementField* field_;
};

// Finds the illumination events of one luminaire's initial grid (ALGORITHM.md 4) and builds
// the refinement field from them. Edges: the centre ray of a cell and one of its four corner
// rays meet different sequences of surfaces. Folds: neighbours on the same specular path
// whose footprints have opposite orientations. Probe rays are counted in `rows` (per row of
// cells) and `corner_rays`.
void find_events(const PencilTracer& tracer, const Feeler& feeler, Grid grid,
                 const LightPassSettings& settings, std::vector<Tally>& rows,
                 RayCounts& corner_rays, RefinementField& field) {
    std::vector<uint8_t> level(size_t(grid.cells()), 0);
    std::vector<SpotKind> kind(level.size(), SpotKind::EdgeAdded);
    double cu = 1.0 / grid.nu, cv = 1.0 / grid.nv;
    std::vector<uint8_t> cap(level.size(), 0), edge(level.size(), 0), gradual(level.size(), 0);
    std::vector<int8_t> orientation(level.size(), 0);
    std::vector<PathSummary> centre(level.size());
    parallel_for(size_t(grid.nu), settings.threads, [&](size_t i) {
        for (int j = 0; j < grid.nv; ++j) {
            if (!feeler.sampled(int(i), j)) continue;
            Probe p = tracer.probe((i + 0.5) * cu, (j + 0.5) * cv, cu, cv, rows[i]);
            size_t k = i * size_t(grid.nv) + size_t(j);
            // Halving the cell halves the kernel: levels until it is about
            // `refine_texels` texels.
            double levels =
                std::isfinite(p.kernel_texels)
                    ? std::floor(std::log2(std::max(1.0, p.kernel_texels / settings.refine_texels)))
                    : settings.max_refine;
            // A cell that gains no level (cap 0) needs no corners traced.
            cap[k] = uint8_t(std::clamp<double>(levels, 0, settings.max_refine));
            centre[k] = p.centre;
            orientation[k] = int8_t(p.orientation);
        }
    });
    // The grid's corners, (nu + 1) rows of nv (v wraps around), each traced once for
    // the four cells that share it, where one of them is worth refining.
    auto corner_index = [&](int ci, int cj) {
        return size_t(ci) * size_t(grid.nv) + size_t(cj % grid.nv);
    };
    std::vector<uint8_t> need(size_t(grid.nu + 1) * size_t(grid.nv), 0);
    for (int i = 0; i < grid.nu; ++i)
        for (int j = 0; j < grid.nv; ++j)
            if (cap[size_t(i) * size_t(grid.nv) + size_t(j)] > 0)
                for (int c = 0; c < 4; ++c) need[corner_index(i + (c & 1), j + (c >> 1))] = 1;
    std::vector<PathSummary> corner(need.size());
    std::vector<Tally> corner_rows(size_t(grid.nu + 1));
    for (Tally& t : corner_rows) t.by_surface.assign(rows.front().by_surface.size(), 0);
    parallel_for(size_t(grid.nu + 1), settings.threads, [&](size_t ci) {
        Tally& t = corner_rows[ci];
        for (int cj = 0; cj < grid.nv; ++cj) {
            size_t c = corner_index(int(ci), cj);
            if (need[c]) corner[c] = tracer.probe_corner(sphere_direction(ci * cu, cj * cv), t);
        }
    });
    for (const Tally& t : corner_rows) corner_rays += t.rays;
    parallel_for(size_t(grid.nu), settings.threads, [&](size_t i) {
        for (int j = 0; j < grid.nv; ++j) {
            size_t k = i * size_t(grid.nv) + size_t(j);
            if (cap[k] == 0) continue;
            bool specular = centre[k].specular;
            for (int c = 0; c < 4; ++c) {
                const PathSummary& o = corner[corner_index(int(i) + (c & 1), j + (c >> 1))];
                specular = specular || o.specular;
                if (o.hash != centre[k].hash && (o.layered || centre[k].layered)) edge[k] = 1;
            }
            if (edge[k]) ++rows[i].edge_events;
            // Without a U to divide by, a caustic (or a shadow in the paper's
            // negative form) shows any unevenness of mixed kernel widths.
            gradual[k] = specular || settings.form == ShadowForm::Negative;
        }
    });
    // Folds: neighbours on the same specular path whose footprints have opposite
    // orientations (the caustic surface crosses the receiver between them).
    auto fold = [&](size_t k, int ii, int jj) {
        if (ii < 0 || ii >= grid.nu) return false;
        size_t o = size_t(ii) * size_t(grid.nv) + size_t((jj + grid.nv) % grid.nv);
        return orientation[k] != 0 && orientation[o] == -orientation[k] &&
               centre[o].hash == centre[k].hash;
    };
    parallel_for(size_t(grid.nu), settings.threads, [&](size_t i) {
        for (int j = 0; j < grid.nv; ++j) {
            size_t k = i * size_t(grid.nv) + size_t(j);
            bool focus =
                settings.refine_focus && (fold(k, int(i) - 1, j) || fold(k, int(i) + 1, j) ||
                                          fold(k, int(i), j - 1) || fold(k, int(i), j + 1));
            if (!edge[k] && !focus) continue;
            level[k] = cap[k];
            if (focus) gradual[k] = 1;
            kind[k] = edge[k] ? SpotKind::EdgeAdded : SpotKind::FocusAdded;
        }
    });
    field.build(level, kind, gradual, settings.threads);
}

}  // namespace

LightPassResult run_light_pass(const TraceableScene& scene, const SidedMaps& sides,
                               const LightPassTargets& targets, const LightPassSettings& settings,
                               const ProgressFn& progress) {
    auto t0 = std::chrono::steady_clock::now();
    LightPassResult out;
    out.shadow_rays_by_surface.assign(scene.surfaces().size(), 0);
    Grid grid = grid_for(settings.light_rays);
    const auto& lights = scene.luminaires();
    const int64_t rows_total = int64_t(grid.nu) * int64_t(lights.size());
    std::atomic<int64_t> rows_done{0};
    std::mutex progress_mutex;

    for (size_t li = 0; li < lights.size(); ++li) {
        Feeler feeler(scene, lights[li], grid, settings.feeler_block, settings.feeler);
        out.rays.feeler += uint64_t(feeler.rays);
        // The feeler's view also sizes the interreflection kernels.
        double diffuse_hits = double(grid.cells()) * feeler.diffuse_fraction();
        double shoot =
            diffuse_hits > 0 ? std::min(1.0, double(settings.diffuse_rays) / diffuse_hits) : 1.0;
        PencilTracer tracer(scene, sides, targets, settings, li, diffuse_hits * shoot, shoot);
        std::vector<Tally> rows(size_t(grid.nu));
        for (Tally& t : rows) t.by_surface.assign(scene.surfaces().size(), 0);
        std::vector<int64_t> skipped(size_t(grid.nu), 0);
        RefinementField field(grid, settings.refine_grading, settings.shadow_grading,
                              settings.max_refine);
        bool refine = settings.adaptive && settings.max_refine > 0;
        if (refine) find_events(tracer, feeler, grid, settings, rows, out.rays, field);
        AdaptiveSampler sampler(tracer, settings, grid, li, refine ? &field : nullptr);
        parallel_for(size_t(grid.nu), settings.threads, [&](size_t i) {
            Tally& t = rows[i];
            for (int j = 0; j < grid.nv; ++j) {
                if (!feeler.sampled(int(i), j)) {
                    ++skipped[i];
                    continue;
                }
                sampler.sample_cell(int(i), j, t);
            }
            int64_t done = ++rows_done;
            if (progress && (done % 16 == 0 || done == rows_total)) {
                std::lock_guard<std::mutex> lock(progress_mutex);
                progress("light pass", double(done) / double(rows_total));
            }
        });
        std::vector<SpotSample> spots;
        for (size_t i = 0; i < rows.size(); ++i) {
            const Tally& t = rows[i];
            out.rays += t.rays;
            out.shadow_splats += t.shadow_splats;
            out.caustic_splats += t.caustic_splats;
            out.diffuse_splats += t.diffuse_splats;
            out.edge_events += t.edge_events;
            out.convergence_events += t.convergence_events;
            out.caustic_power += t.caustic_power;
            out.diffuse_power += t.diffuse_power;
            out.refined_cells += int64_t(t.refined_cells);
            out.samples += int64_t(t.accepted_cells);
            out.skipped_cells += skipped[i];
            for (size_t s = 0; s < t.by_surface.size(); ++s)
                out.shadow_rays_by_surface[s] += t.by_surface[s];
            spots.insert(spots.end(), t.spots.begin(), t.spots.end());
        }
        out.spots.push_back(std::move(spots));
        out.cells += grid.cells();
    }
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

}  // namespace penumbra
