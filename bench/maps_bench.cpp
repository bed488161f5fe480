// Illumination-map splatting speed (ALGORITHM.md sections 3.5 and 5): splats per second for
// the elliptical kernel and the paper's circular shortcut at 1, 4, 16, 64 and 256 texels of
// sigma (the wide ones are the light pass's interreflection and divergent caustic kernels), and
// the texel updates per second and per splat behind them, on a planar map (the common case) and on
// the curved maps (disc, cube map) whose kernels are evaluated in world space. The planar
// confusion benchmark adds a luminaire's confusion disc of 16, 64 or 256 texels (semi-axes N
// and 0.6 N) to a one-texel pencil kernel: the penumbrae's and area-source caustics' splats.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "core/rng.h"
#include "maps/illumination_map.h"

namespace penumbra {
namespace {

Surface bench_surface(SurfaceKind kind) {
    Surface s;
    s.kind = kind;
    s.name = "bench";
    switch (kind) {
        case SurfaceKind::Polygon:
            s.polygon = {Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(2, 0, 1), Vec3(0, 0, 1)};
            s.frame = Frame(Vec3(0, -1, 0));
            s.area = 2;
            break;
        case SurfaceKind::Disc:
            s.radius = 1;
            s.frame = Frame(Vec3(0, 1, 0));
            s.area = kPi;
            break;
        case SurfaceKind::Sphere:
            s.radius = 1;
            s.area = 4 * kPi;
            break;
        default:
            break;
    }
    return s;
}

struct Fixture {
    std::vector<Surface> surfaces;
    IlluminationMaps maps;
    std::vector<Splat> splats;
};

// A map with R = 1024 and 4096 splats of the given sigma (texels) at random points, random
// orientation, aspect 2:1 (so the two kernels differ), and a confusion disc of semi-axes
// disc_texels and 0.6 disc_texels when that is not 0.
Fixture& fixture(SurfaceKind kind, double sigma_texels, double disc_texels = 0) {
    struct Key {
        int kind;
        double sigma, disc;
    };
    static std::vector<std::pair<Key, Fixture*>> cache;
    for (auto& [key, f] : cache)
        if (key.kind == int(kind) && key.sigma == sigma_texels && key.disc == disc_texels)
            return *f;
    auto* f = new Fixture;
    f->surfaces = {bench_surface(kind)};
    MapSettings settings;
    settings.min_log2 = settings.max_log2 = 10;
    f->maps.build(f->surfaces, {true}, Camera{}, settings);
    const SurfaceMap& m = *f->maps.map(0);
    Rng rng(1);
    for (int k = 0; k < 4096; ++k) {
        Vec3 p;
        const Surface& s = f->surfaces[0];
        if (kind == SurfaceKind::Polygon) {
            p = Vec3(2 * rng.uniform(), 0, rng.uniform());
        } else if (kind == SurfaceKind::Disc) {
            double r = std::sqrt(rng.uniform()), phi = 2 * kPi * rng.uniform();
            p = s.center + (s.frame.s * std::cos(phi) + s.frame.t * std::sin(phi)) * r;
        } else {
            double z = 1 - 2 * rng.uniform(), phi = 2 * kPi * rng.uniform();
            double rho = std::sqrt(1 - z * z);
            p = Vec3(rho * std::cos(phi), rho * std::sin(phi), z);
        }
        TangentFrame t = tangent_frame(m, p, to_map(m, p, 0));
        double h = 1 / t.texels_per_unit1, angle = 2 * kPi * rng.uniform();
        Vec3 d1 = t.e1 * std::cos(angle) + t.e2 * std::sin(angle);
        Vec3 d2 = t.e2 * std::cos(angle) - t.e1 * std::sin(angle);
        Splat sp;
        sp.surface = 0;
        sp.p = p;
        sp.power = Vec3(1e-3, 2e-3, -1e-3);
        sp.a = d1 * (sigma_texels * h);
        sp.b = d2 * (0.5 * sigma_texels * h);
        sp.da = d2 * (disc_texels * h);
        sp.db = d1 * (0.6 * disc_texels * h);
        f->splats.push_back(sp);
    }
    cache.push_back({{int(kind), sigma_texels, disc_texels}, f});
    return *f;
}

void run(benchmark::State& state, SurfaceKind kind, SplatKernel kernel, double sigma = 0,
         double disc = 0) {
    Fixture& f = sigma > 0 ? fixture(kind, sigma, disc) : fixture(kind, double(state.range(0)));
    size_t k = size_t(state.thread_index()) * 977;
    uint64_t before = f.maps.texel_updates();
    for (auto _ : state) {
        f.maps.splat(f.splats[k++ & 4095], kernel);
    }
    state.SetItemsProcessed(int64_t(state.iterations()));
    if (state.thread_index() == 0) {
        double updates = double(f.maps.texel_updates() - before);
        state.counters["texel_updates/s"] =
            benchmark::Counter(updates, benchmark::Counter::kIsRate);
        state.counters["texels/splat"] = updates / double(state.iterations() * state.threads());
    }
}

void BM_SplatPlanarElliptical(benchmark::State& s) {
    run(s, SurfaceKind::Polygon, SplatKernel::Elliptical);
}
void BM_SplatPlanarCircular(benchmark::State& s) {
    run(s, SurfaceKind::Polygon, SplatKernel::Circular);
}
void BM_SplatPlanarConfusion(benchmark::State& s) {
    run(s, SurfaceKind::Polygon, SplatKernel::Elliptical, 1, double(s.range(0)));
}
void BM_SplatDiscElliptical(benchmark::State& s) {
    run(s, SurfaceKind::Disc, SplatKernel::Elliptical);
}
void BM_SplatSphereElliptical(benchmark::State& s) {
    run(s, SurfaceKind::Sphere, SplatKernel::Elliptical);
}
void BM_SplatSphereCircular(benchmark::State& s) {
    run(s, SurfaceKind::Sphere, SplatKernel::Circular);
}

BENCHMARK(BM_SplatPlanarElliptical)->Arg(1)->Arg(4)->Arg(16)->Arg(64)->Arg(256);
BENCHMARK(BM_SplatPlanarCircular)->Arg(1)->Arg(4)->Arg(16)->Arg(64)->Arg(256);
BENCHMARK(BM_SplatPlanarElliptical)->Arg(4)->Threads(2)->UseRealTime();
BENCHMARK(BM_SplatPlanarConfusion)->Arg(16)->Arg(64)->Arg(256);
BENCHMARK(BM_SplatDiscElliptical)->Arg(1)->Arg(4)->Arg(16)->Arg(64)->Arg(256);
BENCHMARK(BM_SplatSphereElliptical)->Arg(1)->Arg(4)->Arg(16)->Arg(64)->Arg(256);
BENCHMARK(BM_SplatSphereCircular)->Arg(4)->Arg(64);

// Layout: IlluminationMaps::build for one surface at R = 2^n, its pyramid included (the
// plate1b scenes' maps are a quad at n = 11 and a sphere at n = 9). Arg: n; for the mesh, the
// rows of a latitude-longitude sphere (2 rows^2 triangles) at n = 10.
void layout(benchmark::State& state, const Surface& s, int log2) {
    std::vector<Surface> surfaces{s};
    MapSettings settings;
    settings.min_log2 = settings.max_log2 = log2;
    for (auto _ : state) {
        IlluminationMaps maps;
        maps.build(surfaces, {true}, Camera{}, settings);
        benchmark::DoNotOptimize(maps.layout_bytes());
    }
}
void BM_LayoutQuad(benchmark::State& state) {
    layout(state, bench_surface(SurfaceKind::Polygon), int(state.range(0)));
}
void BM_LayoutSphere(benchmark::State& state) {
    layout(state, bench_surface(SurfaceKind::Sphere), int(state.range(0)));
}
void BM_LayoutSphereMesh(benchmark::State& state) {
    Surface s;
    s.kind = SurfaceKind::Mesh;
    s.name = "ball";
    int rows = int(state.range(0)), cols = 2 * rows;
    s.mesh_vertices.push_back(Vec3(0, 1, 0));
    for (int j = 1; j < rows; ++j)
        for (int i = 0; i < cols; ++i) {
            double th = kPi * j / rows, ph = 2 * kPi * i / cols;
            s.mesh_vertices.push_back(
                Vec3(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph)));
        }
    s.mesh_vertices.push_back(Vec3(0, -1, 0));
    int south = int(s.mesh_vertices.size()) - 1;
    auto ring = [&](int j, int i) { return 1 + (j - 1) * cols + i % cols; };
    for (int i = 0; i < cols; ++i) s.mesh_triangles.push_back({0, ring(1, i + 1), ring(1, i)});
    for (int j = 1; j < rows - 1; ++j)
        for (int i = 0; i < cols; ++i) {
            s.mesh_triangles.push_back({ring(j, i), ring(j, i + 1), ring(j + 1, i + 1)});
            s.mesh_triangles.push_back({ring(j, i), ring(j + 1, i + 1), ring(j + 1, i)});
        }
    for (int i = 0; i < cols; ++i)
        s.mesh_triangles.push_back({south, ring(rows - 1, i), ring(rows - 1, i + 1)});
    s.area = 4 * kPi;
    s.closed = true;
    layout(state, s, 10);
    state.counters["triangles"] = double(s.mesh_triangles.size());
}
BENCHMARK(BM_LayoutQuad)->Arg(9)->Arg(11)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_LayoutSphere)->Arg(9)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_LayoutSphereMesh)
    ->Arg(71)
    ->Arg(224)
    ->Arg(707)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Lookups: the eye pass's side.
void BM_IrradianceLookup(benchmark::State& state) {
    Fixture& f = fixture(SurfaceKind::Polygon, 4);
    size_t k = 0;
    for (auto _ : state) benchmark::DoNotOptimize(f.maps.irradiance(0, f.splats[k++ & 4095].p));
    state.SetItemsProcessed(int64_t(state.iterations()));
}
BENCHMARK(BM_IrradianceLookup);

}  // namespace
}  // namespace penumbra
