// The two passes against Embree casting the same rays (issue: both passes bound by ray
// casting). One thread. Each iteration runs the pass with the scene's ray log on, then casts
// the logged rays again through Embree alone (TraceableScene::cast_raw: the shapes'
// intersection routines, no hit records), and reports both rates and their ratio:
//   pass_rays_per_s   rays the pass cast / the pass's time
//   embree_rays_per_s the same rays / the time Embree takes for them alone
//   ratio             pass / embree (1 = the pass costs only its rays)
// The eye pass, quick enough to repeat, alternates the pass and the raw casting kEyePairs times
// and also reports the median of the pairs' ratios (ratio_median, with ratio_min and ratio_max
// for the spread): on a machine whose speed drifts, that is its figure.
// The light pass's time excludes the map layout and the fold; the eye pass's excludes both
// passes before it. Run: ./build/penumbra_bench --benchmark_filter=Pass
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "eyepass/eye_pass.h"
#include "geometry/camera.h"
#include "geometry/traceable_scene.h"
#include "io/scene_parser.h"
#include "lightpass/light_pass.h"
#include "maps/map_sets.h"

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
}

struct Prepared {
    penumbra::Scene scene;
    std::unique_ptr<penumbra::TraceableScene> traceable;
    std::unique_ptr<penumbra::MapSets> maps;
    penumbra::RenderSettings settings;
};

Prepared prepare(const std::string& name, int size) {
    Prepared p;
    p.scene = penumbra::load_scene(std::string(PENUMBRA_SOURCE_DIR) + "/scenes/" + name);
    double aspect = double(p.scene.camera.height) / p.scene.camera.width;
    p.scene.camera.width = size;
    p.scene.camera.height = std::max(1, int(size * aspect));
    p.traceable = std::make_unique<penumbra::TraceableScene>(p.scene);
    p.settings = p.scene.render;
    p.settings.threads = 1;
    penumbra::MapSettings ms;
    double power = 0;
    for (const auto& l : p.traceable->luminaires()) power += penumbra::max_component(l.power);
    ms.reference_power = std::max(power, 1e-30);
    p.maps = std::make_unique<penumbra::MapSets>(*p.traceable, p.scene.camera, ms,
                                                 penumbra::MapSetOptions{p.settings.shadow_form});
    return p;
}

void report(benchmark::State& state, double rays, double pass_s, double raw_s) {
    state.counters["pass_rays_per_s"] = rays / pass_s;
    state.counters["embree_rays_per_s"] = rays / raw_s;
    state.counters["ratio"] = raw_s / pass_s;
    state.counters["rays"] = rays;
    // The seconds too: a pass that stops casting rays it does not need (the unoccluded map's
    // wall rays, say) gets faster and yet reads a lower ratio.
    state.counters["pass_s"] = pass_s;
    state.counters["embree_s"] = raw_s;
}

void BM_LightPassAgainstEmbree(benchmark::State& state, const char* scene) {
    Prepared p = prepare(scene, int(state.range(0)));
    double rays = 0, pass_s = 0, raw_s = 0;
    for (auto _ : state) {
        // The rays are logged on a first run, and the pass timed on a second without the log
        // (appending every ray to it costs time of its own); the pass is deterministic.
        penumbra::RayLog log;
        {
            Prepared logged = prepare(scene, int(state.range(0)));
            logged.traceable->set_ray_log(&log);
            penumbra::run_light_pass(*logged.traceable, *logged.maps, logged.settings, {}, {});
            logged.traceable->set_ray_log(nullptr);
        }
        penumbra::LightPassResult r =
            penumbra::run_light_pass(*p.traceable, *p.maps, p.settings, {}, {});
        auto t = Clock::now();
        benchmark::DoNotOptimize(p.traceable->cast_raw(log));
        raw_s += since(t);
        pass_s += r.seconds - r.fold_seconds;
        rays += double(log.rays.size());
    }
    report(state, rays, pass_s, raw_s);
}

constexpr int kEyePairs = 5;

void BM_EyePassAgainstEmbree(benchmark::State& state, const char* scene) {
    Prepared p = prepare(scene, int(state.range(0)));
    penumbra::LightPassResult lp =
        penumbra::run_light_pass(*p.traceable, *p.maps, p.settings, {}, {});
    penumbra::PinholeCamera camera(p.scene.camera);
    const int w = p.scene.camera.width, h = p.scene.camera.height;
    double rays = 0, pass_s = 0, raw_s = 0;
    // A new eye pass each time: its per-texel wall cache would spare a second run rays.
    auto image = [&] {
        penumbra::EyePass eye(*p.traceable, *p.maps, p.settings.max_depth, lp.wall_tiles.get(),
                              camera.pixel_angle());
        penumbra::RayCounts counts;
        penumbra::Rgb sum(0.0);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                for (int s = 0; s < 4; ++s)  // the default 4 samples, on a 2 x 2 grid
                    sum +=
                        eye.sample(camera.ray(x + 0.25 + 0.5 * (s & 1), y + 0.25 + 0.5 * (s >> 1)),
                                   counts)
                            .radiance;
        return sum;
    };
    std::vector<double> ratios;
    for (auto _ : state) {
        // The rays are logged on a first run and the pass timed on later ones, without the log.
        penumbra::RayLog log;
        p.traceable->set_ray_log(&log);
        benchmark::DoNotOptimize(image());
        p.traceable->set_ray_log(nullptr);
        // Pass and raw casting alternate kEyePairs times: on a machine whose speed drifts
        // within seconds (one pair's ratio read 0.22 to 0.32 for the same binary), the median
        // of the pairs' ratios is the figure; the spread is printed beside it.
        for (int k = 0; k < kEyePairs; ++k) {
            auto t = Clock::now();
            benchmark::DoNotOptimize(image());
            double pass = since(t);
            t = Clock::now();
            benchmark::DoNotOptimize(p.traceable->cast_raw(log));
            double raw = since(t);
            pass_s += pass;
            raw_s += raw;
            rays += double(log.rays.size());
            ratios.push_back(raw / pass);
        }
    }
    report(state, rays, pass_s, raw_s);
    std::sort(ratios.begin(), ratios.end());
    state.counters["ratio_median"] = ratios[ratios.size() / 2];
    state.counters["ratio_min"] = ratios.front();
    state.counters["ratio_max"] = ratios.back();
}

}  // namespace

BENCHMARK_CAPTURE(BM_LightPassAgainstEmbree, plate1b_r050, "plate1b-r050.json")
    ->Arg(256)
    ->Unit(benchmark::kSecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_LightPassAgainstEmbree, demo, "demo.json")
    ->Arg(240)
    ->Unit(benchmark::kSecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_EyePassAgainstEmbree, plate1b_r050, "plate1b-r050.json")
    ->Arg(512)
    ->Unit(benchmark::kSecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_EyePassAgainstEmbree, demo, "demo.json")
    ->Arg(480)
    ->Unit(benchmark::kSecond)
    ->Iterations(1);
