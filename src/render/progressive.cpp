#include "render/progressive.h"

#include <chrono>
#include <vector>

#include "core/parallel.h"

namespace penumbra {

namespace {
constexpr int kTile = 32;
}

PassResult render_passes(const PassSettings& s, const PixelSampler& sample,
                         const ProgressFn& progress) {
    PassResult out;
    Image sum(s.width, s.height);
    int tiles_x = (s.width + kTile - 1) / kTile;
    int tiles_y = (s.height + kTile - 1) / kTile;
    size_t tiles = size_t(tiles_x) * size_t(tiles_y);
    std::vector<SampleCounts> tile_counts(tiles);
    for (auto& c : tile_counts) c.per_surface.assign(s.surfaces, 0);
    auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    };

    for (int pass = 0; pass < s.spp; ++pass) {
        // Each tile owns its pixels, and each pixel sums its passes in pass order, so the
        // image does not depend on the schedule.
        parallel_for(tiles, s.threads, [&](size_t t) {
            int x0 = int(t % size_t(tiles_x)) * kTile, y0 = int(t / size_t(tiles_x)) * kTile;
            SampleCounts& counts = tile_counts[t];
            for (int y = y0; y < std::min(y0 + kTile, s.height); ++y)
                for (int x = x0; x < std::min(x0 + kTile, s.width); ++x) {
                    uint64_t pixel = uint64_t(y) * uint64_t(s.width) + uint64_t(x);
                    Rng rng(s.seed, s.stream, pixel, uint64_t(pass));
                    Vec3 v = sample(x, y, pass, rng, counts);
                    // A non-finite sample would poison the pixel for good: drop it.
                    if (is_finite(v)) sum.at(x, y) += v;
                }
        });
        out.passes = pass + 1;
        double fraction = double(out.passes) / s.spp;
        if (s.time_limit > 0)
            fraction = std::max(fraction, std::min(1.0, elapsed() / s.time_limit));
        if (progress) progress(s.phase, fraction);
        if (s.time_limit > 0 && elapsed() >= s.time_limit) break;
    }
    out.per_surface.assign(s.surfaces, 0);
    for (const auto& c : tile_counts) {
        out.rays += c.rays;
        for (size_t i = 0; i < s.surfaces; ++i) out.per_surface[i] += c.per_surface[i];
    }
    out.image = Image(s.width, s.height);
    for (size_t i = 0; i < sum.pixels.size(); ++i) out.image.pixels[i] = sum.pixels[i] / out.passes;
    return out;
}

}  // namespace penumbra
