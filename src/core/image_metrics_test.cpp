#include "core/image_metrics.h"

#include <gtest/gtest.h>

namespace penumbra {
namespace {

// Two 4 x 2 images differing by known amounts: the figures are their definitions, over the
// whole image and over a window.
TEST(ImageMetrics, FiguresFollowTheirDefinitions) {
    Image a(4, 2), b(4, 2);
    for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 4; ++x) b.at(x, y) = Vec3(0.5);
    a = b;
    a.at(1, 0) = Vec3(0.5, 0.8, 0.5);  // one channel 0.3 high
    a.at(3, 1) = Vec3(0.2, 0.2, 0.2);  // three channels 0.3 low
    ImageError e = compare_images(a, b);
    const double n = 24;
    EXPECT_NEAR(e.mae, 4 * 0.3 / n, 1e-12);
    EXPECT_NEAR(e.rmse, std::sqrt(4 * 0.09 / n), 1e-12);
    EXPECT_NEAR(e.rel_mse, 4 * 0.09 / (0.25 + 1e-2) / n, 1e-12);
    EXPECT_NEAR(e.max_error, 0.3, 1e-12);
    EXPECT_EQ(e.pixels, 8);
    ImageError w = compare_images(a, b, PixelWindow{0, 0, 2, 1});  // holds (1, 0) only
    EXPECT_NEAR(w.mae, 0.3 / 6, 1e-12);
    EXPECT_EQ(w.pixels, 2);
}

}  // namespace
}  // namespace penumbra
