#include "maps/splat.h"

#include <atomic>
#include <cassert>
#include <vector>

namespace penumbra {

namespace {

constexpr double kTruncation2 = 9.0;  // Mahalanobis distance^2 at 3 sigma
// The Gaussian's value at the cut, subtracted so the kernel falls continuously to zero there:
// with a hard cut, texels popping in and out of the support as the splat point moves change the
// normalisation by ~0.2%, which shows as a faint moire in smooth fields.
const double kCutValue = std::exp(-0.5 * kTruncation2);
constexpr double kMinVariance = 0.25;  // (0.5 texel)^2: the minor-axis floor
constexpr int kBoundarySamples = 32;   // points on a curved map's kernel outline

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
};

Scratch& scratch() {
    thread_local Scratch s;
    return s;
}

inline int64_t round_to_int(double x) { return int64_t(x + (x >= 0 ? 0.5 : -0.5)); }

inline void atomic_add(int64_t& target, int64_t v) {
    std::atomic_ref<int64_t>(target).fetch_add(v, std::memory_order_relaxed);
}

// Adds power * weight / sum(weights) to each texel in fixed point. Rounding every share would
// lose or gain up to half a quantum per texel, so the rounding residual goes to the texel of
// largest weight: the integer total is exactly round(power * scale), whatever the kernel.
int commit(TexelPower* texels, const Scratch& s, Vec3 power, double scale) {
    double sum = 0;
    size_t best = 0;
    for (size_t k = 0; k < s.weight.size(); ++k) {
        sum += s.weight[k];
        if (s.weight[k] > s.weight[best]) best = k;
    }
    if (!(sum > 0)) return 0;
    double f[3], total_d[3] = {power.x * scale, power.y * scale, power.z * scale};
    int64_t total[3], acc[3] = {0, 0, 0};
    for (int c = 0; c < 3; ++c) {
        assert(std::abs(total_d[c]) < 0x1p62);
        total[c] = round_to_int(total_d[c]);
        f[c] = total_d[c] / sum;
    }
    for (size_t k = 0; k < s.weight.size(); ++k) {
        int64_t* t = texels[s.index[k]].rgb;
        double w = s.weight[k];
        for (int c = 0; c < 3; ++c) {
            int64_t v = round_to_int(f[c] * w);
            if (v != 0) atomic_add(t[c], v);
            acc[c] += v;
        }
    }
    for (int c = 0; c < 3; ++c)
        if (total[c] != acc[c]) atomic_add(texels[s.index[best]].rgb[c], total[c] - acc[c]);
    return int(s.weight.size());
}

struct Inverse2 {
    double xx, xy, yy;
};
Inverse2 inverse(double sxx, double sxy, double syy) {
    double det = sxx * syy - sxy * sxy;
    return {syy / det, -sxy / det, sxx / det};
}

// Planar charts and bands: the map is affine (an isometry up to the axis scales), so the
// Gaussian is evaluated directly in texel space, one row at a time. Along a row the exponent
// is quadratic in the column, so consecutive weights follow a two-multiply recurrence and
// only the first texel of each row needs an exp().
void grid_gaussian(const SurfaceMap& m, MapCoord c, const KernelShape& k, SplatKernel kernel,
                   Scratch& s) {
    GridRect r = m.chart_rect(c.chart);
    bool wrap = m.kind == MapKind::Band;
    const float* area = m.kind == MapKind::Planar ? m.area_rel.data() : nullptr;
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
    int j0 = std::max(0, int(std::ceil(c.y - ey - 0.5)));
    int j1 = std::min(r.h - 1, int(std::floor(c.y + ey - 0.5)));
    if (kernel == SplatKernel::Circular) {
        // Axis-aligned in texel space: the weight factors into a column and a row profile
        // (one exp per row and per column, none per texel), truncated to the 3-sigma circle.
        int c0 = int(std::ceil(c.x - ex - 0.5)), c1 = int(std::floor(c.x + ex - 0.5));
        limit(c0, c1, c.x);
        if (c1 < c0 || j1 < j0) return;
        thread_local std::vector<double> gx;
        gx.resize(size_t(c1 - c0 + 1));
        for (int i = c0; i <= c1; ++i) {
            double dx = i + 0.5 - c.x;
            gx[size_t(i - c0)] = std::exp(-0.5 * dx * dx / k.sxx);
        }
        for (int j = j0; j <= j1; ++j) {
            double dy = j + 0.5 - c.y;
            double rest = kTruncation2 - dy * dy / k.syy;
            if (rest <= 0) continue;
            double half = std::sqrt(rest * k.sxx);
            int i0 = std::max(c0, int(std::ceil(c.x - half - 0.5)));
            int i1 = std::min(c1, int(std::floor(c.x + half - 0.5)));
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
        double dy = j + 0.5 - c.y;
        // Columns where the Mahalanobis distance is within 3: a quadratic in dx.
        double disc = (p.xy * dy) * (p.xy * dy) - p.xx * (p.yy * dy * dy - kTruncation2);
        if (disc < 0) continue;
        double sq = std::sqrt(disc);
        double lo = (-p.xy * dy - sq) / p.xx, hi = (-p.xy * dy + sq) / p.xx;
        int i0 = int(std::ceil(c.x + lo - 0.5)), i1 = int(std::floor(c.x + hi - 0.5));
        limit(i0, i1, c.x + 0.5 * (lo + hi));
        if (i1 < i0) continue;
        double dx = i0 + 0.5 - c.x;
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
// distances in the disc's plane between the splat point and each texel's centroid.
void disc_gaussian(const SurfaceMap& m, Vec3 p, const KernelShape& k, const TangentFrame& f,
                   Scratch& s) {
    double max_sigma;
    Inverse2 pw = world_inverse(k, f, &max_sigma);
    Vec3 d = p - m.center;
    Vec2 pl{dot(d, m.frame.s), dot(d, m.frame.t)};
    // Outline of the 3-sigma ellipse (Cholesky factor of the covariance), clipped radially to
    // the rim, mapped to the square: its bounding box bounds the kernel's texels.
    double h2 = 1 / (f.texels_per_unit1 * f.texels_per_unit1);
    double l11 = std::sqrt(k.sxx * h2), l21 = k.sxy * h2 / l11;
    double l22 = std::sqrt(std::max(k.syy * h2 - l21 * l21, 0.0));
    double half = 0.5 * m.resolution;
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (int q = 0; q <= kBoundarySamples; ++q) {
        Vec2 o{0, 0};
        if (q < kBoundarySamples) {
            double th = 2 * kPi * q / kBoundarySamples;
            double cx = 3 * std::cos(th), cy = 3 * std::sin(th);
            o = {l11 * cx, l21 * cx + l22 * cy};
        }
        Vec2 w = (pl + o) * (1 / m.radius);
        double r2 = w.x * w.x + w.y * w.y;
        if (r2 > 1) w = w * (1 / std::sqrt(r2));
        Vec2 sq = disc_to_square(w);
        x0 = std::min(x0, (sq.x + 1) * half);
        x1 = std::max(x1, (sq.x + 1) * half);
        y0 = std::min(y0, (sq.y + 1) * half);
        y1 = std::max(y1, (sq.y + 1) * half);
    }
    int R = m.resolution;
    int i0 = std::max(0, int(std::floor(x0 - 1.5))),
        i1 = std::min(R - 1, int(std::floor(x1 + 1.5)));
    int j0 = std::max(0, int(std::floor(y0 - 1.5))),
        j1 = std::min(R - 1, int(std::floor(y1 + 1.5)));
    for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
            const float* q = &m.disc_xy[2 * (size_t(j) * size_t(R) + size_t(i))];
            double dx = q[0] * m.radius - pl.x, dy = q[1] * m.radius - pl.y;
            double mq = pw.xx * dx * dx + 2 * pw.xy * dx * dy + pw.yy * dy * dy;
            if (mq < kTruncation2)
                s.push(size_t(j) * size_t(R) + size_t(i), std::exp(-0.5 * mq) - kCutValue);
        }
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
                double scale = sin_t > 1e-12 ? r * std::atan2(sin_t, cos_t) / sin_t : r;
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

}  // namespace

KernelShape kernel_shape(const TangentFrame& f, Vec3 a, Vec3 b, SplatKernel kernel) {
    double a1 = dot(a, f.e1), a2 = dot(a, f.e2), b1 = dot(b, f.e1), b2 = dot(b, f.e2);
    double j1 = f.texels_per_unit1, j2 = f.texels_per_unit2;
    KernelShape k;
    if (kernel == SplatKernel::Circular) {
        double sxx = a1 * a1 + b1 * b1, sxy = a1 * a2 + b1 * b2, syy = a2 * a2 + b2 * b2;
        double m = 0.5 * (sxx + syy), d = 0.5 * (sxx - syy);
        double s2 = m + std::sqrt(d * d + sxy * sxy);  // the ellipse's larger axis, squared
        k.sxx = s2 * j1 * j1;
        k.syy = s2 * j2 * j2;
        k.bilinear = std::max(k.sxx, k.syy) < kMinVariance;
        k.sxx = std::max(k.sxx, kMinVariance);
        k.syy = std::max(k.syy, kMinVariance);
        return k;
    }
    a1 *= j1;
    b1 *= j1;
    a2 *= j2;
    b2 *= j2;
    k.sxx = a1 * a1 + b1 * b1;
    k.sxy = a1 * a2 + b1 * b2;
    k.syy = a2 * a2 + b2 * b2;
    double m = 0.5 * (k.sxx + k.syy), d = 0.5 * (k.sxx - k.syy);
    double rad = std::sqrt(d * d + k.sxy * k.sxy);
    double big = m + rad, small = m - rad;
    k.bilinear = big < kMinVariance;
    if (!k.bilinear && small < kMinVariance) {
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
        double add = kMinVariance - small;
        k.sxx += add * vx * vx;
        k.sxy += add * vx * vy;
        k.syy += add * vy * vy;
    }
    return k;
}

int splat_into(const SurfaceMap& m, TexelPower* texels, double scale, const Splat& sp,
               SplatKernel kernel) {
    MapCoord c = to_map(m, sp.p, sp.prim);
    if (c.chart < 0) return 0;
    TangentFrame f = tangent_frame(m, sp.p, c);
    KernelShape k = kernel_shape(f, sp.a, sp.b, kernel);
    Scratch& s = scratch();
    s.clear();
    if (!k.bilinear) {
        switch (m.kind) {
            case MapKind::Planar:
            case MapKind::Band:
                grid_gaussian(m, c, k, kernel, s);
                break;
            case MapKind::Disc:
                disc_gaussian(m, sp.p, k, f, s);
                break;
            case MapKind::Cube:
                cube_gaussian(m, k, f, s);
                break;
        }
    }
    if (s.weight.empty()) {
        // Sub-texel kernels, and any kernel that found no texel on the surface (its point a
        // rounding error off it): the lookup's own bilinear weights.
        Taps t = bilinear_taps(m, c);
        for (int q = 0; q < t.count; ++q) s.push(t.index[size_t(q)], t.weight[size_t(q)]);
    }
    return commit(texels, s, sp.power, scale);
}

}  // namespace penumbra
