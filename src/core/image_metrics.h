// Image comparison figures for `penumbra compare`, the tests and the benchmarks.
#pragma once

#include <optional>

#include "core/image.h"

namespace penumbra {

struct PixelWindow {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // half-open [x0, x1) x [y0, y1)
};

struct ImageError {
    double rmse = 0;     // sqrt of the mean over pixels and channels of (a - b)^2
    double mae = 0;      // the mean over pixels and channels of |a - b| (the L1 error)
    double rel_mse = 0;  // mean of (a - b)^2 / (b^2 + 1e-2), b the reference
    double psnr = 0;     // 10 log10(peak^2 / MSE), peak = the reference's largest value
    double max_error = 0;
    double mean_a = 0, mean_b = 0;  // mean luminance of each image over the window
    long pixels = 0;
};

// Compares `a` against the reference `b` (same size) over `window` (whole image if none).
ImageError compare_images(const Image& a, const Image& b,
                          std::optional<PixelWindow> window = std::nullopt);

// False-colour map of |a - b| (luminance), black = equal, through blue, green, yellow, red at
// `scale` (0 = the largest difference).
Image difference_image(const Image& a, const Image& b, double scale = 0);

}  // namespace penumbra
