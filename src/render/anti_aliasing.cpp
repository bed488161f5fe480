#include "render/anti_aliasing.h"

#include <algorithm>
#include <cmath>

#include "core/parallel.h"

namespace penumbra {

namespace {
// Pixels per unit of work: small enough to share the few refined pixels among threads, large
// enough that the deadline check and the counts cost nothing.
constexpr size_t kChunk = 16;
// Chunks between two progress reports (from the calling thread).
constexpr size_t kChunksPerBatch = 256;
// Added to a contrast's denominator so that channels of exactly zero do not divide by zero.
constexpr double kContrastFloor = 1e-12;
}  // namespace

PixelAgreement::PixelAgreement(int width, int height)
    : width_(width), height_(height), pixels_(size_t(width) * size_t(height)) {}

void PixelAgreement::add(int x, int y, Vec3 radiance, uint64_t path) {
    Pixel& p = pixels_[size_t(y) * size_t(width_) + size_t(x)];
    if (p.samples++ == 0) {
        p.first_path = path;
        p.lo = p.hi = radiance;
        return;
    }
    p.mixed |= path != p.first_path;
    p.lo = min(p.lo, radiance);
    p.hi = max(p.hi, radiance);
}

std::vector<uint32_t> PixelAgreement::disagreeing(double contrast) const {
    std::vector<uint32_t> out;
    auto differs = [&](const Pixel& a, int x, int y) {
        return x >= 0 && y >= 0 && x < width_ && y < height_ &&
               pixels_[size_t(y) * size_t(width_) + size_t(x)].first_path != a.first_path;
    };
    for (int y = 0; y < height_; ++y)
        for (int x = 0; x < width_; ++x) {
            const Pixel& p = pixels_[size_t(y) * size_t(width_) + size_t(x)];
            bool refine = p.mixed || differs(p, x - 1, y) || differs(p, x + 1, y) ||
                          differs(p, x, y - 1) || differs(p, x, y + 1);
            for (int c = 0; c < 3 && !refine; ++c)
                refine = p.hi[c] - p.lo[c] > contrast * (p.hi[c] + p.lo[c] + kContrastFloor);
            if (refine) out.push_back(uint32_t(size_t(y) * size_t(width_) + size_t(x)));
        }
    return out;
}

RefineResult refine_pixels(Image& image, int base_samples, const std::vector<uint32_t>& pixels,
                           const RefineSettings& s, const FilmSampler& sample,
                           const Deadline& deadline, const ProgressFn& progress) {
    RefineResult out;
    size_t chunks = (pixels.size() + kChunk - 1) / kChunk;
    std::vector<RayCounts> chunk_rays(chunks);
    std::vector<char> chunk_done(chunks, 0);
    int side = std::max(1, int(std::sqrt(double(s.samples))));
    while ((side + 1) * (side + 1) <= s.samples) ++side;
    int stratified = side * side;
    for (size_t first = 0; first < chunks; first += kChunksPerBatch) {
        size_t count = std::min(kChunksPerBatch, chunks - first);
        parallel_for(count, s.threads, [&](size_t k) {
            size_t chunk = first + k;
            if (deadline.expired()) return;
            size_t end = std::min(pixels.size(), (chunk + 1) * kChunk);
            for (size_t i = chunk * kChunk; i < end; ++i) {
                uint32_t pixel = pixels[i];
                int x = int(pixel % uint32_t(s.width)), y = int(pixel / uint32_t(s.width));
                Vec3 sum = image.pixels[pixel] * double(base_samples);
                // Streams apart from the first passes' (which index by pass, not by sample).
                Rng rng(s.seed, s.stream ^ 0x616161ULL, pixel, 0);
                for (int j = 0; j < s.samples; ++j) {
                    Vec2 u = rng.uniform2();
                    Vec2 f =
                        j < stratified ? Vec2{(j % side + u.x) / side, (j / side + u.y) / side} : u;
                    Vec3 v = sample(x, y, f, chunk_rays[chunk]);
                    // As in the first passes: a non-finite sample is dropped.
                    if (is_finite(v)) sum += v;
                }
                image.pixels[pixel] = sum / double(base_samples + s.samples);
            }
            chunk_done[chunk] = 1;
        });
        if (progress) progress("anti-aliasing", double(first + count) / double(chunks));
    }
    for (size_t c = 0; c < chunks; ++c) {
        out.rays += chunk_rays[c];
        if (!chunk_done[c]) {
            out.cut_short = true;
            continue;
        }
        uint64_t n = std::min(pixels.size(), (c + 1) * kChunk) - c * kChunk;
        out.pixels += n;
        out.samples += n * uint64_t(s.samples);
    }
    return out;
}

}  // namespace penumbra
