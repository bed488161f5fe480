// Camera + shadow rays per second of the reference path tracer on the demo scene, single-
// and two-threaded (max_depth 1: a camera ray and one shadow ray per luminaire at each
// diffuse hit).
#include <benchmark/benchmark.h>

#include <string>

#include "io/scene_parser.h"
#include "render/render.h"

namespace {

void BM_DemoCameraAndShadowRays(benchmark::State& state) {
    penumbra::Scene scene =
        penumbra::load_scene(std::string(PENUMBRA_SOURCE_DIR) + "/scenes/demo.json");
    penumbra::RenderSettings s;
    s.method = penumbra::Method::Path;
    s.spp = 2;
    s.max_depth = 1;
    s.threads = int(state.range(0));
    uint64_t rays = 0;
    for (auto _ : state) {
        penumbra::RenderResult r = penumbra::render(scene, s);
        rays += r.stats.rays.camera + r.stats.rays.shadow;
        benchmark::DoNotOptimize(r.image.pixels.data());
    }
    state.SetItemsProcessed(int64_t(rays));
    state.counters["rays_per_second"] =
        benchmark::Counter(double(rays), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DemoCameraAndShadowRays)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
