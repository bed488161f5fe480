#include "render/render_bdpt.h"

#include <chrono>

#include "reference/bdpt.h"

namespace penumbra {

RenderResult render_bdpt(const Scene& scene, const TraceableScene& traceable,
                         const RenderSettings& settings, const ProgressFn& progress) {
    bdpt::Context context(traceable, scene.camera);
    BdptSettings bs;
    bs.max_depth = settings.max_depth;
    PassSettings pass;
    pass.width = scene.camera.width;
    pass.height = scene.camera.height;
    pass.spp = settings.effective_spp();
    pass.time_limit = settings.time_limit;
    pass.threads = settings.threads;
    pass.seed = settings.seed;
    pass.stream = 0x62647074ULL;
    pass.phase = "bdpt";
    pass.surfaces = 0;
    auto t0 = std::chrono::steady_clock::now();
    const uint32_t width = uint32_t(pass.width);
    PassResult r = render_passes_splatting(
        pass,
        [&](int x, int y, int, Rng& rng, SampleCounts& counts, std::vector<PixelSplat>& splats) {
            thread_local std::vector<CameraSplat> film;
            film.clear();
            Vec2 j = rng.uniform2();
            Rgb v = bdpt_sample(context, x + j.x, y + j.y, rng, bs, counts.rays, film);
            for (const CameraSplat& f : film)
                splats.push_back({uint32_t(f.y) * width + uint32_t(f.x), f.value});
            return v;
        },
        progress);
    RenderResult out;
    out.image = std::move(r.image);
    out.stats.method = "bdpt";
    out.stats.rays = r.rays;
    out.stats.samples_per_pixel = r.passes;
    out.stats.add_phase(
        "bdpt", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    out.stats.add_figure("shadow_rays_per_pixel",
                         double(r.rays.shadow) / (double(pass.width) * pass.height));
    return out;
}

}  // namespace penumbra
