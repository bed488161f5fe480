// Adaptive anti-aliasing of the eye pass: a few stratified samples in every pixel, then many
// more in the pixels whose samples disagree. A pixel disagrees when its samples saw different
// things (EyeSample::path: another surface, a luminaire, another specular chain), when a
// 4-neighbour's first sample saw something else than its own first sample (an outline that
// slipped between its samples), or when its samples' radiances differ by more than a contrast
// threshold (a shadow edge, a caustic's rim, a texture of light in the map).
//
// The decisions depend only on the first passes, which are complete before any pixel is
// refined, and each added sample is seeded by its pixel and index: the image is the same at
// any thread count.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "core/image.h"
#include "core/interrupt.h"
#include "core/progress.h"
#include "core/rng.h"
#include "core/stats.h"

namespace penumbra {

// What the first passes saw in each pixel: filled by `add` from the passes' samples (each
// pixel from one thread at a time, as render_passes guarantees).
class PixelAgreement {
  public:
    PixelAgreement(int width, int height);
    void add(int x, int y, Vec3 radiance, uint64_t path);

    // Pixels (y * width + x, ascending) whose samples disagree, as the header says.
    std::vector<uint32_t> disagreeing(double contrast) const;

  private:
    struct Pixel {
        uint64_t first_path = 0;
        bool mixed = false;  // some sample's path differs from the first's
        int samples = 0;
        Vec3 lo, hi;  // per channel
    };
    int width_, height_;
    std::vector<Pixel> pixels_;
};

// Radiance of a sample of pixel (x, y) at film position (x + f.x, y + f.y).
using FilmSampler = std::function<Vec3(int x, int y, Vec2 f, RayCounts& counts)>;

struct RefineSettings {
    int width = 0;
    int samples = 64;  // added to each refined pixel
    int threads = 0;
    uint64_t seed = 1, stream = 0;
};

struct RefineResult {
    uint64_t pixels = 0;     // pixels refined
    uint64_t samples = 0;    // samples added
    bool cut_short = false;  // the deadline or a stop request left some pixels unrefined
    RayCounts rays;
};

// Adds `settings.samples` samples to each pixel of `pixels` in `image`, which holds the mean
// of `base_samples` samples per pixel: a refined pixel becomes the mean of all its samples.
// The added samples are stratified on the largest square grid they fill, the rest uniform.
// Chunks of pixels not started when `deadline` expires are left as they were.
RefineResult refine_pixels(Image& image, int base_samples, const std::vector<uint32_t>& pixels,
                           const RefineSettings& settings, const FilmSampler& sample,
                           const Deadline& deadline, const ProgressFn& progress);

}  // namespace penumbra
