// A linear RGB image in memory (no I/O here; io/image_io reads and writes files).
#pragma once

#include <vector>

#include "core/math.h"

namespace penumbra {

struct Image {
    int width = 0;
    int height = 0;
    std::vector<Vec3> pixels;  // row-major, row 0 at the top

    Image() = default;
    Image(int w, int h) : width(w), height(h), pixels(size_t(w) * size_t(h), Vec3(0.0)) {}
    Vec3& at(int x, int y) { return pixels[size_t(y) * size_t(width) + size_t(x)]; }
    const Vec3& at(int x, int y) const { return pixels[size_t(y) * size_t(width) + size_t(x)]; }
};

}  // namespace penumbra
