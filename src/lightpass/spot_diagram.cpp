#include "lightpass/spot_diagram.h"

#include <algorithm>
#include <cmath>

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
    // The view: the samples where something happens (shadows, caustics, refinement), or all
    // that met geometry if nothing does, with a margin.
    bool eventful = std::any_of(samples.begin(), samples.end(),
                                [](const SpotSample& s) { return s.kind != SpotKind::Lit; });
    if (crop && !samples.empty()) {
        u0 = v0 = 1;
        u1 = v1 = 0;
        for (const SpotSample& s : samples) {
            if (eventful && s.kind == SpotKind::Lit) continue;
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
    // Each sample fills its cell; cells three or more pixels across get a darker outline, so
    // the quadtree shows as in the paper's figure.
    for (const SpotSample* s : order) {
        double x0 = (s->v - 0.5 * s->cv - v0) / (v1 - v0) * width;
        double x1 = (s->v + 0.5 * s->cv - v0) / (v1 - v0) * width;
        double y0 = (s->u - 0.5 * s->cu - u0) / (u1 - u0) * height;
        double y1 = (s->u + 0.5 * s->cu - u0) / (u1 - u0) * height;
        int xa = std::max(0, int(std::floor(x0))), xb = std::min(width - 1, int(std::ceil(x1)) - 1);
        int ya = std::max(0, int(std::floor(y0))),
            yb = std::min(height - 1, int(std::ceil(y1)) - 1);
        if (xb < xa || yb < ya) continue;
        bool outline = x1 - x0 >= 3 && y1 - y0 >= 3;
        Vec3 c = colour(s->kind);
        for (int y = ya; y <= yb; ++y)
            for (int x = xa; x <= xb; ++x) {
                bool edge = outline && (x == xa || x == xb || y == ya || y == yb);
                img.at(x, y) = edge ? c * 0.45 : c;
            }
    }
    return img;
}

}  // namespace penumbra
