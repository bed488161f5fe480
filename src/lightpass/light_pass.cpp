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

// Adaptive sampling on illumination events (ALGORITHM.md 4). A cheap probe of every initial
// cell finds the events (edges, and caustic wavefronts converging); the cells around each
// event are refined in a graded band,
// max_refine levels at the event and one level less per cell away, so neighbouring kernels
// never differ by more than a factor of two in width (an abrupt change would leave ripples
// where wide and narrow Gaussians overlap unevenly). Refinement also stops where kernels
// reach about one texel of their map: finer detail cannot be shown. Deciding before
// tracing means no sample's deposits ever have to be thrown away; the splat list still
// holds each sample's whole ray tree until the sample is done.
class AdaptiveSampler {
  public:
    AdaptiveSampler(const PencilTracer& tracer, const LightPassSettings& s, Grid g, size_t light)
        : tracer_(tracer), s_(s), grid_(g), light_(light) {}

    // Cell (iu, iv) of the grid refined `depth` times (2^depth finer than the initial grid),
    // to be split down to `target` levels before it is traced.
    void sample(int64_t iu, int64_t iv, int depth, int target, SpotKind added, int i, int j,
                Tally& tally) const {
        double scale = std::ldexp(1.0, -depth);
        double cu = scale / grid_.nu, cv = scale / grid_.nv;
        if (depth < target) {
            // Each child carries a quarter of the power, so the total is unchanged.
            ++tally.refined_cells;
            for (int k = 0; k < 4; ++k)
                sample(2 * iu + (k & 1), 2 * iv + (k >> 1), depth + 1, target, added, i, j, tally);
            return;
        }
        double u = (double(iu) + 0.5) * cu, v = (double(iv) + 0.5) * cv;
        // One stream per cell at every depth.
        Rng rng(s_.seed, 0x6c69676874ULL + light_,
                mix64(uint64_t(depth) * 0x9e3779b97f4a7c15ULL + uint64_t(iu)) ^ uint64_t(iv));
        SplatList list;
        bool events = s_.adaptive && depth < s_.max_refine;
        SampleOutcome out = tracer_.trace(u, v, cu, cv, depth == 0 ? i : -1, depth == 0 ? j : -1,
                                          events, rng, list, tally);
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

  private:
    const PencilTracer& tracer_;
    const LightPassSettings& s_;
    Grid grid_;
    size_t light_;
};

// Refinement targets of the initial cells: max_refine levels at an edge event, one level less
// per cell of (Chebyshev) distance from it, capped where kernels would shrink below a texel.
std::vector<uint8_t> refinement_band(const std::vector<uint8_t>& edge,
                                     const std::vector<uint8_t>& cap, Grid g, int levels,
                                     std::vector<uint8_t>& kind) {
    std::vector<uint8_t> target(edge.size(), 0);
    kind.assign(edge.size(), 0);
    int reach = levels - 1;
    for (int i = 0; i < g.nu; ++i)
        for (int j = 0; j < g.nv; ++j) {
            if (!edge[size_t(i) * size_t(g.nv) + size_t(j)]) continue;
            for (int di = -reach; di <= reach; ++di)
                for (int dj = -reach; dj <= reach; ++dj) {
                    int ii = i + di, jj = ((j + dj) % g.nv + g.nv) % g.nv;  // v wraps around
                    if (ii < 0 || ii >= g.nu) continue;
                    size_t k = size_t(ii) * size_t(g.nv) + size_t(jj);
                    int want = std::min<int>(levels - std::max(std::abs(di), std::abs(dj)), cap[k]);
                    if (want > target[k]) {
                        target[k] = uint8_t(want);
                        kind[k] = edge[size_t(i) * size_t(g.nv) + size_t(j)];
                    }
                }
        }
    return target;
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
        AdaptiveSampler sampler(tracer, settings, grid, li);

        std::vector<Tally> rows(size_t(grid.nu));
        for (Tally& t : rows) t.by_surface.assign(scene.surfaces().size(), 0);
        std::vector<int64_t> skipped(size_t(grid.nu), 0);
        std::vector<uint8_t> target(size_t(grid.cells()), 0), kind(target.size(), 0);
        if (settings.adaptive && settings.max_refine > 0) {
            std::vector<uint8_t> edge(target.size(), 0), cap(target.size(), 0);
            double cu = 1.0 / grid.nu, cv = 1.0 / grid.nv;
            parallel_for(size_t(grid.nu), settings.threads, [&](size_t i) {
                for (int j = 0; j < grid.nv; ++j) {
                    if (!feeler.sampled(int(i), j)) continue;
                    Probe p = tracer.probe((i + 0.5) * cu, (j + 0.5) * cv, cu, cv, rows[i]);
                    size_t k = i * size_t(grid.nv) + size_t(j);
                    edge[k] = p.edge ? 1 : (p.focus && settings.refine_focus ? 2 : 0);
                    // Halving the cell halves the kernel: levels until it is about a texel.
                    double levels = std::isfinite(p.kernel_texels)
                                        ? std::floor(std::log2(std::max(1.0, p.kernel_texels)))
                                        : settings.max_refine;
                    cap[k] = uint8_t(std::clamp<double>(levels, 0, settings.max_refine));
                }
            });
            target = refinement_band(edge, cap, grid, settings.max_refine, kind);
        }
        parallel_for(size_t(grid.nu), settings.threads, [&](size_t i) {
            Tally& t = rows[i];
            for (int j = 0; j < grid.nv; ++j) {
                if (!feeler.sampled(int(i), j)) {
                    ++skipped[i];
                    continue;
                }
                size_t k = i * size_t(grid.nv) + size_t(j);
                sampler.sample(int64_t(i), j, 0, target[k],
                               kind[k] == 2 ? SpotKind::FocusAdded : SpotKind::EdgeAdded, int(i), j,
                               t);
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
