#include "lightpass/spot_diagram.h"

#include <algorithm>

namespace penumbra {

namespace {

Vec3 colour(SpotKind k) {
    switch (k) {
        case SpotKind::Lit:
            return {0.55, 0.55, 0.55};
        case SpotKind::Shadow:
            return {0.05, 0.1, 0.9};
        case SpotKind::Caustic:
            return {1.0, 0.85, 0.2};
        case SpotKind::EdgeAdded:
            return {0.95, 0.1, 0.1};
        case SpotKind::FocusAdded:
            return {0.1, 0.9, 0.2};
    }
    return Vec3(1.0);
}

}  // namespace

Image draw_spot_diagram(const std::vector<SpotSample>& samples, int width, bool crop) {
    double u0 = 0, u1 = 1, v0 = 0, v1 = 1;
    if (crop && !samples.empty()) {
        u0 = v0 = 1;
        u1 = v1 = 0;
        for (const SpotSample& s : samples) {
            u0 = std::min(u0, double(s.u - s.cu));
            u1 = std::max(u1, double(s.u + s.cu));
            v0 = std::min(v0, double(s.v - s.cv));
            v1 = std::max(v1, double(s.v + s.cv));
        }
        double mu = 0.05 * (u1 - u0), mv = 0.05 * (v1 - v0);
        u0 = std::max(0.0, u0 - mu), u1 = std::min(1.0, u1 + mu);
        v0 = std::max(0.0, v0 - mv), v1 = std::min(1.0, v1 + mv);
    }
    // Keep the parameter square's aspect: v spans 2 pi of azimuth, u spans z's 2.
    double aspect = (u1 - u0) / std::max(1e-9, (v1 - v0)) * 0.5;
    int height = std::clamp(int(width * aspect), 16, 4 * width);
    Image img(width, height);
    for (Vec3& p : img.pixels) p = Vec3(0.12);
    // Coarse samples first, so the refined ones show on top.
    std::vector<const SpotSample*> order;
    order.reserve(samples.size());
    for (const SpotSample& s : samples) order.push_back(&s);
    std::stable_sort(order.begin(), order.end(),
                     [](const SpotSample* a, const SpotSample* b) { return a->depth < b->depth; });
    for (const SpotSample* s : order) {
        double x = (s->v - v0) / (v1 - v0) * width, y = (s->u - u0) / (u1 - u0) * height;
        int xi = int(x), yi = int(y);
        if (xi < 0 || yi < 0 || xi >= width || yi >= height) continue;
        img.at(xi, yi) = colour(s->kind);
    }
    return img;
}

}  // namespace penumbra
