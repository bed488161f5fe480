// A luminaire's pencil sources (pencil_tracer.h, PencilSource). A sphere is one source at its
// centre. A planar luminaire is cut into patches, each a source at its area centroid carrying
// its share of the power with a Lambertian intensity, its confusion the uniform ellipse of
// its second moments: the paper's "collection of slices" for polygonal sources. A disc patch
// of a whole disc is exact; the smaller the patches, the closer their ellipses tile a
// polygon's true footprint, and the nearer each patch's rays are to the luminaire's own.
#include <algorithm>

#include "lightpass/pencil_tracer.h"

namespace penumbra {

namespace {

// Area moments of a region of the luminaire's plane, in the plane's (s, t) coordinates about
// the luminaire's centre: its area, first moments and second moments.
struct Moments {
    double area = 0, x = 0, y = 0, xx = 0, xy = 0, yy = 0;
    Moments& operator+=(const Moments& o) {
        area += o.area;
        x += o.x;
        y += o.y;
        xx += o.xx;
        xy += o.xy;
        yy += o.yy;
        return *this;
    }
};

// The exact moments of a triangle: int x x^T dA = A / 12 (sum p p^T + (sum p)(sum p)^T).
Moments triangle_moments(Vec2 a, Vec2 b, Vec2 c) {
    Moments m;
    m.area = 0.5 * std::abs((b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y));
    double sx = a.x + b.x + c.x, sy = a.y + b.y + c.y;
    m.x = m.area * sx / 3;
    m.y = m.area * sy / 3;
    double k = m.area / 12;
    m.xx = k * (a.x * a.x + b.x * b.x + c.x * c.x + sx * sx);
    m.yy = k * (a.y * a.y + b.y * b.y + c.y * c.y + sy * sy);
    m.xy = k * (a.x * a.y + b.x * b.y + c.x * c.y + sx * sy);
    return m;
}

// The exact moments of the annular sector r0 <= r <= r1, p0 <= phi <= p1.
Moments sector_moments(double r0, double r1, double p0, double p1) {
    Moments m;
    double r2 = r1 * r1 - r0 * r0, r3 = r1 * r1 * r1 - r0 * r0 * r0;
    double r4 = r1 * r1 * r1 * r1 - r0 * r0 * r0 * r0;
    double dp = p1 - p0;
    m.area = 0.5 * r2 * dp;
    m.x = r3 / 3 * (std::sin(p1) - std::sin(p0));
    m.y = r3 / 3 * (std::cos(p0) - std::cos(p1));
    double s2 = (std::sin(2 * p1) - std::sin(2 * p0)) / 4;
    m.xx = r4 / 4 * (dp / 2 + s2);
    m.yy = r4 / 4 * (dp / 2 - s2);
    m.xy = r4 / 8 * (std::sin(p1) * std::sin(p1) - std::sin(p0) * std::sin(p0));
    return m;
}

// The source of one patch: at its centroid, with the ellipse of its covariance (a uniform
// ellipse of semi-axes a and b has variances a^2 / 4 and b^2 / 4).
PencilSource patch_source(const Emitter& e, const Moments& m) {
    PencilSource p;
    double cx = m.x / m.area, cy = m.y / m.area;
    double sxx = m.xx / m.area - cx * cx, syy = m.yy / m.area - cy * cy;
    double sxy = m.xy / m.area - cx * cy;
    double mean = 0.5 * (sxx + syy), diff = 0.5 * (sxx - syy);
    double r = std::sqrt(diff * diff + sxy * sxy);
    double l1 = std::max(0.0, mean + r), l2 = std::max(0.0, mean - r);
    double angle = 0.5 * std::atan2(2 * sxy, sxx - syy);
    Vec3 e1 = e.frame.s * std::cos(angle) + e.frame.t * std::sin(angle);
    Vec3 e2 = cross(e.frame.n, e1);
    p.origin = e.center + e.frame.s * cx + e.frame.t * cy;
    p.patch_a = e1 * (2 * std::sqrt(l1));
    p.patch_b = e2 * (2 * std::sqrt(l2));
    p.power = e.power * (m.area / e.area);
    p.lambertian = true;
    p.normal = e.frame.n;
    p.two_sided = e.two_sided;
    return p;
}

}  // namespace

std::vector<PencilSource> pencil_sources(const Emitter& e, int patches) {
    std::vector<PencilSource> out;
    if (e.is_sphere()) {
        PencilSource s;
        s.origin = e.center;
        s.radius = e.radius;
        s.power = e.power;
        out.push_back(s);
        return out;
    }
    // 3 x 3 by default. Under a quad of about a third of its distance to the occluder
    // (tests/area_luminaire_test.cpp), a sphere's penumbra has L1 1.83%, 0.57% and 0.30% of
    // the unoccluded level with 1, 2 and 3 patches a side, a box's 1.33% with 2 and 0.74% with
    // 3, and under a disc a sphere's 1.56%, 1.01% and 0.60%. The light pass takes about 1.5
    // and 2 times as long with 2 and 3 as with 1 at 2^20 light rays (each patch's coarser grid
    // has wider pencil kernels), up to 6 times at 2^18.
    int n = patches > 0 ? patches : 3;
    // At most kMaxPatches sources a luminaire: each costs a grid's set-up (its pole's probe
    // and feeler rays), so a 1024-gon cut 64 x 64 a triangle would never finish.
    const size_t pieces =
        e.kind == EmitterKind::Polygon && e.vertices.size() != 4 ? e.vertices.size() - 2 : 1;
    while (n > 1 && size_t(n) * size_t(n) * pieces > kMaxPatches) --n;
    auto plane = [&](Vec3 p) {
        return Vec2(dot(p - e.center, e.frame.s), dot(p - e.center, e.frame.t));
    };
    if (e.kind == EmitterKind::Disc) {
        // n rings of equal area, ring k cut into 2k + 1 sectors: n^2 patches of equal area.
        for (int k = 0; k < n; ++k) {
            double r0 = e.radius * std::sqrt(double(k) / n);
            double r1 = e.radius * std::sqrt(double(k + 1) / n);
            int sectors = 2 * k + 1;
            for (int j = 0; j < sectors; ++j)
                out.push_back(patch_source(
                    e, sector_moments(r0, r1, 2 * kPi * j / sectors, 2 * kPi * (j + 1) / sectors)));
        }
    } else if (e.vertices.size() == 4) {
        // An n x n grid of the quad's bilinear cells, each the two triangles of its corners.
        const auto& v = e.vertices;
        auto at = [&](double a, double b) {
            return plane(v[0] * ((1 - a) * (1 - b)) + v[1] * (a * (1 - b)) + v[2] * (a * b) +
                         v[3] * ((1 - a) * b));
        };
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) {
                Vec2 p00 = at(double(i) / n, double(j) / n);
                Vec2 p10 = at(double(i + 1) / n, double(j) / n);
                Vec2 p11 = at(double(i + 1) / n, double(j + 1) / n);
                Vec2 p01 = at(double(i) / n, double(j + 1) / n);
                Moments m = triangle_moments(p00, p10, p11);
                m += triangle_moments(p00, p11, p01);
                out.push_back(patch_source(e, m));
            }
    } else {
        // Each fan triangle cut into n^2 similar triangles (n^2 - n of them upside down).
        const auto& v = e.vertices;
        for (size_t k = 1; k + 1 < v.size(); ++k) {
            Vec2 a = plane(v[0]), b = plane(v[k]), c = plane(v[k + 1]);
            auto at = [&](int i, int j) {  // barycentric lattice point i along ab, j along ac
                return Vec2(a.x + ((b.x - a.x) * i + (c.x - a.x) * j) / n,
                            a.y + ((b.y - a.y) * i + (c.y - a.y) * j) / n);
            };
            for (int i = 0; i < n; ++i)
                for (int j = 0; i + j < n; ++j) {
                    out.push_back(
                        patch_source(e, triangle_moments(at(i, j), at(i + 1, j), at(i, j + 1))));
                    if (i + j + 1 < n)
                        out.push_back(patch_source(
                            e, triangle_moments(at(i + 1, j), at(i + 1, j + 1), at(i, j + 1))));
                }
        }
    }
    for (PencilSource& s : out) s.confusion_scale = n;
    return out;
}

}  // namespace penumbra
