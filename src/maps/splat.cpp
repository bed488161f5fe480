#include "maps/splat.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cassert>
#include <optional>
#include <vector>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "maps/disc_profile.h"

namespace penumbra {

namespace {

constexpr double kTruncation2 = 9.0;  // Mahalanobis distance^2 at 3 sigma
// The Gaussian's value at the cut, subtracted so the kernel falls continuously to zero there:
// with a hard cut, texels popping in and out of the support as the splat point moves change the
// normalisation by ~0.2%, which shows as a faint moire in smooth fields.
const double kCutValue = std::exp(-0.5 * kTruncation2);
constexpr double kMinVariance = 0.25;  // (0.5 texel)^2: the minor-axis floor
// The floor of a shadow line's Gaussian deposit from a cell of the initial grid
// (Splat::lattice_floor), O's and U's alike. The ratio form divides O by U, and where the
// confusion discs are wide O is smooth while U is the lattice of pencil kernels. Pencils about
// a texel apart with kernels under a texel (plate1b-r050 at 512 x 512: 1.16 texels apart,
// sigma 0.7 texel) sampled so unevenly that U beat by +-1.5% against the texels, over about 7
// texels, and O / U dipped below 1 in the umbra: faint stripes along the grid's rows there,
// and a stair-step along the umbra's edge (tests/exactness_test.cpp, UmbraIsEven...). At 0.8
// texel both are gone; at 0.7 the beat was still +-0.5%. Refined cells keep the half-texel
// floor (refinement narrows their kernels on purpose, down to half a texel under sharp
// discs), and so do disc kernels, caustics and interreflection, whose sharpness needs it.
constexpr double kShadowMinorSigma = 0.8;
constexpr int kBoundarySamples = 32;  // points on a curved map's kernel outline

// The texels one splat touches and their unnormalised weights (Gaussian times area), built
// per thread so concurrent splats never share it.
struct Scratch {
    std::vector<size_t> index;
    std::vector<double> weight;
    void clear() {
        index.clear();
        weight.clear();
    }
    void push(size_t i, double w) {
        index.push_back(i);
        weight.push_back(w);
    }
    // push(first + k, w[k] * area[k]) for k = 0 .. n - 1 where w[k] > 0 and area[k] > 0
    // (area null: 1), without a branch per texel.
    void push_run(size_t first, const double* w, const float* area, int n) {
        size_t at = index.size();
        index.resize(at + size_t(n));
        weight.resize(at + size_t(n));
        size_t* to_index = index.data() + at;
        double* to_weight = weight.data() + at;
        size_t kept = 0;
        for (int k = 0; k < n; ++k) {
            double a = area ? double(area[k]) : 1.0;
            to_index[kept] = first + size_t(k);
            to_weight[kept] = w[k] * a;
            kept += w[k] > 0 && a > 0;
        }
        index.resize(at + kept);
        weight.resize(at + kept);
    }
};

Scratch& scratch(int which) {
    thread_local Scratch s[2];
    return s[which];
}

inline int64_t round_to_int(double x) { return int64_t(x + (x >= 0 ? 0.5 : -0.5)); }

inline void atomic_add(int64_t& target, int64_t v) {
    std::atomic_ref<int64_t>(target).fetch_add(v, std::memory_order_relaxed);
}

double weight_sum(const Scratch& s) {
    double sum = 0;
    for (double w : s.weight) sum += w;
    return sum;
}

#if defined(__x86_64__)
// The plain adds of add_shares four texels at a time, for k = 0 .. n - 1 with n a multiple of
// 4: each share rounded half away from zero as round_to_int does (x + copysign(1/2, x),
// truncated), and turned into an integer exactly, which holds for shares under 2^51 quanta.
// acc gets the quanta added.
[[gnu::target("avx2")]] void add_plain_avx2(TexelPower* texels, const size_t* index,
                                            const double* weight, size_t n, const double f[3],
                                            int64_t acc[3]) {
    const __m256d magic = _mm256_set1_pd(0x1.8p52);
    const __m256i magic_bits = _mm256_castpd_si256(magic);
    const __m256d sign = _mm256_set1_pd(-0.0), half = _mm256_set1_pd(0.5);
    const __m256d fc[3] = {_mm256_set1_pd(f[0]), _mm256_set1_pd(f[1]), _mm256_set1_pd(f[2])};
    __m256i sum[3] = {_mm256_setzero_si256(), _mm256_setzero_si256(), _mm256_setzero_si256()};
    alignas(32) int64_t v[3][4];
    for (size_t k = 0; k < n; k += 4) {
        for (size_t q = 0; q < 4 && k + 16 + q < n; ++q)
            __builtin_prefetch(&texels[index[k + 16 + q]], 1);
        __m256d w = _mm256_loadu_pd(weight + k);
        for (int c = 0; c < 3; ++c) {
            __m256d x = _mm256_mul_pd(w, fc[c]);
            __m256d y = _mm256_add_pd(x, _mm256_or_pd(_mm256_and_pd(x, sign), half));
            __m256d t = _mm256_round_pd(y, _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC);
            __m256i i = _mm256_sub_epi64(_mm256_castpd_si256(_mm256_add_pd(t, magic)), magic_bits);
            sum[c] = _mm256_add_epi64(sum[c], i);
            _mm256_store_si256(reinterpret_cast<__m256i*>(v[c]), i);
        }
        for (size_t q = 0; q < 4; ++q) {
            int64_t* t = texels[index[k + q]].rgb;
            t[0] += v[0][q];
            t[1] += v[1][q];
            t[2] += v[2][q];
        }
    }
    for (int c = 0; c < 3; ++c) {
        _mm256_store_si256(reinterpret_cast<__m256i*>(v[c]), sum[c]);
        acc[c] += v[c][0] + v[c][1] + v[c][2] + v[c][3];
    }
}
#endif

// Adds total * weight / sum(weights) quanta to each texel. Rounding every share would lose or
// gain up to half a quantum per texel, so the rounding residual goes to the texel of largest
// weight: the texels receive exactly `total`, whatever the kernel. With kAtomic the additions
// are atomic, else plain (the caller holds the texels' pages).
// `sum` is the weights' sum, taken in their order (the quanta depend on its last bits), and
// `best` the index of the first largest.
template <bool kAtomic>
int add_shares(TexelPower* texels, const Scratch& s, const int64_t total[3], double sum,
               size_t best) {
    if (!(sum > 0)) return 0;
    double f[3];
    int64_t acc[3] = {0, 0, 0};
    for (int c = 0; c < 3; ++c) f[c] = double(total[c]) / sum;
    const size_t n = s.weight.size();
    const size_t* index = s.index.data();
    const double* weight = s.weight.data();
    size_t k = 0;
#if defined(__x86_64__)
    if (!kAtomic && use_avx2()) {
        // Weights are non-negative, so the largest share is the largest weight's.
        double largest = weight[best] * std::max({std::abs(f[0]), std::abs(f[1]), std::abs(f[2])});
        if (largest < 0x1p50) {
            k = n & ~size_t(3);
            add_plain_avx2(texels, index, weight, k, f, acc);
        }
    }
#endif
    // A splat's texels lie in rows a level's width apart, too short for the hardware to
    // prefetch: each texel is fetched kAhead texels before its turn.
    constexpr size_t kAhead = 16;
    for (; k < n; ++k) {
        if (k + kAhead < n) __builtin_prefetch(&texels[index[k + kAhead]], 1);
        int64_t* t = texels[index[k]].rgb;
        double w = weight[k];
        for (int c = 0; c < 3; ++c) {
            int64_t v = round_to_int(f[c] * w);
            if constexpr (kAtomic) {
                if (v != 0) atomic_add(t[c], v);
            } else {
                t[c] += v;
            }
            acc[c] += v;
        }
    }
    for (int c = 0; c < 3; ++c) {
        int64_t rest = total[c] - acc[c];
        if (rest == 0) continue;
        if constexpr (kAtomic)
            atomic_add(texels[index[best]].rgb[c], rest);
        else
            texels[index[best]].rgb[c] += rest;
    }
    return int(n);
}

// Deposits `total` over the texels of s (add_shares). With PageMarks, the pages are locked in
// increasing order and marked written, and the adds are plain; without, they are atomic.
int commit(TexelPower* texels, const Scratch& s, const int64_t total[3], const PageMarks* marks) {
    const size_t n = s.weight.size();
    const size_t* index = s.index.data();
    const double* weight = s.weight.data();
    double sum = 0;
    size_t best = 0;
    if (!marks) {
        for (size_t k = 0; k < n; ++k) {
            sum += weight[k];
            if (weight[k] > weight[best]) best = k;
        }
        return add_shares<true>(texels, s, total, sum, best);
    }
    assert(marks->locks && marks->flags);
    // The pages the texels lie on, with the weights' sum in the same pass.
    thread_local std::vector<size_t> page_list;
    std::vector<size_t>& pages = page_list;
    pages.clear();
    size_t last = SIZE_MAX;
    for (size_t k = 0; k < n; ++k) {
        size_t page = marks->page_of(&texels[index[k]]);
        if (page != last) pages.push_back(page);
        last = page;
        sum += weight[k];
        if (weight[k] > weight[best]) best = k;
    }
    // Rows come in order, but mirror images and seams add texels out of it.
    if (!std::is_sorted(pages.begin(), pages.end())) std::sort(pages.begin(), pages.end());
    pages.erase(std::unique(pages.begin(), pages.end()), pages.end());
    for (size_t page : pages) {
        lock_page(marks->locks, page);
        marks->flags[page] = 1;  // under the page's lock
    }
    int written = add_shares<false>(texels, s, total, sum, best);
    for (size_t page : pages) unlock_page(marks->locks, page);
    return written;
}

struct Inverse2 {
    double xx, xy, yy;
};
Inverse2 inverse(double sxx, double sxy, double syy) {
    double det = sxx * syy - sxy * sxy;
    return {syy / det, -sxy / det, sxx / det};
}

// An affine involution of chart texel coordinates, x -> L x + t: the mirror across a chart
// border or a band end (or two perpendicular mirrors in turn, a half turn about a corner).
struct Mirror {
    double l00 = 1, l01 = 0, l10 = 0, l11 = 1, tx = 0, ty = 0;
    Vec2 apply(Vec2 p) const { return {l00 * p.x + l01 * p.y + tx, l10 * p.x + l11 * p.y + ty}; }
    Mirror then(const Mirror& o) const {  // o after this
        return {o.l00 * l00 + o.l01 * l10,      o.l00 * l01 + o.l01 * l11,
                o.l10 * l00 + o.l11 * l10,      o.l10 * l01 + o.l11 * l11,
                o.l00 * tx + o.l01 * ty + o.tx, o.l10 * tx + o.l11 * ty + o.ty};
    }
};

// A Gaussian kernel in texel coordinates: centre and covariance.
struct GridKernel {
    double cx, cy, sxx, sxy, syy;
};

// The kernel whose value at x is the original's at M(x): the mirror image of the kernel.
// M is an involution, so its centre is M(centre) and its covariance L Sigma L^T.
GridKernel mirrored(const GridKernel& k, const Mirror& m) {
    Vec2 c = m.apply({k.cx, k.cy});
    // L Sigma, then (L Sigma) L^T.
    double a00 = m.l00 * k.sxx + m.l01 * k.sxy, a01 = m.l00 * k.sxy + m.l01 * k.syy;
    double a10 = m.l10 * k.sxx + m.l11 * k.sxy, a11 = m.l10 * k.sxy + m.l11 * k.syy;
    return {c.x, c.y, a00 * m.l00 + a01 * m.l01, a00 * m.l10 + a01 * m.l11,
            a10 * m.l10 + a11 * m.l11};
}

constexpr int kMaxMirrors = 8;

struct Mirrors {
    int count = 0;
    std::array<Mirror, kMaxMirrors> m;
    std::array<Vec2, kMaxMirrors> normal;  // unit inward normal in world-scaled coordinates
    bool push(const Mirror& mirror, Vec2 n) {
        if (count == kMaxMirrors) return false;
        m[size_t(count)] = mirror;
        normal[size_t(count++)] = n;
        return true;
    }
};

// Edge correction (ALGORITHM.md section 5): the part of a kernel that falls across a straight
// border is folded back across it, i.e. the kernel's mirror image across the border is added.
// A splat still deposits exactly its power (the fold keeps mass, and the weights are
// renormalised anyway), and a uniform field of equal kernels stays uniform right up to the
// border: at depth d inside, the kernels centred inside reach it with Phi(d / sigma) of their
// mass and the mirrored ones with the rest. At a right-angled corner the two mirrors commute
// and the half turn about the corner supplies the mass beyond both, exactly again; other
// corners are left to the renormalisation. Mirrors are taken in world-scaled coordinates
// (x hu, y hv), where they are isometries.
Mirrors find_mirrors(const SurfaceMap& m, int chart, const GridKernel& k) {
    Mirrors out;
    if (m.kind == MapKind::Band) {
        // The band's two ends, straight in the unrolled (flat) metric.
        double reach = 3 * std::sqrt(k.syy);
        if (k.cy < reach) out.push({1, 0, 0, -1, 0, 0}, {0, 1});
        if (m.height - k.cy < reach) out.push({1, 0, 0, -1, 0, 2.0 * m.height}, {0, -1});
        return out;
    }
    if (m.kind != MapKind::Planar) return out;
    const PlanarChart& c = m.charts[size_t(chart)];
    const double hu = c.hu, hv = c.hv;
    // The covariance in world-scaled coordinates, and the kernel's largest reach.
    double qxx = k.sxx * hu * hu, qxy = k.sxy * hu * hv, qyy = k.syy * hv * hv;
    double reach_max =
        3 * std::sqrt(0.5 * (qxx + qyy) + std::sqrt(0.25 * (qxx - qyy) * (qxx - qyy) + qxy * qxy));
    Vec2 p{k.cx * hu, k.cy * hv};
    for (const ChartBorder& b : c.borders) {
        if (b.across >= 0) continue;  // a seam: the kernel continues there (gather_on_level)
        Vec2 a{b.a.x * hu, b.a.y * hv}, e{(b.b.x - b.a.x) * hu, (b.b.y - b.a.y) * hv};
        double len = std::sqrt(e.x * e.x + e.y * e.y);
        if (!(len > 0)) continue;
        Vec2 u = e * (1 / len), n{-u.y, u.x};
        Vec2 d = p - a;
        double depth = n.x * d.x + n.y * d.y, along = u.x * d.x + u.y * d.y;
        double reach = 3 * std::sqrt(n.x * n.x * qxx + 2 * n.x * n.y * qxy + n.y * n.y * qyy);
        if (depth >= reach || depth <= -reach || along < -reach_max || along > len + reach_max)
            continue;
        // X -> X - 2 (n . (X - a)) n in scaled coordinates, conjugated back to texels.
        double off = 2 * (n.x * a.x + n.y * a.y);
        Mirror mir{1 - 2 * n.x * n.x, -2 * n.x * n.y * hv / hu, -2 * n.x * n.y * hu / hv,
                   1 - 2 * n.y * n.y, off * n.x / hu,           off * n.y / hv};
        if (!out.push(mir, n)) break;
    }
    // Right-angled corners: both mirrors in turn.
    int singles = out.count;
    for (int i = 0; i < singles; ++i)
        for (int j = i + 1; j < singles; ++j) {
            Vec2 ni = out.normal[size_t(i)], nj = out.normal[size_t(j)];
            if (std::abs(ni.x * nj.x + ni.y * nj.y) < 1e-6)
                out.push(out.m[size_t(i)].then(out.m[size_t(j)]), {0, 0});
        }
    return out;
}

// The half-planes of a splat's walls in texel coordinates, h0 x + h1 y + h2 >= 0 on the kept
// side, and the mirrors across their foot lines (Wall in splat.h).
struct Clip {
    int count = 0;
    std::array<std::array<double, 3>, kMaxWalls> h{};
    std::array<Mirror, kMaxWalls> mirror{};
    bool keeps(double x, double y) const {
        for (int q = 0; q < count; ++q) {
            const auto& e = h[size_t(q)];
            if (e[0] * x + e[1] * y + e[2] < 0) return false;
        }
        return true;
    }
    // Narrows the columns [i0, i1] of the row whose texel centres are at y to the kept side.
    bool row(double y, int& i0, int& i1) const {
        for (int q = 0; q < count; ++q) {
            const auto& e = h[size_t(q)];
            double rest = e[1] * y + e[2];
            if (std::abs(e[0]) < 1e-12) {
                if (rest < 0) return false;
                continue;
            }
            double edge = -rest / e[0] - 0.5;  // column index where the line crosses
            if (e[0] > 0)
                i0 = std::max(i0, int(std::ceil(edge - 1e-9)));
            else
                i1 = std::min(i1, int(std::floor(edge + 1e-9)));
        }
        return i0 <= i1;
    }
};

// The walls of a splat on a planar map of a quad or polygon, at map point c with frame f. A
// wall whose foot lies along a border the kernel folds across already (find_mirrors) is
// skipped, so the same mass is not folded back twice.
Clip wall_clip(const SurfaceMap& m, MapCoord c, const TangentFrame& f, const Splat& sp,
               double support_texels) {
    Clip out;
    if (m.kind != MapKind::Planar || m.mesh || sp.walls.count == 0) return out;
    const PlanarChart& ch = m.charts[size_t(c.chart)];
    if (support_texels * std::max(ch.hu, ch.hv) > sp.walls.reach) return out;
    for (int q = 0; q < sp.walls.count; ++q) {
        const Wall& wall = sp.walls.wall[size_t(q)];
        double n1 = dot(wall.w, f.e1), n2 = dot(wall.w, f.e2);
        double len = std::sqrt(n1 * n1 + n2 * n2);
        if (!(len > 1e-6)) continue;  // a wall parallel to the surface is no wall
        n1 /= len;
        n2 /= len;
        // In world-scaled coordinates X = (x hu, y hv) the foot is n . X + d0 = 0.
        double d0 = -(n1 * c.x * ch.hu + n2 * c.y * ch.hv) - dot(wall.q - sp.p, wall.w) / len;
        bool border = false;
        for (const ChartBorder& b : ch.borders) {
            if (b.across >= 0) continue;
            // Both ends of the border on the foot line, within a tenth of a texel.
            double ea = n1 * b.a.x * ch.hu + n2 * b.a.y * ch.hv + d0;
            double eb = n1 * b.b.x * ch.hu + n2 * b.b.y * ch.hv + d0;
            double tol = 0.1 * std::min(ch.hu, ch.hv);
            if (std::abs(ea) < tol && std::abs(eb) < tol) border = true;
        }
        if (border) continue;
        auto& e = out.h[size_t(out.count)];
        e = {n1 * ch.hu, n2 * ch.hv, d0};
        // X -> X - 2 (n . X + d0) n, conjugated to texels.
        out.mirror[size_t(out.count)] = {
            1 - 2 * n1 * n1, -2 * n1 * n2 * ch.hv / ch.hu, -2 * n1 * n2 * ch.hu / ch.hv,
            1 - 2 * n2 * n2, -2 * n1 * d0 / ch.hu,         -2 * n2 * d0 / ch.hv};
        ++out.count;
    }
    return out;
}

// The texel areas a splat on a chart of m multiplies its weights by: a planar map's area_rel,
// or none (every area 1) on bands and on charts whose texels are all whole. Both give the same
// bits: a weight times 1 is itself.
const float* planar_area(const SurfaceMap& m, int chart) {
    if (m.kind != MapKind::Planar || m.charts[size_t(chart)].unit_area) return nullptr;
    return m.area_rel.data();
}

// Planar charts and bands: the map is affine (an isometry up to the axis scales), so the
// Gaussian is evaluated directly in texel space, one row at a time. Along a row the exponent
// is quadratic in the column, so consecutive weights follow a two-multiply recurrence and
// only the first texel of each row needs an exp().
void grid_kernel(const SurfaceMap& m, int chart, const GridKernel& k, SplatKernel kernel,
                 const Clip& clip, Scratch& s) {
    GridRect r = m.chart_rect(chart);
    bool wrap = m.kind == MapKind::Band;
    const float* area = planar_area(m, chart);
    size_t stride = size_t(m.width);
    auto column = [&](int i) {
        if (wrap) i = ((i % r.w) + r.w) % r.w;
        return size_t(r.x0 + i);
    };
    // Limits a row's column span to the chart (or to one turn of the band).
    auto limit = [&](int& i0, int& i1, double centre) {
        if (!wrap) {
            i0 = std::max(i0, 0);
            i1 = std::min(i1, r.w - 1);
        } else if (i1 - i0 + 1 > r.w) {
            i0 = int(std::floor(centre - 0.5 * r.w));
            i1 = i0 + r.w - 1;
        }
    };
    double ey = 3 * std::sqrt(k.syy), ex = 3 * std::sqrt(k.sxx);
    int j0 = std::max(0, int(std::ceil(k.cy - ey - 0.5)));
    int j1 = std::min(r.h - 1, int(std::floor(k.cy + ey - 0.5)));
    if (kernel == SplatKernel::Circular) {
        // Axis-aligned in texel space: the weight factors into a column and a row profile
        // (one exp per row and per column, none per texel), truncated to the 3-sigma circle.
        int c0 = int(std::ceil(k.cx - ex - 0.5)), c1 = int(std::floor(k.cx + ex - 0.5));
        limit(c0, c1, k.cx);
        if (c1 < c0 || j1 < j0) return;
        thread_local std::vector<double> gx;
        gx.resize(size_t(c1 - c0 + 1));
        for (int i = c0; i <= c1; ++i) {
            double dx = i + 0.5 - k.cx;
            gx[size_t(i - c0)] = std::exp(-0.5 * dx * dx / k.sxx);
        }
        for (int j = j0; j <= j1; ++j) {
            double dy = j + 0.5 - k.cy;
            double rest = kTruncation2 - dy * dy / k.syy;
            if (rest <= 0) continue;
            double half = std::sqrt(rest * k.sxx);
            int i0 = std::max(c0, int(std::ceil(k.cx - half - 0.5)));
            int i1 = std::min(c1, int(std::floor(k.cx + half - 0.5)));
            if (clip.count && !clip.row(j + 0.5, i0, i1)) continue;
            double gy = std::exp(-0.5 * dy * dy / k.syy);
            size_t row = size_t(r.y0 + j) * stride;
            for (int i = i0; i <= i1; ++i) {
                size_t idx = row + column(i);
                double a = area ? double(area[idx]) : 1.0;
                double g = gx[size_t(i - c0)] * gy - kCutValue;
                if (a > 0 && g > 0) s.push(idx, g * a);
            }
        }
        return;
    }
    Inverse2 p = inverse(k.sxx, k.sxy, k.syy);
    double step = std::exp(-p.xx);
    for (int j = j0; j <= j1; ++j) {
        double dy = j + 0.5 - k.cy;
        // Columns where the Mahalanobis distance is within 3: a quadratic in dx.
        double disc = (p.xy * dy) * (p.xy * dy) - p.xx * (p.yy * dy * dy - kTruncation2);
        if (disc < 0) continue;
        double sq = std::sqrt(disc);
        double lo = (-p.xy * dy - sq) / p.xx, hi = (-p.xy * dy + sq) / p.xx;
        int i0 = int(std::ceil(k.cx + lo - 0.5)), i1 = int(std::floor(k.cx + hi - 0.5));
        limit(i0, i1, k.cx + 0.5 * (lo + hi));
        if (i1 < i0 || (clip.count && !clip.row(j + 0.5, i0, i1))) continue;
        double dx = i0 + 0.5 - k.cx;
        double g = std::exp(-0.5 * (p.xx * dx * dx + 2 * p.xy * dx * dy + p.yy * dy * dy));
        double ratio = std::exp(-0.5 * (p.xx * (2 * dx + 1) + 2 * p.xy * dy));
        size_t row = size_t(r.y0 + j) * stride;
        for (int i = i0; i <= i1; ++i) {
            size_t idx = row + column(i);
            double a = area ? double(area[idx]) : 1.0;
            if (a > 0) s.push(idx, std::max(g - kCutValue, 0.0) * a);
            g *= ratio;
            ratio *= step;
        }
    }
}

// The kernel and its mirror images across the borders it reaches. A texel under both gets
// two entries; commit() adds them as it adds any other.
// With walls (Clip), only texels on their kept side take weight, and the kernel's mirror
// images across their foot lines are added too.
void grid_gaussian(const SurfaceMap& m, MapCoord c, const KernelShape& ks, SplatKernel kernel,
                   const Clip& clip, Scratch& s) {
    GridKernel k{c.x, c.y, ks.sxx, ks.sxy, ks.syy};
    grid_kernel(m, c.chart, k, kernel, clip, s);
    Mirrors mirrors = find_mirrors(m, c.chart, k);
    for (int q = 0; q < mirrors.count; ++q)
        grid_kernel(m, c.chart, mirrored(k, mirrors.m[size_t(q)]), kernel, clip, s);
    for (int q = 0; q < clip.count; ++q)
        grid_kernel(m, c.chart, mirrored(k, clip.mirror[size_t(q)]), kernel, clip, s);
}

// World-space covariance (2x2 on the tangent axes) from the texel-space one: discs and
// spheres use an isotropic local texel scale.
Inverse2 world_inverse(const KernelShape& k, const TangentFrame& f, double* max_sigma) {
    double h2 = 1 / (f.texels_per_unit1 * f.texels_per_unit1);
    double sxx = k.sxx * h2, sxy = k.sxy * h2, syy = k.syy * h2;
    double m = 0.5 * (sxx + syy), d = 0.5 * (sxx - syy);
    *max_sigma = std::sqrt(m + std::sqrt(d * d + sxy * sxy));
    return inverse(sxx, sxy, syy);
}

// Discs: the concentric map bends kernels near its diagonals and centre, so weights come from
// distances in the disc's plane between the splat point and each texel's centroid. Near the
// rim the kernel is folded back across it (the edge correction of grid_gaussian, the rim taken
// as locally straight): a texel at radius rho also takes the kernel's value at its radial
// mirror image, radius 2 r - rho.
void disc_gaussian(const SurfaceMap& m, Vec3 p, const KernelShape& k, const TangentFrame& f,
                   Scratch& s) {
    double max_sigma;
    Inverse2 pw = world_inverse(k, f, &max_sigma);
    Vec3 d = p - m.center;
    Vec2 pl{dot(d, m.frame.s), dot(d, m.frame.t)};
    bool fold = length(Vec3(pl.x, pl.y, 0)) > m.radius - 3 * max_sigma;
    // Outline of the 3-sigma ellipse (Cholesky factor of the covariance) mapped to the square,
    // points beyond the rim by their mirror images: its bounding box bounds the kernel's
    // texels.
    double h2 = 1 / (f.texels_per_unit1 * f.texels_per_unit1);
    double l11 = std::sqrt(k.sxx * h2), l21 = k.sxy * h2 / l11;
    double l22 = std::sqrt(std::max(k.syy * h2 - l21 * l21, 0.0));
    double half = 0.5 * m.resolution;
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    auto extend = [&](Vec2 w) {
        Vec2 sq = disc_to_square(w);
        x0 = std::min(x0, (sq.x + 1) * half);
        x1 = std::max(x1, (sq.x + 1) * half);
        y0 = std::min(y0, (sq.y + 1) * half);
        y1 = std::max(y1, (sq.y + 1) * half);
    };
    for (int q = 0; q <= kBoundarySamples; ++q) {
        Vec2 o{0, 0};
        if (q < kBoundarySamples) {
            double th = 2 * kPi * q / kBoundarySamples;
            double cx = 3 * std::cos(th), cy = 3 * std::sin(th);
            o = {l11 * cx, l21 * cx + l22 * cy};
        }
        Vec2 w = (pl + o) * (1 / m.radius);
        double r = std::sqrt(w.x * w.x + w.y * w.y);
        if (r > 1) {
            extend(w * (1 / r));
            if (r < 2) extend(w * ((2 - r) / r));
        } else {
            extend(w);
        }
    }
    int R = m.resolution;
    int i0 = std::max(0, int(std::floor(x0 - 1.5))),
        i1 = std::min(R - 1, int(std::floor(x1 + 1.5)));
    int j0 = std::max(0, int(std::floor(y0 - 1.5))),
        j1 = std::min(R - 1, int(std::floor(y1 + 1.5)));
    auto weight = [&](double dx, double dy) {
        double mq = pw.xx * dx * dx + 2 * pw.xy * dx * dy + pw.yy * dy * dy;
        return mq < kTruncation2 ? std::exp(-0.5 * mq) - kCutValue : 0.0;
    };
    for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
            const float* q = &m.disc_xy[2 * (size_t(j) * size_t(R) + size_t(i))];
            double qx = q[0] * m.radius, qy = q[1] * m.radius;
            double w = weight(qx - pl.x, qy - pl.y);
            if (fold) {
                double rho = std::sqrt(qx * qx + qy * qy);
                if (rho > 0) {
                    double mirror = (2 * m.radius - rho) / rho;
                    w += weight(qx * mirror - pl.x, qy * mirror - pl.y);
                }
            }
            if (w > 0) s.push(size_t(j) * size_t(R) + size_t(i), w);
        }
}

// theta / sin(theta) for the angle theta with sine s and cosine c: the factor that turns a
// chord's tangential part into the geodesic distance on the unit sphere. Kernels on sphere
// maps cover a few degrees, so the series of asin(s) / s (eight terms, relative error under
// 1.1e-7 up to theta = 0.5) stands in for atan2, which took 12% of a light pass on a scene
// with a diffuse ball.
inline double geodesic_factor(double s, double c) {
    if (!(c > 0.8775825618903728) || !(s > 1e-12)) return s > 1e-12 ? std::atan2(s, c) / s : 1;
    double x = s * s;
    // c_k = (2k)! / (4^k (k!)^2 (2k + 1)), k = 0..7, by Horner's rule.
    return 1 + x * (1.0 / 6 +
                    x * (3.0 / 40 +
                         x * (5.0 / 112 +
                              x * (35.0 / 1152 + x * (63.0 / 2816 + x * (231.0 / 13312 +
                                                                         x * (143.0 / 10240)))))));
}

// Spheres: the kernel lives on the sphere; each texel's offset from the splat point is its
// geodesic (azimuthal-equidistant) tangent vector, so kernels run across cube faces unchanged.
// Weights include each texel's area: the cube map is not area preserving.
void cube_gaussian(const SurfaceMap& m, const KernelShape& k, const TangentFrame& f, Scratch& s) {
    double max_sigma;
    Inverse2 pw = world_inverse(k, f, &max_sigma);
    const Vec3 n = f.n;
    const double r = m.radius;
    double alpha = std::min(3 * max_sigma / r, kPi);
    double cos_alpha = std::cos(alpha);
    const double face_reach = std::acos(1 / std::sqrt(3.0));  // centre to corner of a face
    int R = m.resolution;
    double inv = 2.0 / R;
    for (int face = 0; face < 6; ++face) {
        const Vec3 a = m.face_axis[size_t(face)], fs = m.face_s[size_t(face)],
                   ft = m.face_t[size_t(face)];
        double angle = std::acos(std::clamp(dot(n, a), -1.0, 1.0));
        if (angle - alpha > face_reach + 1e-9) continue;
        double u0 = -1, u1 = 1, v0 = -1, v1 = 1;
        if (angle + alpha < 0.49 * kPi) {
            // The cap lies in front of the face plane: its gnomonic image is convex, bounded
            // by the images of its outline.
            u0 = v0 = INFINITY;
            u1 = v1 = -INFINITY;
            for (int q = 0; q <= kBoundarySamples; ++q) {
                Vec3 w = n;
                if (q < kBoundarySamples) {
                    double th = 2 * kPi * q / kBoundarySamples;
                    w = n * cos_alpha +
                        (f.e1 * std::cos(th) + f.e2 * std::sin(th)) * std::sin(alpha);
                }
                double along = dot(w, a);
                double u = dot(w, fs) / along, v = dot(w, ft) / along;
                u0 = std::min(u0, u);
                u1 = std::max(u1, u);
                v0 = std::min(v0, v);
                v1 = std::max(v1, v);
            }
            if (u0 > 1 || v0 > 1 || u1 < -1 || v1 < -1) continue;
        }
        int i0 = std::max(0, int(std::floor((u0 + 1) / inv)) - 1);
        int i1 = std::min(R - 1, int(std::floor((std::min(u1, 1.0) + 1) / inv)) + 1);
        int j0 = std::max(0, int(std::floor((v0 + 1) / inv)) - 1);
        int j1 = std::min(R - 1, int(std::floor((std::min(v1, 1.0) + 1) / inv)) + 1);
        for (int j = j0; j <= j1; ++j) {
            double v = (j + 0.5) * inv - 1;
            for (int i = i0; i <= i1; ++i) {
                double u = (i + 0.5) * inv - 1;
                Vec3 q = a + fs * u + ft * v;
                q = q * (1 / std::sqrt(1 + u * u + v * v));
                double cos_t = dot(q, n);
                if (cos_t < cos_alpha) continue;
                Vec3 w = q - n * cos_t;
                double sin_t = length(w);
                double scale = r * geodesic_factor(sin_t, cos_t);
                double d1 = dot(w, f.e1) * scale, d2 = dot(w, f.e2) * scale;
                double mq = pw.xx * d1 * d1 + 2 * pw.xy * d1 * d2 + pw.yy * d2 * d2;
                if (mq >= kTruncation2) continue;
                size_t idx = (size_t(face) * size_t(R) + size_t(j)) * size_t(R) + size_t(i);
                s.push(idx, (std::exp(-0.5 * mq) - kCutValue) *
                                m.face_area[size_t(j) * size_t(R) + size_t(i)] *
                                double(m.area_rel[idx]));
            }
        }
    }
}

// A disc kernel goes to the pyramid level where its minor semi-axis is at least this many
// texels (or the Gaussian's sigma is kLevelSigma / 2, whichever is coarser): the rim is then
// smoothed by at least the 0.5 texel floor and the read-back's tent, about 8% of the radius
// (a 2.6% wider variance), and a round splat costs about pi (8 + 2)^2 texel writes at most.
// At 12 texels (5%, 1.2%) the exactness family's L1 was the same within 0.0004 (thin disc
// 0.0039 against 0.0043 here, the rest within 0.0002) and a glass ball's caustic under a
// disc luminaire 0.0641 against 0.0619 here, for 19% more texel writes on room-spheres. At
// 6 texels the thin disc and the tilted receiver lost another 0.0003 to 0.0004.
constexpr double kDiscLevelTexels = 8;
// A kernel whose support would cover more than this many texels on the level its minor axis
// picks (a long thin pencil footprint on a receiver at a grazing angle, a caustic near a line
// focus, such a Gaussian convolved with a confusion disc) goes coarser until it covers about
// this many, but never so coarse that its minor axis falls under kMinMinorTexels (a Gaussian's
// sigma) or kDiscMinTexels (a disc's minor semi-axis). With the minor axis alone deciding, the
// demo's light pass made 1.3e9 texel writes, 2700 a splat, and took 115 s. At 1500 instead
// of 750 the exactness family, the caustic profiles and the demo's references were the same
// to the digits they print, for 10% more texel writes on room-spheres.
constexpr double kTexelBudget = 750;
// A smooth deposit (Splat::smooth: interreflection, whose kernels are density estimates as wide
// as the diffuse rays' spacing) goes to a level kSmoothLevelScale times coarser than the
// rules above pick, and its budget shrinks by the square: 4 times fewer texel writes. Read
// back, its variance widens by the tent's 1/6 texel^2 per axis at that level, at most 17%
// for a sigma of one texel.
constexpr double kSmoothLevelScale = 2;
constexpr double kMinMinorTexels = 1;
constexpr double kDiscMinTexels = 4;
// A disc under this multiple of the Gaussian's minor sigma is folded into it as the Gaussian
// of its variance (a quarter of its semi-axes squared), as is one that the Gaussian reaches
// past (disc_spread). Measured on the
// exactness tests (tests/exactness_test.cpp): at 0.5, penumbrae under small luminaires (R/d = 0.02,
// discs of a few texels next to refined pencils) got 2-3x the old error and light in the umbra, as
// the disc kernels of O no longer matched U's pencil kernels where refinement grades; at 2 those
// cases are back to within 0.3% of the Gaussian's and the wide ones keep the disc.
constexpr double kDiscFold = 2;

// The disc in texel units on one level: E maps the unit disc onto it, centred at (cx, cy).
struct DiscTexels {
    double e00 = 0, e01 = 0, e10 = 0, e11 = 0;  // columns: da and db in texels
    double minor = 0, major = 0;                // its semi-axes (singular values of E)
    double perspective = 0, tan_beta = 0;       // Splat's, the perspective held to its bound
    double window_x = 0, window_y = 0;          // Splat's: a piece of the disc
    double tilt_x = 0, tilt_y = 0;              // Splat's: a mirror's cosine
    bool piece() const { return window_x != 0 || window_y != 0; }
};

// A piece's window (Splat::window_x) at u = (x, y) in the disc's coordinates, max(0, u . w)^2 /
// |u|^2. At the centre, where every direction meets, each of the four pieces takes a quarter.
inline double piece_window(double wx, double wy, double x, double y) {
    double t = wx * x + wy * y, r2 = x * x + y * y;
    double w = t * t / (r2 > 0 ? r2 : 1.0);
    return r2 > 0 ? (t > 0 ? w : 0.0) : 0.25;
}

void piece_row_scalar(double wx, double wy, double x, double y, double sx, double sy, int n,
                      double* w) {
    for (int q = 0; q < n; ++q) w[q] *= piece_window(wx, wy, x + q * sx, y + q * sy);
}

#if defined(__x86_64__)
// piece_row_scalar four texels at a time, each lane doing the scalar arithmetic in the same
// order with nothing fused, so both give the same bits. The compiler left the scalar loop
// unvectorised, and its division per texel was a fifth of grid_disc's own time on
// plate5-crystal, whose caustics go in pieces.
[[gnu::target("avx2")]] void piece_row_avx2(double wx, double wy, double x, double y, double sx,
                                            double sy, int n, double* w) {
    const __m256d vwx = _mm256_set1_pd(wx), vwy = _mm256_set1_pd(wy);
    const __m256d vx = _mm256_set1_pd(x), vy = _mm256_set1_pd(y);
    const __m256d vsx = _mm256_set1_pd(sx), vsy = _mm256_set1_pd(sy);
    const __m256d zero = _mm256_setzero_pd(), one = _mm256_set1_pd(1.0);
    const __m256d quarter = _mm256_set1_pd(0.25);
    __m256d k = _mm256_setr_pd(0.0, 1.0, 2.0, 3.0);
    int q = 0;
    for (; q + 4 <= n; q += 4, k = _mm256_add_pd(k, _mm256_set1_pd(4.0))) {
        __m256d ux = _mm256_add_pd(vx, _mm256_mul_pd(k, vsx));
        __m256d uy = _mm256_add_pd(vy, _mm256_mul_pd(k, vsy));
        __m256d t = _mm256_add_pd(_mm256_mul_pd(vwx, ux), _mm256_mul_pd(vwy, uy));
        __m256d r2 = _mm256_add_pd(_mm256_mul_pd(ux, ux), _mm256_mul_pd(uy, uy));
        __m256d off = _mm256_cmp_pd(r2, zero, _CMP_GT_OQ);
        __m256d win = _mm256_div_pd(_mm256_mul_pd(t, t), _mm256_blendv_pd(one, r2, off));
        win = _mm256_and_pd(win, _mm256_cmp_pd(t, zero, _CMP_GT_OQ));
        win = _mm256_blendv_pd(quarter, win, off);
        _mm256_storeu_pd(w + q, _mm256_mul_pd(_mm256_loadu_pd(w + q), win));
    }
    // The rest from texel q on, where k is q exactly.
    for (; q < n; ++q) w[q] *= piece_window(wx, wy, x + q * sx, y + q * sy);
}
#endif

// Multiplies a row's weights w[q], q = 0 .. n - 1, by the window at (x + q sx, y + q sy).
void piece_row(double wx, double wy, double x, double y, double sx, double sy, int n, double* w) {
#if defined(__x86_64__)
    if (use_avx2()) return piece_row_avx2(wx, wy, x, y, sx, sy, n, w);
#endif
    piece_row_scalar(wx, wy, x, y, sx, sy, n, w);
}

// Narrows a row's texels k in [k0, k1] to those with n . (y + k s) > 0, a texel wider each way;
// false if none is left.
inline bool cut_row(double nx, double ny, double yx, double yy, double sx, double sy, double last,
                    int& k0, int& k1) {
    double t0 = nx * yx + ny * yy, st = nx * sx + ny * sy;
    if (st > 0)
        k0 = std::max(k0, int(std::clamp(std::floor(-t0 / st) - 1, 0.0, last + 1)));
    else if (st < 0)
        k1 = std::min(k1, int(std::clamp(std::ceil(-t0 / st) + 1, -1.0, last)));
    else if (!(t0 > 0))
        return false;
    return k0 <= k1;
}

DiscTexels disc_texels(const TangentFrame& f, Vec3 da, Vec3 db) {
    DiscTexels d;
    d.e00 = dot(da, f.e1) * f.texels_per_unit1;
    d.e10 = dot(da, f.e2) * f.texels_per_unit2;
    d.e01 = dot(db, f.e1) * f.texels_per_unit1;
    d.e11 = dot(db, f.e2) * f.texels_per_unit2;
    // Singular values from E E^T's eigenvalues.
    double xx = d.e00 * d.e00 + d.e01 * d.e01, xy = d.e00 * d.e10 + d.e01 * d.e11,
           yy = d.e10 * d.e10 + d.e11 * d.e11;
    double m = 0.5 * (xx + yy), r = std::sqrt(0.25 * (xx - yy) * (xx - yy) + xy * xy);
    d.major = std::sqrt(m + r);
    d.minor = std::sqrt(std::max(0.0, m - r));
    return d;
}

// The Gaussian's largest spread in the disc's own coordinates (where it is the unit disc):
// sqrt of the larger eigenvalue of E^-1 S E^-T. Above 1 the Gaussian reaches past the disc in
// some direction, where the disc no longer shapes the kernel; and there grid_disc's profile,
// which takes the Gaussian's spread along each radius alone, would spread an elongated
// Gaussian over two wide lobes instead of its thin ellipse (a splat of a sigma 0.8 x 89 texel
// pencil with a 7 x 23 texel disc covered 640,000 texels). Such discs are folded into the
// Gaussian. (Folding from 1 / kDiscFold instead raised the exactness test's error at
// h = 1.0, R/d = 0.02 from 0.94% to 1.03%.)
double disc_spread(const DiscTexels& d, const KernelShape& k) {
    double det = d.e00 * d.e11 - d.e01 * d.e10;
    if (!(std::abs(det) > 0)) return INFINITY;
    double i00 = d.e11 / det, i01 = -d.e01 / det, i10 = -d.e10 / det, i11 = d.e00 / det;
    double t00 = i00 * k.sxx + i01 * k.sxy, t01 = i00 * k.sxy + i01 * k.syy;
    double t10 = i10 * k.sxx + i11 * k.sxy, t11 = i10 * k.sxy + i11 * k.syy;
    double pxx = t00 * i00 + t01 * i01, pxy = t00 * i10 + t01 * i11, pyy = t10 * i10 + t11 * i11;
    double pm = 0.5 * (pxx + pyy);
    return std::sqrt(pm + std::sqrt(0.25 * (pxx - pyy) * (pxx - pyy) + pxy * pxy));
}

// Planar charts and bands: the disc kernel's weights, and its mirror images across borders.
void grid_disc(const SurfaceMap& m, MapCoord c, const KernelShape& k, const DiscTexels& d,
               const Clip& clip, Scratch& s) {
    double det = d.e00 * d.e11 - d.e01 * d.e10;
    if (!(std::abs(det) > 0)) return;
    // A piece is laid about the disc's centre, kPieceCentroid E w behind its own point.
    const bool piece = d.piece();
    const double wx = d.window_x, wy = d.window_y;
    if (piece) {
        c.x -= kPieceCentroid * (d.e00 * wx + d.e01 * wy);
        c.y -= kPieceCentroid * (d.e10 * wx + d.e11 * wy);
    }
    // E^-1, and S' = E^-1 S E^-T.
    double i00 = d.e11 / det, i01 = -d.e01 / det, i10 = -d.e10 / det, i11 = d.e00 / det;
    double t00 = i00 * k.sxx + i01 * k.sxy, t01 = i00 * k.sxy + i01 * k.syy;
    double t10 = i10 * k.sxx + i11 * k.sxy, t11 = i10 * k.sxy + i11 * k.syy;
    double pxx = t00 * i00 + t01 * i01, pxy = t00 * i10 + t01 * i11, pyy = t10 * i10 + t11 * i11;
    double pm = 0.5 * (pxx + pyy);
    double smax = std::sqrt(pm + std::sqrt(0.25 * (pxx - pyy) * (pxx - pyy) + pxy * pxy));
    // The support, in normalised radius: the first-order disc's, and as far as the section's
    // far end with the perspective (Splat::perspective).
    const double persp = d.perspective, tan2 = d.tan_beta * d.tan_beta;
    const double stretch = perspective_reach(persp);
    double reach = (1 + kDiscCut * smax) * stretch;
    const double reach2 = reach * reach;
    const double tx = d.tilt_x, ty = d.tilt_y;
    const bool flat = persp == 0 && tan2 == 0 && tx == 0 && ty == 0;
    const DiscProfile disc = DiscProfile::make(pxx, pxy, pyy, smax, reach2, flat);
    thread_local std::vector<double> row_weights;
    // With the perspective, the point sees the luminaire through the apex at the angular
    // offset y / s, s = 1 + g yy: the disc's profile is taken there (the pencil's Gaussian
    // scaled with it), times the sheet's falloff s^-3 cos^4(psi) (Splat::perspective), and
    // behind a mirror its cosine (Splat::tilt_x).
    auto perspective_weight = [&](double yx, double yy) {
        double r2 = yx * yx + yy * yy;
        if (r2 >= reach2) return 0.0;
        // On the section's rim s lies within [1 / (1 + |g|), 1 / (1 - |g|)].
        double s = 1 + persp * yy;
        if (s < 0.25) return 0.0;
        double shrink = 1 / s, k2 = shrink * shrink;
        double c2 = 1 / (1 + tan2 * r2 * k2);  // cos^2(psi)
        double q = pxx * yx * yx + 2 * pxy * yx * yy + pyy * yy * yy;
        double tilt = std::max(0.0, 1 + (tx * yx + ty * yy) * shrink);
        return disc.profile(r2 * k2, q * k2 * k2, pm * k2) * (shrink * k2 * c2 * c2 * tilt);
    };
    GridRect rect = m.chart_rect(c.chart);
    bool wrap = m.kind == MapKind::Band;
    const float* area = planar_area(m, c.chart);
    size_t stride = size_t(m.width);
    // The support's half-extents in texels: the ellipse E (reach disc).
    double hx = reach * std::sqrt(d.e00 * d.e00 + d.e01 * d.e01);
    double hy = reach * std::sqrt(d.e10 * d.e10 + d.e11 * d.e11);
    // One pass over the texels whose centre q has M(q) within the support (M the identity for
    // the kernel itself, a mirror for its images).
    auto pass = [&](const Mirror& mir) {
        // Bounding box of M(support box): M is affine, so the images of its corners bound it.
        double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
        for (int q = 0; q < 4; ++q) {
            Vec2 p = mir.apply({c.x + (q & 1 ? hx : -hx), c.y + (q & 2 ? hy : -hy)});
            x0 = std::min(x0, p.x);
            x1 = std::max(x1, p.x);
            y0 = std::min(y0, p.y);
            y1 = std::max(y1, p.y);
        }
        int j0 = std::max(0, int(std::ceil(y0 - 0.5))),
            j1 = std::min(rect.h - 1, int(std::floor(y1 - 0.5)));
        int i0 = int(std::ceil(x0 - 0.5)), i1 = int(std::floor(x1 - 0.5));
        if (!wrap) {
            i0 = std::max(i0, 0);
            i1 = std::min(i1, rect.w - 1);
        } else if (i1 - i0 + 1 > rect.w) {
            i0 = int(std::floor(c.x - 0.5 * rect.w));
            i1 = i0 + rect.w - 1;
        }
        for (int j = j0; j <= j1; ++j) {
            size_t row = size_t(rect.y0 + j) * stride;
            int a0 = i0, a1 = i1;
            if (clip.count && !clip.row(j + 0.5, a0, a1)) continue;
            // Along the row, M(q) - c moves by a constant step, and so does its image under
            // E^-1 (y = E^-1 (M(q) - c)).
            Vec2 q0 = mir.apply({a0 + 0.5, j + 0.5});
            double dx = q0.x - c.x, dy = q0.y - c.y;
            double yx = i00 * dx + i01 * dy, yy = i10 * dx + i11 * dy;
            const double sx = i00 * mir.l00 + i01 * mir.l10, sy = i10 * mir.l00 + i11 * mir.l10;
            if (flat) {
                // The row's texels k = 0, 1, ... from a0 within the support, |y + k s|^2 <
                // reach2, a texel wider each way than the roots say; the weight tests each.
                double ss = sx * sx + sy * sy, b = yx * sx + yy * sy;
                double d = b * b - ss * (yx * yx + yy * yy - reach2);
                if (!(d >= 0) || !(ss > 0)) continue;
                double root = std::sqrt(d), last = double(a1 - a0);
                int k0 = int(std::clamp(std::ceil((-b - root) / ss) - 1, 0.0, last + 1));
                int k1 = int(std::clamp(std::floor((-b + root) / ss) + 1, -1.0, last));
                // A piece's window is zero outside its half-plane.
                if (piece && !cut_row(wx, wy, yx, yy, sx, sy, last, k0, k1)) continue;
                if (k1 < k0) continue;
                row_weights.resize(size_t(k1 - k0 + 1));
                flat_row(disc, yx, yy, sx, sy, k0, k1 - k0 + 1, row_weights.data());
                if (piece)
                    piece_row(wx, wy, yx + k0 * sx, yy + k0 * sy, sx, sy, k1 - k0 + 1,
                              row_weights.data());
                if (!wrap) {
                    size_t first = row + size_t(rect.x0 + a0 + k0);
                    s.push_run(first, row_weights.data(), area ? area + first : nullptr,
                               k1 - k0 + 1);
                    continue;
                }
                for (int k = k0; k <= k1; ++k) {  // round the band
                    double w = row_weights[size_t(k - k0)];
                    if (!(w > 0)) continue;
                    int i = a0 + k;
                    int col = ((i % rect.w) + rect.w) % rect.w;
                    size_t idx = row + size_t(rect.x0 + col);
                    double a = area ? double(area[idx]) : 1.0;
                    if (a > 0) s.push(idx, w * a);
                }
                continue;
            }
            for (int i = a0; i <= a1; ++i, yx += sx, yy += sy) {
                double w = perspective_weight(yx, yy);
                if (piece) w *= piece_window(wx, wy, yx, yy);
                if (!(w > 0)) continue;
                int col = wrap ? ((i % rect.w) + rect.w) % rect.w : i;
                size_t idx = row + size_t(rect.x0 + col);
                double a = area ? double(area[idx]) : 1.0;
                if (a > 0) s.push(idx, w * a);
            }
        }
    };
    pass(Mirror{});
    // Borders: the covariance whose 3-sigma reach is the support's, so find_mirrors sees the
    // kernel's true extent.
    double f2 = reach * reach / 9;
    GridKernel g{c.x, c.y, f2 * (d.e00 * d.e00 + d.e01 * d.e01),
                 f2 * (d.e00 * d.e10 + d.e01 * d.e11), f2 * (d.e10 * d.e10 + d.e11 * d.e11)};
    Mirrors mirrors = find_mirrors(m, c.chart, g);
    for (int q = 0; q < mirrors.count; ++q) pass(mirrors.m[size_t(q)]);
    for (int q = 0; q < clip.count; ++q) pass(clip.mirror[size_t(q)]);
}

}  // namespace

namespace {

// The covariance sum of footprint vectors (1 sigma each) on the tangent axes, world units.
struct Cov2 {
    double xx = 0, xy = 0, yy = 0;
    void add(const TangentFrame& f, Vec3 v) {
        double x = dot(v, f.e1), y = dot(v, f.e2);
        xx += x * x;
        xy += x * y;
        yy += y * y;
    }
};

KernelShape kernel_shape_of(const TangentFrame& f, const Cov2& c, SplatKernel kernel,
                            double floor = kMinVariance);

}  // namespace

KernelShape kernel_shape(const TangentFrame& f, Vec3 a, Vec3 b, SplatKernel kernel) {
    Cov2 c;
    c.add(f, a);
    c.add(f, b);
    return kernel_shape_of(f, c, kernel);
}

namespace {

KernelShape kernel_shape_of(const TangentFrame& f, const Cov2& c, SplatKernel kernel,
                            double floor) {
    double j1 = f.texels_per_unit1, j2 = f.texels_per_unit2;
    KernelShape k;
    k.floor = floor;
    if (kernel == SplatKernel::Circular) {
        double sxx = c.xx, sxy = c.xy, syy = c.yy;
        double m = 0.5 * (sxx + syy), d = 0.5 * (sxx - syy);
        double s2 = m + std::sqrt(d * d + sxy * sxy);  // the ellipse's larger axis, squared
        k.sxx = s2 * j1 * j1;
        k.syy = s2 * j2 * j2;
        k.bilinear = std::max(k.sxx, k.syy) < kMinVariance;
        k.sxx = std::max(k.sxx, floor);
        k.syy = std::max(k.syy, floor);
        return k;
    }
    k.sxx = c.xx * j1 * j1;
    k.sxy = c.xy * j1 * j2;
    k.syy = c.yy * j2 * j2;
    double m = 0.5 * (k.sxx + k.syy), d = 0.5 * (k.sxx - k.syy);
    double rad = std::sqrt(d * d + k.sxy * k.sxy);
    double big = m + rad, small = m - rad;
    k.bilinear = big < kMinVariance;
    if (!k.bilinear && small < floor) {
        // Raise the minor axis to the floor: add (floor - small) v v^T, v its unit eigenvector.
        double vx, vy;
        if (rad == 0) {
            vx = 1;
            vy = 0;
        } else if (std::abs(k.sxx - small) > std::abs(k.syy - small)) {
            vx = -k.sxy;
            vy = k.sxx - small;
        } else {
            vx = k.syy - small;
            vy = -k.sxy;
        }
        double len = std::sqrt(vx * vx + vy * vy);
        vx /= len;
        vy /= len;
        double add = floor - small;
        k.sxx += add * vx * vx;
        k.sxy += add * vx * vy;
        k.syy += add * vy * vy;
    }
    return k;
}

// The bilinear lookup spreads every texel's irradiance with a tent, whose variance is 1/6
// texel^2 per axis: a field deposited with covariance Sigma reads back with Sigma + I / 6. So
// kernels are deposited with Sigma - I / 6 (as far as the minor-axis floor allows) and read
// back with the covariance they were given; it matters on coarse levels, where kernels span
// 1 to 4 texels (a sigma = 1.5 texel kernel would read ~10% low at its peak).
KernelShape deblurred(KernelShape k) {
    if (k.bilinear) return k;
    double take = std::min(1.0 / 6.0, minor_sigma(k) * minor_sigma(k) - k.floor);
    if (take > 0) {
        k.sxx -= take;
        k.syy -= take;
    }
    return k;
}

// How a splat's kernel is laid on one level: its Gaussian, and the confusion disc if it keeps
// its own shape. The disc is folded into the Gaussian as the Gaussian of its variance where
// the two would differ by little (a disc well under the Gaussian's width), with the paper's
// circular kernels, and on discs and spheres, whose kernels are Gaussians only.
struct LevelKernel {
    KernelShape gauss;
    DiscTexels disc;
    bool has_disc = false;
};

LevelKernel level_kernel(const SurfaceMap& m, const TangentFrame& f, const Splat& sp,
                         SplatKernel kernel) {
    LevelKernel lk;
    Cov2 c;
    c.add(f, sp.a);
    c.add(f, sp.b);
    if (length_squared(sp.da) + length_squared(sp.db) > 0) {
        lk.disc = disc_texels(f, sp.da, sp.db);
        lk.disc.perspective = std::clamp(sp.perspective, -kMaxPerspective, kMaxPerspective);
        lk.disc.tan_beta = sp.tan_beta;
        lk.disc.window_x = sp.window_x;
        lk.disc.window_y = sp.window_y;
        lk.disc.tilt_x = sp.tilt_x;
        lk.disc.tilt_y = sp.tilt_y;
        double j1 = f.texels_per_unit1, j2 = f.texels_per_unit2;
        KernelShape raw{c.xx * j1 * j1, c.xy * j1 * j2, c.yy * j2 * j2, false};
        bool grid = m.kind == MapKind::Planar || m.kind == MapKind::Band;
        if (kernel == SplatKernel::Circular || !grid ||
            lk.disc.major < kDiscFold * minor_sigma(raw) || disc_spread(lk.disc, raw) > 1) {
            if (lk.disc.piece()) {
                // The piece's own variance, about its centroid p.
                Vec3 along = sp.da * sp.window_x + sp.db * sp.window_y;
                Vec3 across = sp.db * sp.window_x - sp.da * sp.window_y;
                c.add(f, along * std::sqrt(kPieceVarianceAlong));
                c.add(f, across * std::sqrt(kPieceVarianceAcross));
            } else {
                c.add(f, sp.da * 0.5);  // a uniform disc of radius rho has sigma rho / 2
                c.add(f, sp.db * 0.5);
            }
        } else {
            lk.has_disc = true;
        }
    }
    // A disc kernel is smooth at its own scale whatever its Gaussian's floor.
    const double floor =
        sp.lattice_floor && !lk.has_disc ? kShadowMinorSigma * kShadowMinorSigma : kMinVariance;
    lk.gauss = kernel_shape_of(f, c, kernel, floor);
    if (lk.has_disc && lk.gauss.bilinear) {
        if (lk.disc.major < 0.5) {
            lk.has_disc = false;  // everything under half a texel: the bilinear taps
        } else {
            lk.gauss.sxx = std::max(lk.gauss.sxx, floor);
            lk.gauss.syy = std::max(lk.gauss.syy, floor);
            lk.gauss.bilinear = false;
        }
    }
    return lk;
}

// How far from its centre a kernel laid on one level can put weight, in that level's texels:
// 3 sigma of its Gaussian g (lk's, or that deblurred), the disc's larger semi-axis as far as
// its perspective stretches it (and, for a piece, as far again as its centre lies behind p),
// and a texel.
double kernel_support(const KernelShape& g, const LevelKernel& lk) {
    if (!lk.has_disc) return 3 * major_sigma(g) + 1;
    double disc = lk.disc.major * perspective_reach(lk.disc.perspective);
    if (lk.disc.piece()) disc += kPieceCentroid * lk.disc.major;  // its centre is behind p
    return 3 * major_sigma(g) + disc + 1;
}

// The weights of a splat on one level, at the point's coordinates c and tangent frame f there,
// added to s. With `fallback`, a kernel that found no texel takes the bilinear taps at c.
void gather(const SurfaceMap& m, const Splat& sp, MapCoord c, const TangentFrame& f,
            const LevelKernel& lk, SplatKernel kernel, Scratch& s, bool fallback = true) {
    size_t before = s.weight.size();
    KernelShape k = deblurred(lk.gauss);
    Clip clip = wall_clip(m, c, f, sp, kernel_support(k, lk));
    if (lk.has_disc) {
        grid_disc(m, c, k, lk.disc, clip, s);
    } else if (!k.bilinear) {
        switch (m.kind) {
            case MapKind::Planar:
            case MapKind::Band:
                grid_gaussian(m, c, k, kernel, clip, s);
                break;
            case MapKind::Disc:
                disc_gaussian(m, sp.p, k, f, s);
                break;
            case MapKind::Cube:
                cube_gaussian(m, k, f, s);
                break;
        }
    }
    if (fallback && s.weight.size() == before) {
        // Sub-texel kernels, and any kernel that found no texel on the surface (its point a
        // rounding error off it): the lookup's own bilinear weights.
        Taps t = bilinear_taps(m, c);
        for (int q = 0; q < t.count; ++q) s.push(t.index[size_t(q)], t.weight[size_t(q)]);
    }
}

// A mesh chart's seams (ChartBorder::across): the part of a kernel past a seam lands on the
// chart beyond it. That chart's projection is defined for any point, so the splat is laid on
// it as on its own chart, at the point's coordinates there and with its footprint projected
// along that chart's axis, and only that chart's texels (its side of the seam) take weight.
// The weights join the splat's own (as world areas) before they are normalised, so the
// deposit stays exact.
// Charts are reached from chart to chart across the seams the kernel's support reaches
// (measured in each chart's own coordinates), so a kernel runs through a small chart into
// the ones beyond it; up to kMaxSeamCharts charts in all.
constexpr int kMaxSeamCharts = 12;
void gather_across_seams(const SurfaceMap& m, const Splat& sp, MapCoord c, const LevelKernel& lk,
                         SplatKernel kernel, Scratch& s) {
    std::array<int, kMaxSeamCharts> seen{};
    std::array<MapCoord, kMaxSeamCharts> at{};
    std::array<double, kMaxSeamCharts> reach{};
    seen[0] = c.chart;
    at[0] = c;
    reach[0] = kernel_support(lk.gauss, lk);
    int count = 1;
    for (int k = 0; k < count; ++k) {
        const PlanarChart& chart = m.charts[size_t(seen[size_t(k)])];
        MapCoord ck = at[size_t(k)];
        for (const ChartBorder& b : chart.borders) {
            if (b.across < 0 || count == kMaxSeamCharts) continue;
            // Distance from the kernel's centre to the border segment, in texels.
            Vec2 e = b.b - b.a, d{ck.x - b.a.x, ck.y - b.a.y};
            double len2 = e.x * e.x + e.y * e.y;
            double t = len2 > 0 ? std::clamp((d.x * e.x + d.y * e.y) / len2, 0.0, 1.0) : 0.0;
            Vec2 q{d.x - e.x * t, d.y - e.y * t};
            double r = reach[size_t(k)];
            if (q.x * q.x + q.y * q.y > r * r) continue;
            if (std::find(seen.begin(), seen.begin() + count, b.across) != seen.begin() + count)
                continue;
            const PlanarChart& other = m.charts[size_t(b.across)];
            Vec3 o = sp.p - other.origin;
            MapCoord cb{b.across, dot(o, other.s) / other.hu, dot(o, other.t) / other.hv};
            TangentFrame fb = tangent_frame(m, sp.p, cb);
            LevelKernel lkb = level_kernel(m, fb, sp, kernel);
            seen[size_t(count)] = b.across;
            at[size_t(count)] = cb;
            reach[size_t(count)] = kernel_support(lkb.gauss, lkb);
            ++count;
            if (lkb.gauss.bilinear) continue;
            // Weights are texel areas (times the Gaussian) in units of each chart's own texel
            // area, and charts' texels differ (their grids are stretched to whole texels).
            size_t first = s.weight.size();
            gather(m, sp, cb, fb, lkb, kernel, s, false);
            double ratio = other.texel_area() / m.charts[size_t(c.chart)].texel_area();
            for (size_t q = first; q < s.weight.size(); ++q) s.weight[q] *= ratio;
        }
    }
}

// The splat's weights on `level` of the pyramid, from its coordinates on level 0.
void gather_on_level(std::span<const SurfaceMap* const> levels, int level, const Splat& sp,
                     MapCoord c0, SplatKernel kernel, Scratch& s) {
    const SurfaceMap& m = *levels[size_t(level)];
    MapCoord c = level == 0 ? c0 : to_level(*levels[0], m, c0);
    TangentFrame f = tangent_frame(m, sp.p, c);
    LevelKernel lk = level_kernel(m, f, sp, kernel);
    s.clear();
    gather(m, sp, c, f, lk, kernel, s);
    if (m.mesh && !lk.gauss.bilinear) gather_across_seams(m, sp, c, lk, kernel, s);
}

}  // namespace

double major_sigma(const KernelShape& k) {
    double m = 0.5 * (k.sxx + k.syy), d = 0.5 * (k.sxx - k.syy);
    return std::sqrt(std::max(m + std::sqrt(d * d + k.sxy * k.sxy), 0.0));
}

double minor_sigma(const KernelShape& k) {
    double m = 0.5 * (k.sxx + k.syy), d = 0.5 * (k.sxx - k.syy);
    return std::sqrt(std::max(m - std::sqrt(d * d + k.sxy * k.sxy), 0.0));
}

int splat_into(const SurfaceMap& m, TexelPower* texels, double scale, const Splat& sp,
               SplatKernel kernel) {
    const SurfaceMap* levels[1] = {&m};
    TexelPower* const level_texels[1] = {texels};
    return splat_into(levels, level_texels, scale, sp, kernel);
}

namespace {

// Where a splat goes in a pyramid: its level-0 coordinates, the level, and the share of its
// power that goes one level coarser.
struct Placement {
    MapCoord c;
    int level = 0;
    double coarser = 0;
    // The kernel on level 0, where the choice of level needed it (predict_reach reuses it).
    std::optional<LevelKernel> fine_kernel;
};

Placement place(std::span<const SurfaceMap* const> levels, const Splat& sp, SplatKernel kernel,
                int level) {
    const SurfaceMap& fine = *levels[0];
    Placement out;
    out.c = to_map(fine, sp.p, sp.prim);
    if (out.c.chart < 0) return out;
    int last = int(levels.size()) - 1;
    if (level < 0) {
        // lambda = log2(sigma / (kLevelSigma / 2)) in level-0 texels: level floor(lambda),
        // blended into the next by its fraction. The grids halve from level to level up to
        // rounding their sides up, so sigma is rescaled by the actual resolutions.
        level = 0;
        TangentFrame f = tangent_frame(fine, sp.p, out.c);
        const LevelKernel& lk = out.fine_kernel.emplace(level_kernel(fine, f, sp, kernel));
        const KernelShape& k = lk.gauss;
        if (!k.bilinear) {
            const double level_sigma = sp.smooth ? kLevelSigma / kSmoothLevelScale : kLevelSigma;
            const double budget =
                sp.smooth ? kTexelBudget / (kSmoothLevelScale * kSmoothLevelScale) : kTexelBudget;
            double sigma = minor_sigma(k), r0 = fine.resolution;
            if (lk.has_disc)
                sigma = std::max(sigma, lk.disc.minor * (0.5 * level_sigma / kDiscLevelTexels));
            // The cost bound: the support's area in level-0 texels, and the coarsening (as a
            // scale s, level-0 texels per texel) that brings it to the budget, limited by the
            // minor axis's floor.
            double g_minor = minor_sigma(k), g_major = major_sigma(k);
            double area = lk.has_disc ? kPi * (lk.disc.major + kDiscCut * g_major) *
                                            (lk.disc.minor + kDiscCut * g_minor)
                                      : kPi * kTruncation2 * g_major * g_minor;
            double by_area = std::sqrt(area / budget);
            double floor = lk.has_disc ? lk.disc.minor / kDiscMinTexels : g_minor / kMinMinorTexels;
            sigma = std::max(sigma, 0.5 * level_sigma * std::min(by_area, floor));
            // Cube texels shrink towards the face corners (to 0.44 of the centre's side);
            // choosing by the local size would blend a field of equal kernels differently
            // across a face, so the nominal size 2 r / R decides.
            if (fine.kind == MapKind::Cube) sigma *= r0 / (2 * fine.radius * f.texels_per_unit1);
            while (level < last &&
                   sigma * levels[size_t(level + 1)]->resolution / r0 >= 0.5 * level_sigma)
                ++level;
            if (level < last) {
                double s = sigma * levels[size_t(level)]->resolution / r0;
                out.coarser = std::clamp(std::log2(s / (0.5 * level_sigma)), 0.0, 1.0);
            }
        }
    }
    out.level = std::min(level, last);
    return out;
}

// Maps whose splats have read boxes: planar, one chart (no seams to carry kernels elsewhere).
bool boxed(const SurfaceMap& m) { return m.kind == MapKind::Planar && !m.mesh; }

// The read margin of ReadBox: two texels of a level, in level-0 texels along x and y.
Vec2 read_margin(const SurfaceMap& fine, const SurfaceMap& m, int chart) {
    const PlanarChart &c0 = fine.charts[size_t(chart)], &c = m.charts[size_t(chart)];
    return {2 * c.hu / c0.hu, 2 * c.hv / c0.hv};
}

// Adds to `box` the texels of s (on level m of a pyramid whose level 0 is `fine`), with the
// read margin.
void add_read_box(const SurfaceMap& fine, const SurfaceMap& m, int chart, const Scratch& s,
                  ReadBox& box) {
    if (s.index.empty()) return;
    GridRect r = m.chart_rect(chart);
    size_t stride = size_t(m.width);
    size_t lo_y = SIZE_MAX, hi_y = 0, lo_x = SIZE_MAX, hi_x = 0;
    for (size_t idx : s.index) {
        size_t y = idx / stride, x = idx - y * stride;
        lo_x = std::min(lo_x, x);
        hi_x = std::max(hi_x, x);
        lo_y = std::min(lo_y, y);
        hi_y = std::max(hi_y, y);
    }
    // Texel centres, in this level's chart coordinates, then on level 0 (to_level is affine
    // and increasing along each axis).
    MapCoord a = to_level(m, fine, {chart, double(lo_x) - r.x0 + 0.5, double(lo_y) - r.y0 + 0.5});
    MapCoord b = to_level(m, fine, {chart, double(hi_x) - r.x0 + 0.5, double(hi_y) - r.y0 + 0.5});
    Vec2 margin = read_margin(fine, m, chart);
    box.chart = chart;
    box.x0 = std::min(box.x0, a.x - margin.x);
    box.y0 = std::min(box.y0, a.y - margin.y);
    box.x1 = std::max(box.x1, b.x + margin.x);
    box.y1 = std::max(box.y1, b.y + margin.y);
}

}  // namespace

int splat_into(std::span<const SurfaceMap* const> levels, std::span<TexelPower* const> texels,
               double scale, const Splat& sp, SplatKernel kernel, int level, unsigned* used,
               const PageMarks* marks, ReadBox* read) {
    assert(!levels.empty() && levels.size() == texels.size());
    Placement at = place(levels, sp, kernel, level);
    const MapCoord c = at.c;
    if (c.chart < 0) return 0;
    level = at.level;
    const double coarser = at.coarser;
    int64_t total[3];
    for (int q = 0; q < 3; ++q) {
        double t = sp.power[q] * scale;
        assert(std::abs(t) < 0x1p62);
        total[q] = round_to_int(t);
    }
    const SurfaceMap& fine = *levels[0];
    const bool box = read && boxed(fine);
    Scratch& a = scratch(0);
    gather_on_level(levels, level, sp, c, kernel, a);
    if (coarser > 0) {
        Scratch& b = scratch(1);
        gather_on_level(levels, level + 1, sp, c, kernel, b);
        bool on_a = weight_sum(a) > 0, on_b = weight_sum(b) > 0;
        if (on_a && on_b) {
            // Split in quanta, so the two parts add up to the total exactly.
            int64_t part_b[3], part_a[3];
            for (int q = 0; q < 3; ++q) {
                part_b[q] = round_to_int(double(total[q]) * coarser);
                part_a[q] = total[q] - part_b[q];
            }
            if (used) *used = 3u << level;
            if (box) {
                add_read_box(fine, *levels[size_t(level)], c.chart, a, *read);
                add_read_box(fine, *levels[size_t(level + 1)], c.chart, b, *read);
            }
            return commit(texels[size_t(level)], a, part_a, marks) +
                   commit(texels[size_t(level + 1)], b, part_b, marks);
        }
        if (on_b) {
            if (used) *used = 2u << level;
            if (box) add_read_box(fine, *levels[size_t(level + 1)], c.chart, b, *read);
            return commit(texels[size_t(level + 1)], b, total, marks);
        }
    }
    if (used) *used = 1u << level;
    if (box && weight_sum(a) > 0) add_read_box(fine, *levels[size_t(level)], c.chart, a, *read);
    return commit(texels[size_t(level)], a, total, marks);
}

PredictedReach predict_reach(std::span<const SurfaceMap* const> levels, const Splat& sp,
                             SplatKernel kernel) {
    PredictedReach out;
    const SurfaceMap& fine = *levels[0];
    Placement at = place(levels, sp, kernel, -1);
    if (at.c.chart < 0) return out;
    out.used = (at.coarser > 0 ? 3u : 1u) << at.level;
    if (!boxed(fine)) return out;
    const PlanarChart& c0 = fine.charts[size_t(at.c.chart)];
    ReadBox box;
    box.chart = at.c.chart;
    for (int l = at.level; l <= at.level + (at.coarser > 0 ? 1 : 0); ++l) {
        const SurfaceMap& m = *levels[size_t(l)];
        LevelKernel lk;
        if (l == 0) {
            lk = *at.fine_kernel;  // place() chose the level from it
        } else {
            MapCoord c = to_level(fine, m, at.c);
            lk = level_kernel(m, tangent_frame(m, sp.p, c), sp, kernel);
        }
        if (lk.has_disc) return out;
        const PlanarChart& ch = m.charts[size_t(at.c.chart)];
        double h = std::max(ch.hu, ch.hv);
        // The support's radius in world units (3 sigma along the major axis; the bilinear taps
        // of a sub-texel kernel, or of one that found no texel, lie within a texel). Mirror
        // images across a border or wall foot the support reaches lie within 3 radii of the
        // centre, and the half turn about a right-angled corner within 1 + 2 sqrt(2) radii
        // (splat.cpp, find_mirrors): 4 radii bound them all.
        double radius = lk.gauss.bilinear ? h : 3 * major_sigma(deblurred(lk.gauss)) * h + h;
        double reach = 4 * radius;
        Vec2 margin = read_margin(fine, m, at.c.chart);
        box.x0 = std::min(box.x0, at.c.x - reach / c0.hu - margin.x);
        box.x1 = std::max(box.x1, at.c.x + reach / c0.hu + margin.x);
        box.y0 = std::min(box.y0, at.c.y - reach / c0.hv - margin.y);
        box.y1 = std::max(box.y1, at.c.y + reach / c0.hv + margin.y);
    }
    out.box = box;
    out.bounded = true;
    return out;
}

}  // namespace penumbra
