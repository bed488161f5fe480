#include "render/render.h"

#include <chrono>

#include "geometry/camera.h"
#include "geometry/traceable_scene.h"
#include "reference/path_tracer.h"

namespace penumbra {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

RenderResult render_path(const Scene& scene, const TraceableScene& traceable,
                         const RenderSettings& settings, const ProgressFn& progress) {
    PinholeCamera camera(scene.camera);
    PathSettings ps;
    ps.max_depth = settings.max_depth;
    PassSettings pass;
    pass.width = scene.camera.width;
    pass.height = scene.camera.height;
    pass.spp = settings.spp;
    pass.time_limit = settings.time_limit;
    pass.threads = settings.threads;
    pass.seed = settings.seed;
    pass.stream = 0x7061746875ULL;
    pass.phase = "path tracing";
    auto t0 = std::chrono::steady_clock::now();
    PassResult r = render_passes(
        pass,
        [&](int x, int y, int, Rng& rng, RayCounts& counts) {
            Vec2 j = rng.uniform2();
            return trace_path(traceable, camera.ray(x + j.x, y + j.y), rng, ps, counts);
        },
        progress);
    RenderResult out;
    out.image = std::move(r.image);
    out.stats.method = "path";
    out.stats.rays = r.rays;
    out.stats.samples_per_pixel = r.passes;
    out.stats.add_phase("path tracing", seconds_since(t0));
    out.stats.add_figure("shadow_rays_per_pixel",
                         double(r.rays.shadow) / (double(pass.width) * pass.height));
    return out;
}

}  // namespace

RenderResult render(const Scene& scene, const RenderSettings& settings,
                    const ProgressFn& progress) {
    auto t0 = std::chrono::steady_clock::now();
    TraceableScene traceable(scene);
    double build = seconds_since(t0);
    RenderResult out = render_path(scene, traceable, settings, progress);
    out.stats.phase_seconds.insert(out.stats.phase_seconds.begin(), {"scene build", build});
    return out;
}

}  // namespace penumbra
