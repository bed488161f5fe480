// Error against light-pass rays for adaptive and uniform sampling (ALGORITHM.md 4), on the
// two scenes with exact answers in tests/adaptive_scenes.h: the square shadow (L1 of the
// direct irradiance across its edge, against quadrature over the luminaire's cone) and the
// mirror ring's caustic (L1 of the caustic map in bins of 4 texels, against exact rays
// binned), and the time the feeler pass saves where most directions see nothing.
//
//   penumbra_adaptive_study [--scene shadow|caustic|feeler|all] [--grading G] [--shadow-grading G]
//                           [--refine-texels T] [--threads N] [--images DIR]
//
// With --images, each caustic run's map over the ring's left half (and the exact bins) is
// written as a PNG, to look at.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>

#include "io/image_io.h"
#include "tests/adaptive_scenes.h"

using namespace penumbra;
using namespace penumbra::testing;

namespace {

struct Row {
    const char* mode;
    int log2_pencils;
    uint64_t rays;
    uint64_t samples;
    double error;
    double seconds;
};

void print(const char* title, const std::vector<Row>& rows) {
    std::printf(
        "\n%s\n\n| sampling | initial pencils | light-pass rays | samples | L1 | light pass s |\n"
        "|---|---|---|---|---|---|\n",
        title);
    for (const Row& r : rows)
        std::printf("| %s | 2^%d | %llu | %llu | %.4f | %.2f |\n", r.mode, r.log2_pencils,
                    (unsigned long long)r.rays, (unsigned long long)r.samples, r.error, r.seconds);
    std::fflush(stdout);
}

// The caustic map over x in [-1, 0], z in [-0.5, 0.5] (where the nephroid's cusp and folds
// are), 512 pixels across.
constexpr double kCropX = -1, kCropZ = -0.5, kCropSize = 1;
constexpr double kExposure = 1.0 / 300;

Image caustic_crop(const TwoPass& tp) {
    Image im(512, 512);
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x)
            im.at(x, y) =
                tp.indirect().irradiance(0, {kCropX + kCropSize * (x + 0.5) / im.width, 0,
                                             kCropZ + kCropSize * (y + 0.5) / im.height}) *
                kExposure;
    return im;
}

Image bins_crop(const FloorBins& ref) {
    Image im(512, 512);
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            double px = kCropX + kCropSize * (x + 0.5) / im.width;
            double pz = kCropZ + kCropSize * (y + 0.5) / im.height;
            int bx = int(std::floor((px - ref.lo) / ref.size));
            int bz = int(std::floor((pz - ref.lo) / ref.size));
            im.at(x, y) = Vec3(ref.e[size_t(bx) * size_t(ref.count) + size_t(bz)] * kExposure);
        }
    return im;
}

template <class ErrorFn>
std::vector<Row> sweep(const Scene& s, const MapSettings& ms, RenderSettings base,
                       const LightPassTuning& tuning, const std::vector<int>& uniform,
                       const std::vector<int>& adaptive, ErrorFn error,
                       const std::string& images = "") {
    std::vector<Row> rows;
    for (int pass = 0; pass < 2; ++pass)
        for (int lr : pass == 0 ? uniform : adaptive) {
            RenderSettings lps = base;
            lps.adaptive = pass == 1;
            lps.light_rays = int64_t(1) << lr;
            TwoPass tp(s, lps, ms, tuning);
            if (!images.empty())
                write_png(images + "/caustic-" + (pass ? "adaptive" : "uniform") + "-2^" +
                              std::to_string(lr) + ".png",
                          caustic_crop(tp));
            rows.push_back({pass ? "adaptive" : "uniform", lr, light_pass_rays(tp.light),
                            uint64_t(tp.light.counts.samples), error(tp), tp.light.seconds});
        }
    return rows;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"Adaptive against uniform sampling: error against light-pass rays"};
    std::string scene = "all";
    double grading = LightPassTuning{}.refine_grading;
    double shadow_grading = LightPassTuning{}.shadow_grading;
    double refine_texels = RenderSettings{}.refine_texels;
    int threads = 0;
    std::string images;
    app.add_option("--scene", scene, "shadow, caustic, feeler or all")
        ->check(CLI::IsMember({"shadow", "caustic", "feeler", "all"}));
    app.add_option("--grading", grading, "cells over which refined kernels widen back");
    app.add_option("--shadow-grading", shadow_grading, "the same around ratio-form shadow edges");
    app.add_option("--refine-texels", refine_texels, "refine until kernels are this many texels");
    app.add_option("--threads", threads, "worker threads (0: all)");
    app.add_option("--images", images, "write the caustic maps to this directory as PNG");
    CLI11_PARSE(app, argc, argv);

    RenderSettings base;
    base.bounces = 0;
    LightPassTuning tuning;
    tuning.refine_grading = grading;
    tuning.shadow_grading = shadow_grading;
    base.refine_texels = refine_texels;
    base.threads = threads;

    if (scene == "shadow" || scene == "all") {
        Scene s = square_shadow(0.01);
        const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
        MapSettings ms;
        ms.map_density = 500;
        print("Square shadow, luminaire radius 0.01 (L1 of direct irradiance across the edge)",
              sweep(s, ms, base, tuning, {15, 17, 19, 21}, {13, 14, 15, 17},
                    [&](const TwoPass& tp) { return shadow_error(tp, l); }));
    }
    if (scene == "caustic" || scene == "all") {
        Scene s = mirror_ring();
        MapSettings ms;
        ms.map_density = 128;
        TraceableScene ts(s);
        const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
        FloorBins ref = exact_caustic(ts, l, 4096);
        FloorBins other = exact_caustic(ts, l, 4096, 8);
        double noise = 0, sum = 0;
        for (size_t k = 0; k < ref.e.size(); ++k) {
            double x = ref.centre(int(k) / ref.count), z = ref.centre(int(k) % ref.count);
            if (x * x + z * z > 0.95 * 0.95) continue;
            noise += std::abs(ref.e[k] - other.e[k]);
            sum += ref.e[k];
        }
        std::printf("\ncaustic reference: 4096^2 exact rays; L1 between two seeds %.4f\n",
                    noise / sum);
        if (!images.empty()) write_png(images + "/caustic-exact-bins.png", bins_crop(ref));
        RenderSettings lps = base;
        print("Mirror ring's nephroid (L1 of the caustic in 4-texel bins)",
              sweep(
                  s, ms, lps, tuning, {16, 18, 19, 20, 21, 22}, {14, 15, 16, 17, 18},
                  [&](const TwoPass& tp) { return caustic_error(tp, ref); }, images));
    }
    if (scene == "feeler" || scene == "all") {
        // A disc and a ball under a far luminaire: most directions see nothing.
        Scene s = lit_floor(0.5, {0, 6, 0}, 0.05, Rgb(1000.0), 128);
        s.shapes[0].geometry = DiscShape{{0, 0, 0}, {0, 1, 0}, 1.5};
        s.shapes.push_back(Shape{SphereShape{{0, 0.5, 0}, 0.5}, 0, "ball"});
        std::printf(
            "\nFeeler pass, disc of radius 1.5 and ball under a luminaire 6 up\n\n"
            "| feeler | light-pass rays | light pass s |\n|---|---|---|\n");
        for (bool feeler : {false, true}) {
            RenderSettings lps = base;
            lps.feeler = feeler;
            TwoPass tp(s, lps, MapSettings{}, tuning);
            std::printf("| %s | %llu | %.2f |\n", feeler ? "on" : "off",
                        (unsigned long long)light_pass_rays(tp.light), tp.light.seconds);
        }
    }
    return 0;
}
