#include "lightpass/light_pass.h"

#include <atomic>
#include <chrono>
#include <mutex>

#include "core/parallel.h"
#include "core/rng.h"
#include "lightpass/pencil.h"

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

struct Worker {
    const TraceableScene& scene;
    const SidedMaps& sides;
    const LightPassSettings& settings;
    IlluminationMaps* occluded;
    IlluminationMaps* unoccluded;
    const SphereLuminaire& light;
    Rgb cell_power;
    double cell_u, cell_v;

    // One pencil: the axial line from the centre and everything it crosses.
    void trace(const Pencil& pencil, RayCounts& rays, std::vector<uint64_t>& by_surface,
               uint64_t& splats) const {
        Ray ray{light.center, pencil.axis, INFINITY};
        const RayQuery query{true};
        Hit hit = scene.intersect(ray, query);
        ++rays.light;
        if (!hit.hit_surface()) return;
        Vec3 apex = hit.p;  // the last crossing before the receiver: see ALGORITHM.md 3.8
        if (unoccluded) deposit(*unoccluded, hit, pencil, apex, false, splats);
        for (int crossing = 1; crossing < settings.max_crossings; ++crossing) {
            ray = scene.spawn_ray(hit, pencil.axis);
            hit = scene.intersect(ray, query);
            ++rays.shadow;
            if (!hit.hit_surface()) return;
            ++by_surface[size_t(hit.surface)];
            if (deposit(*occluded, hit, pencil, apex, true, splats) && unoccluded)
                deposit(*unoccluded, hit, pencil, apex, false, splats);
            apex = hit.p;
        }
    }

    // Splats the cell's power (negated for the occluded map in the paper's form) on the map
    // of the side the line arrives on. False when that side keeps no map.
    bool deposit(IlluminationMaps& maps, const Hit& hit, const Pencil& pencil, Vec3 apex,
                 bool occluded_line, uint64_t& splats) const {
        Side side = arrival_side(pencil.axis, hit.ng);
        int map = sides.map_index(hit.surface, side);
        if (map < 0) return false;
        Vec3 n = side == kFront ? hit.ng : -hit.ng;
        double t = length(hit.p - light.center);
        double k = settings.footprint_sigma;
        FootprintPair fp{footprint_on_plane(pencil.axis, pencil.du * k, t, n),
                         footprint_on_plane(pencil.axis, pencil.dv * k, t, n)};
        if (occluded_line && settings.confusion) {
            double to_apex = length(apex - light.center);
            double sin_beta = std::min(1.0, light.radius / std::max(to_apex, light.radius));
            FootprintPair conf =
                confusion_footprint(pencil.axis, n, length(hit.p - apex), sin_beta);
            if (conf.area() > fp.area()) fp = conf;
        }
        Splat s;
        s.surface = map;
        s.prim = hit.prim;
        s.p = hit.p;
        bool negate = occluded_line && settings.form == ShadowForm::Negative;
        s.power = negate ? -cell_power : cell_power;
        s.a = fp.a;
        s.b = fp.b;
        maps.splat(s, settings.kernel);
        ++splats;
        return true;
    }
};

}  // namespace

LightPassResult run_light_pass(const TraceableScene& scene, const SidedMaps& sides,
                               std::vector<IlluminationMaps*> occluded,
                               std::vector<IlluminationMaps*> unoccluded,
                               const LightPassSettings& settings, const ProgressFn& progress) {
    auto t0 = std::chrono::steady_clock::now();
    LightPassResult out;
    out.shadow_rays_by_surface.assign(scene.surfaces().size(), 0);
    Grid grid = grid_for(settings.light_rays);
    const auto& lights = scene.luminaires();
    const int64_t rows_total = int64_t(grid.nu) * int64_t(lights.size());
    std::atomic<int64_t> rows_done{0};
    std::mutex progress_mutex;

    for (size_t li = 0; li < lights.size(); ++li) {
        const SphereLuminaire& l = lights[li];
        Worker w{scene,
                 sides,
                 settings,
                 occluded[settings.form == ShadowForm::Ratio ? li : 0],
                 settings.form == ShadowForm::Ratio ? unoccluded[li] : nullptr,
                 l,
                 l.power / double(grid.cells()),
                 1.0 / grid.nu,
                 1.0 / grid.nv};
        struct RowResult {
            RayCounts rays;
            std::vector<uint64_t> by_surface;
            uint64_t splats = 0;
        };
        std::vector<RowResult> rows(size_t(grid.nu));
        parallel_for(size_t(grid.nu), settings.threads, [&](size_t i) {
            RowResult& r = rows[i];
            r.by_surface.assign(scene.surfaces().size(), 0);
            for (int j = 0; j < grid.nv; ++j) {
                // Jittered within its cell, from a stream owned by the cell.
                Rng rng(settings.seed, 0x6c69676874ULL + li, uint64_t(i) * uint64_t(grid.nv) + uint64_t(j));
                Vec2 jitter = settings.jitter ? rng.uniform2() : Vec2(0.5, 0.5);
                double u = (double(i) + jitter.x) * w.cell_u;
                double v = (double(j) + jitter.y) * w.cell_v;
                w.trace(make_pencil(u, v, w.cell_u, w.cell_v), r.rays, r.by_surface, r.splats);
            }
            int64_t done = ++rows_done;
            if (progress && (done % 16 == 0 || done == rows_total)) {
                std::lock_guard<std::mutex> lock(progress_mutex);
                progress("light pass", double(done) / double(rows_total));
            }
        });
        for (const RowResult& r : rows) {
            out.rays += r.rays;
            out.shadow_splats += r.splats;
            for (size_t s = 0; s < r.by_surface.size(); ++s)
                out.shadow_rays_by_surface[s] += r.by_surface[s];
        }
        out.cells += grid.cells();
    }
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

}  // namespace penumbra
