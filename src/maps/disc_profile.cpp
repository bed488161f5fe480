#include "maps/disc_profile.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <vector>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "maps/splat.h"

namespace penumbra {

// The confusion disc (ALGORITHM.md 3.6): a uniform ellipse convolved with the pencil's
// Gaussian. In the ellipse's own coordinates (where it is the unit disc) the Gaussian has
// covariance S' = E^-1 S E^-T; its spread along the radial direction u, s = sqrt(u^T S' u),
// sets the soft rim, and the weight at normalised radius r is disc_coverage(r / s, 1 / s),
// the coverage of an isotropic Gaussian of that spread. Exact for a disc on a receiver facing
// the line under a round Gaussian; elsewhere the Gaussian's anisotropy across the radial
// direction is dropped, which bends the rim's curvature correction only (splat_test measures
// the whole kernel against numerical convolution).
constexpr double kDiscStep = 0.125;  // table spacing in sigma units, both axes
constexpr double kDiscReach = 6;     // the table's rows reach r = a + 6 sigma

struct DiscTable {
    int rows = 0, cols = 0;
    std::vector<double> f;
};

// Phi(x) and phi(x) tabulated (edge_table).
struct EdgeTable {
    std::vector<double> cdf, pdf;
    // Node i's values and their steps to node i + 1, side by side: one tap reads one line.
    struct Node {
        double cdf, dcdf, pdf, dpdf;
    };
    std::vector<Node> nodes;
};

namespace {

const DiscTable& disc_table() {
    static const DiscTable table = [] {
        DiscTable t;
        t.rows = int(std::lround(kDiscTableRadius / kDiscStep)) + 2;
        t.cols = int(std::lround((kDiscTableRadius + kDiscReach) / kDiscStep)) + 2;
        t.f.resize(size_t(t.rows) * size_t(t.cols));
        for (int i = 0; i < t.rows; ++i)
            for (int j = 0; j < t.cols; ++j)
                t.f[size_t(i) * size_t(t.cols) + size_t(j)] =
                    disc_coverage_exact(j * kDiscStep, i * kDiscStep);
        return t;
    }();
    return table;
}

// Phi(x) and phi(x) on [-kEdgeReach, kEdgeReach] at spacing 1 / kEdgeSteps, for the wide
// discs' edge profile: interpolated linearly they are within 1e-5 of erfc and exp, which took
// 30% of a light pass with many sharp-rimmed caustic discs.
constexpr int kEdgeSteps = 64;
constexpr double kEdgeReach = 8;

const EdgeTable& edge_table() {
    static const EdgeTable table = [] {
        EdgeTable t;
        int n = int(2 * kEdgeReach * kEdgeSteps) + 1;
        for (int i = 0; i < n; ++i) {
            double x = -kEdgeReach + double(i) / kEdgeSteps;
            t.cdf.push_back(0.5 * std::erfc(-x / std::sqrt(2.0)));
            t.pdf.push_back(std::exp(-0.5 * x * x) / std::sqrt(2 * kPi));
        }
        for (size_t i = 0; i + 1 < t.cdf.size(); ++i)
            t.nodes.push_back(
                {t.cdf[i], t.cdf[i + 1] - t.cdf[i], t.pdf[i], t.pdf[i + 1] - t.pdf[i]});
        return t;
    }();
    return table;
}

// Linear interpolation on the edge table at x in (-kEdgeReach, kEdgeReach): the entry below
// and the weight of the one above.
struct EdgeTap {
    size_t i;
    double w;
    double of(const std::vector<double>& v) const { return v[i] + w * (v[i + 1] - v[i]); }
};
inline EdgeTap edge_tap(const EdgeTable& e, double x) {
    double f = (x + kEdgeReach) * kEdgeSteps;
    size_t i = std::min(size_t(f), e.pdf.size() - 2);
    return {i, f - double(i)};
}

// disc_coverage's lookups on its tables, fetched once per kernel rather than per texel.
inline double coverage(const DiscTable& t, const EdgeTable& e, double r, double a) {
    if (a >= kDiscTableRadius) {
        // Phi(x) - phi(x) / (2 a), x = a - r.
        double x = a - r;
        if (x <= -kEdgeReach) return 0;
        if (x >= kEdgeReach) return 1;
        EdgeTap tap = edge_tap(e, x);
        return tap.of(e.cdf) - tap.of(e.pdf) / (2 * a);
    }
    double fa = a / kDiscStep, fr = r / kDiscStep;
    int ia = std::min(int(fa), t.rows - 2), ir = int(fr);
    if (ir >= t.cols - 1) return 0;
    double wa = fa - ia, wr = fr - ir;
    const double* row0 = &t.f[size_t(ia) * size_t(t.cols)];
    const double* row1 = row0 + t.cols;
    return (1 - wa) * ((1 - wr) * row0[ir] + wr * row0[ir + 1]) +
           wa * ((1 - wr) * row1[ir] + wr * row1[ir + 1]);
}

// phi(x), the standard normal density, from the edge table (within 1e-5 of exp); 0 past its
// reach, where phi is under 1e-14.
inline double normal_pdf(const EdgeTable& e, double x) {
    return std::abs(x) < kEdgeReach ? edge_tap(e, x).of(e.pdf) : 0.0;
}

// coverage(t, e, 0, a) by one column of the table; beyond it the centre lies past the edge
// profile's reach, where coverage is 1.
static_assert(kDiscTableRadius >= kEdgeReach);
inline double centre_coverage(const DiscTable& t, double a) {
    if (a >= kDiscTableRadius) return 1.0;
    double fa = a / kDiscStep;
    int ia = std::min(int(fa), t.rows - 2);
    double wa = fa - ia;
    const double* row0 = &t.f[size_t(ia) * size_t(t.cols)];
    return (1 - wa) * row0[0] + wa * row0[t.cols];
}

// Whether splats may use AVX2 where the processor has it (set_vector_splats).
std::atomic<bool> vector_splats{true};

}  // namespace

bool use_avx2() {
#if defined(__x86_64__)
    static const bool avx2 = __builtin_cpu_supports("avx2");
    return avx2 && vector_splats.load(std::memory_order_relaxed);
#else
    return false;
#endif
}

double DiscProfile::weight(double r2, double q) const {
    return r2 >= reach2 ? 0.0 : profile(r2, q, pm);
}

double DiscProfile::profile(double r2, double q, double mean) const {
    double r = std::sqrt(r2), sg, inv;
    if (r2 > 1e-18) {
        double ip = 1 / std::sqrt(q * r2);
        sg = q * ip;  // sqrt(q / r2)
        inv = r2 * ip;
    } else {
        sg = std::sqrt(std::max(mean, 1e-18));
        inv = 1 / sg;
    }
    double x = (1 - r) * inv;
    if (x < -kDiscCut) return 0.0;  // r > 1 + kDiscCut sg
    // The rim's curvature term: the isotropic profile holds phi(x) sg / 2 of it, the true
    // one phi(x) st2 / (2 sg), st2 = 2 mean - sg^2 the spread along the rim (kernels near
    // the ends of a long ellipse, whose rim is sharply curved there, would be 5% off
    // without it): phi(x) (sg - mean / sg). It is first order in sg and fades out by
    // sg = 1/2, where the profile is no longer a rim.
    const double curvature = sg - mean * inv, fade = 1 - 2 * sg;
    double w;
    if (inv >= kDiscTableRadius) {
        // The edge profile Phi(x) - phi(x) / (2 a) with a = 1 / sg, whose centre value is 1
        // here, so that the common centre value scales it alone; fade > 0 here.
        if (x >= kEdgeReach) return centre;
        double f = (x + kEdgeReach) * kEdgeSteps;
        int i = int(f);
        const EdgeTable::Node& n = edge->nodes[size_t(i)];
        double t = f - i;
        double cdf = n.cdf + t * n.dcdf, pdf = n.pdf + t * n.dpdf;
        w = centre * (cdf - pdf * (0.5 * sg)) + fade * pdf * curvature;
    } else {
        w = coverage(*table, *edge, r * inv, inv) * (centre / centre_coverage(*table, inv));
        if (fade > 0) w += fade * normal_pdf(*edge, x) * curvature;
    }
    return std::max(w, 0.0);
}

DiscProfile DiscProfile::make(double pxx, double pxy, double pyy, double smax, double reach2,
                              bool flat) {
    DiscProfile d;
    d.pxx = pxx;
    d.pxy = pxy;
    d.pyy = pyy;
    d.pm = 0.5 * (pxx + pyy);
    d.sg0 = std::sqrt(std::max(d.pm, 1e-18));
    d.inv0 = 1 / d.sg0;
    d.table = &disc_table();
    d.edge = &edge_table();
    d.centre = centre_coverage(*d.table, d.inv0);
    d.reach2 = reach2;
    // The texels nearer the centre than every radius's rim profile reaches (x >= kEdgeReach
    // on the edge table, whose centre value is 1) take the centre value alone.
    const double margin = 1 + 1e-9;
    d.edge_only = flat && smax * kDiscTableRadius * margin <= 1;
    const double rp = 1 - kEdgeReach * smax * margin;
    if (d.edge_only && rp > 0) d.plateau2 = rp * rp;
    return d;
}

namespace {

// The weights of a row's texels k0, k0 + 1, ..., k0 + n - 1 (y = (yx, yy) + k (sx, sy)) of a
// flat disc kernel, into out.
void flat_row_scalar(const DiscProfile& d, double yx, double yy, double sx, double sy, int k0,
                     int n, double* out) {
    for (int m = 0; m < n; ++m) {
        double k = k0 + m;
        double ux = yx + k * sx, uy = yy + k * sy;
        double r2 = ux * ux + uy * uy;
        out[m] = r2 <= d.plateau2
                     ? d.centre
                     : d.weight(r2, d.pxx * ux * ux + 2 * d.pxy * ux * uy + d.pyy * uy * uy);
    }
}

#if defined(__x86_64__)
// The four lanes' pairs base[at[q]], base[at[q] + 1], as two vectors: the first elements and
// the second. Loaded one pair at a time: on some processors a hardware gather of four doubles
// costs seven times four loads (14 ns against 2 ns, measured on a machine where these rows,
// mostly their gathers, were a quarter of a one-thread light pass's profile).
[[gnu::target("avx2")]] inline void load_pairs(const double* base, const int* at, __m256d& first,
                                               __m256d& second) {
    __m256d a = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(base + at[0])),
                                     _mm_loadu_pd(base + at[2]), 1);
    __m256d b = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(base + at[1])),
                                     _mm_loadu_pd(base + at[3]), 1);
    first = _mm256_unpacklo_pd(a, b);
    second = _mm256_unpackhi_pd(a, b);
}

// The four doubles base[at[q]].
[[gnu::target("avx2")]] inline __m256d load4(const double* base, const int* at) {
    return _mm256_setr_pd(base[at[0]], base[at[1]], base[at[2]], base[at[3]]);
}

// flat_row_scalar four texels at a time: DiscProfile::weight without branches, each lane doing the
// scalar arithmetic in the same order with nothing fused, so both give the same bits. With
// kEdgeOnly, every radius of the kernel has 1 / sg >= kDiscTableRadius (the edge table alone).
template <bool kEdgeOnly>
[[gnu::target("avx2")]] void flat_row_avx2(const DiscProfile& d, double yx, double yy, double sx,
                                           double sy, int k0, int n, double* out) {
    static_assert(sizeof(EdgeTable::Node) == 4 * sizeof(double));
    const double* nodes = &d.edge->nodes.data()->cdf;
    const DiscTable& table = *d.table;
    const __m256d vyx = _mm256_set1_pd(yx), vyy = _mm256_set1_pd(yy);
    const __m256d vsx = _mm256_set1_pd(sx), vsy = _mm256_set1_pd(sy);
    const __m256d pxx = _mm256_set1_pd(d.pxx), pxy2 = _mm256_set1_pd(2 * d.pxy);
    const __m256d pyy = _mm256_set1_pd(d.pyy), pm = _mm256_set1_pd(d.pm);
    const __m256d one = _mm256_set1_pd(1.0), zero = _mm256_setzero_pd();
    const __m256d half = _mm256_set1_pd(0.5), two = _mm256_set1_pd(2.0);
    const __m256d tiny = _mm256_set1_pd(1e-18), sg0 = _mm256_set1_pd(d.sg0);
    const __m256d inv0 = _mm256_set1_pd(d.inv0), centre = _mm256_set1_pd(d.centre);
    const __m256d cut = _mm256_set1_pd(-kDiscCut), reach = _mm256_set1_pd(kEdgeReach);
    const __m256d steps = _mm256_set1_pd(kEdgeSteps);
    const __m256d reach2 = _mm256_set1_pd(d.reach2), plateau2 = _mm256_set1_pd(d.plateau2);
    __m256d k = _mm256_setr_pd(k0, k0 + 1.0, k0 + 2.0, k0 + 3.0);
    int m = 0;
    for (; m + 4 <= n; m += 4, k = _mm256_add_pd(k, _mm256_set1_pd(4.0))) {
        __m256d ux = _mm256_add_pd(vyx, _mm256_mul_pd(k, vsx));
        __m256d uy = _mm256_add_pd(vyy, _mm256_mul_pd(k, vsy));
        __m256d r2 = _mm256_add_pd(_mm256_mul_pd(ux, ux), _mm256_mul_pd(uy, uy));
        __m256d q = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(_mm256_mul_pd(pxx, ux), ux),
                                                _mm256_mul_pd(_mm256_mul_pd(pxy2, ux), uy)),
                                  _mm256_mul_pd(_mm256_mul_pd(pyy, uy), uy));
        __m256d off = _mm256_cmp_pd(r2, tiny, _CMP_GT_OQ);
        __m256d ip =
            _mm256_div_pd(one, _mm256_sqrt_pd(_mm256_blendv_pd(one, _mm256_mul_pd(q, r2), off)));
        __m256d sg = _mm256_blendv_pd(sg0, _mm256_mul_pd(q, ip), off);
        __m256d inv = _mm256_blendv_pd(inv0, _mm256_mul_pd(r2, ip), off);
        __m256d r = _mm256_sqrt_pd(r2);
        __m256d x = _mm256_mul_pd(_mm256_sub_pd(one, r), inv);
        __m256d curvature = _mm256_sub_pd(sg, _mm256_mul_pd(pm, inv));
        __m256d fade = _mm256_sub_pd(one, _mm256_mul_pd(two, sg));
        // The edge table's node at x (x itself where it lies in [-kDiscCut, kEdgeReach), where
        // DiscProfile::weight reads it; any node elsewhere), its four values transposed.
        __m256d rim =
            _mm256_and_pd(_mm256_cmp_pd(x, cut, _CMP_GE_OQ), _mm256_cmp_pd(x, reach, _CMP_LT_OQ));
        __m256d f = _mm256_mul_pd(_mm256_add_pd(_mm256_and_pd(rim, x), reach), steps);
        __m128i i = _mm256_cvttpd_epi32(f);
        __m256d t = _mm256_sub_pd(f, _mm256_cvtepi32_pd(i));
        alignas(16) int idx[4];
        _mm_store_si128(reinterpret_cast<__m128i*>(idx), i);
        __m256d n0 = _mm256_loadu_pd(nodes + 4 * idx[0]), n1 = _mm256_loadu_pd(nodes + 4 * idx[1]);
        __m256d n2 = _mm256_loadu_pd(nodes + 4 * idx[2]), n3 = _mm256_loadu_pd(nodes + 4 * idx[3]);
        __m256d lo01 = _mm256_unpacklo_pd(n0, n1), hi01 = _mm256_unpackhi_pd(n0, n1);
        __m256d lo23 = _mm256_unpacklo_pd(n2, n3), hi23 = _mm256_unpackhi_pd(n2, n3);
        __m256d cdf = _mm256_add_pd(_mm256_permute2f128_pd(lo01, lo23, 0x20),
                                    _mm256_mul_pd(t, _mm256_permute2f128_pd(hi01, hi23, 0x20)));
        __m256d pdf = _mm256_add_pd(_mm256_permute2f128_pd(lo01, lo23, 0x31),
                                    _mm256_mul_pd(t, _mm256_permute2f128_pd(hi01, hi23, 0x31)));
        // The edge table's profile.
        __m256d w = _mm256_add_pd(
            _mm256_mul_pd(centre, _mm256_sub_pd(cdf, _mm256_mul_pd(pdf, _mm256_mul_pd(half, sg)))),
            _mm256_mul_pd(_mm256_mul_pd(fade, pdf), curvature));
        w = _mm256_max_pd(zero, w);  // std::max(w, 0.0), NaN included
        w = _mm256_blendv_pd(w, centre, _mm256_cmp_pd(x, reach, _CMP_GE_OQ));
        if constexpr (!kEdgeOnly) {
            // coverage() on the disc table and centre_coverage(), the indices held in the
            // table where a lane is on the edge table instead (its result is not taken).
            const int cols = table.cols;
            __m256d fa = _mm256_min_pd(_mm256_mul_pd(inv, _mm256_set1_pd(1 / kDiscStep)),
                                       _mm256_set1_pd(table.rows - 2));
            __m256d fr =
                _mm256_min_pd(_mm256_mul_pd(_mm256_mul_pd(r, inv), _mm256_set1_pd(1 / kDiscStep)),
                              _mm256_set1_pd(cols - 2));
            __m128i ia = _mm256_cvttpd_epi32(fa), ir = _mm256_cvttpd_epi32(fr);
            __m256d wa = _mm256_sub_pd(fa, _mm256_cvtepi32_pd(ia));
            __m256d wr = _mm256_sub_pd(fr, _mm256_cvtepi32_pd(ir));
            __m256d past =
                _mm256_cmp_pd(_mm256_mul_pd(_mm256_mul_pd(r, inv), _mm256_set1_pd(1 / kDiscStep)),
                              _mm256_set1_pd(cols - 1), _CMP_GE_OQ);
            __m128i row0 = _mm_mullo_epi32(ia, _mm_set1_epi32(cols));
            __m128i at = _mm_add_epi32(row0, ir);
            const double* f0 = table.f.data();
            alignas(16) int ats[4], rows[4];
            _mm_store_si128(reinterpret_cast<__m128i*>(ats), at);
            _mm_store_si128(reinterpret_cast<__m128i*>(rows), row0);
            __m256d r00, r01, r10, r11;
            load_pairs(f0, ats, r00, r01);
            load_pairs(f0 + cols, ats, r10, r11);
            __m256d c0 = load4(f0, rows), c1 = load4(f0 + cols, rows);
            __m256d ua = _mm256_sub_pd(one, wa), ur = _mm256_sub_pd(one, wr);
            __m256d cov = _mm256_add_pd(
                _mm256_mul_pd(ua, _mm256_add_pd(_mm256_mul_pd(ur, r00), _mm256_mul_pd(wr, r01))),
                _mm256_mul_pd(wa, _mm256_add_pd(_mm256_mul_pd(ur, r10), _mm256_mul_pd(wr, r11))));
            cov = _mm256_andnot_pd(past, cov);
            __m256d cc = _mm256_add_pd(_mm256_mul_pd(ua, c0), _mm256_mul_pd(wa, c1));
            __m256d wt = _mm256_mul_pd(cov, _mm256_div_pd(centre, cc));
            __m256d pdf_t = _mm256_andnot_pd(_mm256_cmp_pd(x, reach, _CMP_GE_OQ), pdf);
            __m256d with_rim =
                _mm256_add_pd(wt, _mm256_mul_pd(_mm256_mul_pd(fade, pdf_t), curvature));
            wt = _mm256_blendv_pd(wt, with_rim, _mm256_cmp_pd(fade, zero, _CMP_GT_OQ));
            wt = _mm256_max_pd(zero, wt);
            w = _mm256_blendv_pd(wt, w,
                                 _mm256_cmp_pd(inv, _mm256_set1_pd(kDiscTableRadius), _CMP_GE_OQ));
        }
        __m256d outside =
            _mm256_or_pd(_mm256_cmp_pd(x, cut, _CMP_LT_OQ), _mm256_cmp_pd(r2, reach2, _CMP_GE_OQ));
        w = _mm256_andnot_pd(outside, w);
        w = _mm256_blendv_pd(w, centre, _mm256_cmp_pd(r2, plateau2, _CMP_LE_OQ));
        _mm256_storeu_pd(out + m, w);
    }
    flat_row_scalar(d, yx, yy, sx, sy, k0 + m, n - m, out + m);
}
#endif

}  // namespace

// flat_row_scalar, by flat_row_avx2 where the processor has AVX2 and vector_splats allows it.
void flat_row(const DiscProfile& d, double yx, double yy, double sx, double sy, int k0, int n,
              double* out) {
#if defined(__x86_64__)
    if (use_avx2()) {
        if (d.edge_only) return flat_row_avx2<true>(d, yx, yy, sx, sy, k0, n, out);
        return flat_row_avx2<false>(d, yx, yy, sx, sy, k0, n, out);
    }
#endif
    flat_row_scalar(d, yx, yy, sx, sy, k0, n, out);
}

double disc_coverage_exact(double r, double a) {
    if (!(a > 0)) return 0;
    // Over the disc's chords x = a sin t: the integral of phi(x - r) (2 Phi(h) - 1) dx with
    // h = a cos t the chord's half-length and dx = h dt; the integrand vanishes smoothly at
    // both ends, so the midpoint rule converges fast.
    const int n = 128;
    double sum = 0;
    for (int q = 0; q < n; ++q) {
        double t = kPi * ((q + 0.5) / n - 0.5);
        double x = a * std::sin(t), h = a * std::cos(t);
        sum += std::exp(-0.5 * (x - r) * (x - r)) * std::erf(h * (1 / std::sqrt(2.0))) * h;
    }
    return sum * (kPi / n) / std::sqrt(2 * kPi);
}

double disc_coverage_centre(double a) { return centre_coverage(disc_table(), a); }

void set_vector_splats(bool on) { vector_splats.store(on, std::memory_order_relaxed); }

double disc_coverage(double r, double a) { return coverage(disc_table(), edge_table(), r, a); }

}  // namespace penumbra
