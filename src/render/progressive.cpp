#include "render/progressive.h"

#include <chrono>
#include <vector>

#include "core/interrupt.h"
#include "core/parallel.h"

namespace penumbra {

namespace {
constexpr int kTile = 32;
// Tiles rendered between two merges of their splat lists: bounds the lists' memory (about
// 64 x 1024 samples' splats) while leaving every thread many tiles to share.
constexpr size_t kSplatBatchTiles = 64;

PassResult run_passes(const PassSettings& s, const SplattingSampler& sample, bool splatting,
                      const ProgressFn& progress) {
    PassResult out;
    Image sum(s.width, s.height);
    int tiles_x = (s.width + kTile - 1) / kTile;
    int tiles_y = (s.height + kTile - 1) / kTile;
    size_t tiles = size_t(tiles_x) * size_t(tiles_y);
    std::vector<SampleCounts> tile_counts(tiles);
    // Passes each tile has summed: all equal, unless a stop request cut the last pass short.
    std::vector<int> tile_passes(tiles, 0);
    for (auto& c : tile_counts) c.per_surface.assign(s.surfaces, 0);
    size_t batch = splatting ? kSplatBatchTiles : tiles;
    std::vector<std::vector<PixelSplat>> tile_splats(std::min(batch, tiles));
    auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    };

    for (int pass = 0; pass < s.spp; ++pass) {
        // Each tile owns its pixels, and each pixel sums its passes in pass order, so the
        // image does not depend on the schedule.
        // After a stop request, tiles not yet started skip the pass (every tile keeps at least
        // one pass), so the image so far comes back quickly. Light-tracing splats land in any
        // tile, so a splatting method finishes the pass it is in.
        for (size_t first = 0; first < tiles; first += batch) {
            size_t count = std::min(batch, tiles - first);
            parallel_for(count, s.threads, [&](size_t k) {
                size_t t = first + k;
                if (!splatting && pass > 0 && stop_requested()) return;
                int x0 = int(t % size_t(tiles_x)) * kTile, y0 = int(t / size_t(tiles_x)) * kTile;
                SampleCounts& counts = tile_counts[t];
                std::vector<PixelSplat>& splats = tile_splats[k];
                for (int y = y0; y < std::min(y0 + kTile, s.height); ++y)
                    for (int x = x0; x < std::min(x0 + kTile, s.width); ++x) {
                        uint64_t pixel = uint64_t(y) * uint64_t(s.width) + uint64_t(x);
                        Rng rng(s.seed, s.stream, pixel, uint64_t(pass));
                        Vec3 v = sample(x, y, pass, rng, counts, splats);
                        // A non-finite sample would poison the pixel for good: drop it.
                        if (is_finite(v)) sum.at(x, y) += v;
                    }
                tile_passes[t] = pass + 1;
            });
            if (!splatting) continue;
            for (size_t k = 0; k < count; ++k) {
                for (const PixelSplat& sp : tile_splats[k])
                    if (is_finite(sp.value)) sum.pixels[sp.pixel] += sp.value;
                tile_splats[k].clear();
            }
        }
        out.passes = pass + 1;
        double fraction = double(out.passes) / s.spp;
        if (s.time_limit > 0)
            fraction = std::max(fraction, std::min(1.0, elapsed() / s.time_limit));
        if (progress) progress(s.phase, fraction);
        if (s.time_limit > 0 && elapsed() >= s.time_limit) break;
        if (stop_requested()) {
            out.interrupted = out.passes < s.spp;
            break;
        }
    }
    out.per_surface.assign(s.surfaces, 0);
    for (const auto& c : tile_counts) {
        out.rays += c.rays;
        for (size_t i = 0; i < s.surfaces; ++i) out.per_surface[i] += c.per_surface[i];
    }
    out.image = Image(s.width, s.height);
    for (int y = 0; y < s.height; ++y)
        for (int x = 0; x < s.width; ++x) {
            size_t t = size_t(y / kTile) * size_t(tiles_x) + size_t(x / kTile);
            out.image.at(x, y) = sum.at(x, y) / tile_passes[t];
        }
    return out;
}

}  // namespace

PassResult render_passes(const PassSettings& s, const PixelSampler& sample,
                         const ProgressFn& progress) {
    return run_passes(
        s,
        [&](int x, int y, int pass, Rng& rng, SampleCounts& counts, std::vector<PixelSplat>&) {
            return sample(x, y, pass, rng, counts);
        },
        false, progress);
}

PassResult render_passes_splatting(const PassSettings& s, const SplattingSampler& sample,
                                   const ProgressFn& progress) {
    return run_passes(s, sample, true, progress);
}

}  // namespace penumbra
