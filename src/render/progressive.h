// Whole-image passes over tiles, accumulated in a fixed order: the loop both the path tracer
// and the eye pass use. A pass adds one sample to every pixel; rendering stops after `spp`
// passes or when the time limit has run out, whichever comes first (whole passes only). A stop
// request (core/interrupt.h) ends it sooner: tiles not yet started skip the current pass.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "core/image.h"
#include "core/progress.h"
#include "core/rng.h"
#include "core/stats.h"

namespace penumbra {

struct PassSettings {
    int width = 0, height = 0;
    int spp = 1;
    double time_limit = 0;  // seconds, 0 = none
    int threads = 0;
    uint64_t seed = 1;
    uint64_t stream = 0;  // distinguishes the RNG streams of different methods
    const char* phase = "render";
    size_t surfaces = 0;  // size of SampleCounts::per_surface
};

// What a tile's samples count: rays by kind, and one counter per surface (shadow rays cast
// from it, for the paper's headline figure).
struct SampleCounts {
    RayCounts rays;
    std::vector<uint64_t> per_surface;
};

// Radiance of one sample of pixel (x, y) in pass `pass`; `rng` is private to this sample.
using PixelSampler = std::function<Vec3(int x, int y, int pass, Rng& rng, SampleCounts& counts)>;

struct PassResult {
    Image image;               // mean over passes (each tile over the passes it completed)
    int passes = 0;            // started; after a stop request some tiles may have one fewer
    bool interrupted = false;  // a stop request ended it before `spp` passes
    RayCounts rays;
    std::vector<uint64_t> per_surface;
};

PassResult render_passes(const PassSettings& s, const PixelSampler& sample,
                         const ProgressFn& progress);

// Light a sample adds to some pixel other than its own (bdpt's light-tracing strategies).
struct PixelSplat {
    uint32_t pixel;  // y * width + x
    Vec3 value;      // this pass's contribution; the image divides by the passes like a sample
};
using SplattingSampler = std::function<Vec3(int x, int y, int pass, Rng& rng, SampleCounts& counts,
                                            std::vector<PixelSplat>& splats)>;

// As render_passes, for samplers that also splat. Each tile collects its splats in a list of
// its own; after each batch of tiles the lists are summed into the image in tile order, so
// the image is the same at any thread count (no float atomics, no order of arrival).
PassResult render_passes_splatting(const PassSettings& s, const SplattingSampler& sample,
                                   const ProgressFn& progress);

}  // namespace penumbra
