#include "core/image_metrics.h"

#include <cassert>

namespace penumbra {

ImageError compare_images(const Image& a, const Image& b, std::optional<PixelWindow> window) {
    assert(a.width == b.width && a.height == b.height);
    PixelWindow w = window.value_or(PixelWindow{0, 0, a.width, a.height});
    w.x0 = std::clamp(w.x0, 0, a.width);
    w.x1 = std::clamp(w.x1, w.x0, a.width);
    w.y0 = std::clamp(w.y0, 0, a.height);
    w.y1 = std::clamp(w.y1, w.y0, a.height);
    ImageError e;
    double se = 0, ae = 0, rel = 0, peak = 0;
    for (int y = w.y0; y < w.y1; ++y)
        for (int x = w.x0; x < w.x1; ++x) {
            Vec3 pa = a.at(x, y), pb = b.at(x, y);
            for (int c = 0; c < 3; ++c) {
                double d = pa[c] - pb[c];
                se += d * d;
                ae += std::abs(d);
                rel += d * d / (pb[c] * pb[c] + 1e-2);
                e.max_error = std::max(e.max_error, std::abs(d));
                peak = std::max(peak, std::abs(pb[c]));
            }
            e.mean_a += luminance(pa);
            e.mean_b += luminance(pb);
            ++e.pixels;
        }
    if (e.pixels == 0) return e;
    double n = 3.0 * double(e.pixels);
    double mse = se / n;
    e.rmse = std::sqrt(mse);
    e.mae = ae / n;
    e.rel_mse = rel / n;
    e.psnr =
        mse > 0 ? 10 * std::log10(std::max(peak, 1e-300) * std::max(peak, 1e-300) / mse) : INFINITY;
    e.mean_a /= double(e.pixels);
    e.mean_b /= double(e.pixels);
    return e;
}

Image difference_image(const Image& a, const Image& b, double scale) {
    assert(a.width == b.width && a.height == b.height);
    Image out(a.width, a.height);
    std::vector<double> d(a.pixels.size());
    double largest = 0;
    for (size_t i = 0; i < d.size(); ++i) {
        d[i] = std::abs(luminance(a.pixels[i]) - luminance(b.pixels[i]));
        largest = std::max(largest, d[i]);
    }
    if (scale <= 0) scale = largest > 0 ? largest : 1;
    // Piecewise-linear ramp black -> blue -> green -> yellow -> red.
    const Vec3 ramp[] = {{0, 0, 0}, {0, 0, 1}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}};
    for (size_t i = 0; i < d.size(); ++i) {
        double t = std::clamp(d[i] / scale, 0.0, 1.0) * 4;
        int k = std::min(3, int(t));
        double f = t - k;
        out.pixels[i] = ramp[k] * (1 - f) + ramp[k + 1] * f;
    }
    return out;
}

}  // namespace penumbra
