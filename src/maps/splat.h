// Energy-exact Gaussian splats into an illumination map (ALGORITHM.md section 3.5).
//
// Kernel convention: the footprint vectors a, b are the pencil's 1-sigma axes (the vectors
// from the axial hit to the paraxial hits on the tangent plane when the paraxial rays are
// offset by half a cell), and the covariance is Sigma = a a^T + b b^T (k = 1). A grid of
// cells 2|a| x 2|b| then reconstructs a uniform field with ~1% ripple. The Circular kernel
// uses Sigma = s^2 I with s the larger axis of that ellipse (max(|a|, |b|) when a is
// perpendicular to b): the paper's speed trick.
//
// Every kernel is truncated at 3 sigma (Mahalanobis distance 3) and falls continuously to zero
// there: the weight is exp(-d^2/2) - exp(-9/2), whose second moments are 0.880 Sigma. The
// weights are renormalised over the texels the kernel covers on the surface, each weighted by
// the texel's area,
// so a splat deposits exactly its power: nothing is lost off an edge. Kernels continue
// across the band's wrap and between cube faces (weights from geodesic distance on the
// sphere), never out of a planar chart. A kernel narrower than half a texel (sigma < 0.5 in
// texel units along its major axis) deposits with the four bilinear weights of the lookup;
// wider kernels get at least 0.5 texel of sigma along the minor axis so a needle-thin
// ellipse still lands on texels rather than slipping between their centres.
//
// Borders: renormalising alone would keep the power but push it inward (a uniform field of
// sigma = 2 texel splats read 0.81 at a quad's edge texel and 1.07 three texels in). So the
// mass a kernel puts across a straight border is folded back across it, as its mirror image
// (polygon and chart outlines, the band's ends, the disc's rim taken as locally straight), and
// a uniform field reads back uniform up to the border; see find_mirrors in splat.cpp.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <span>

#include "core/math.h"
#include "maps/parameterisation.h"
#include "scene/options.h"  // SplatKernel

namespace penumbra {

// A wall standing on the surface near a splat point, found by the light pass (pencil_tracer.cpp,
// walls_near): the kernel keeps the half of the tangent plane {x : (x - q) . w >= 0} and the part
// of it beyond the wall's foot is folded back, as at a map border. A kernel centred just
// beside a box, or inside a ring standing on the floor, then puts nothing on the far side, where
// the light it stands for cannot arrive: without this the contact line leaks by a kernel's
// width (ALGORITHM.md 3.6: contacts must stay hard).
struct Wall {
    Vec3 q;  // a point of the wall's foot, on the tangent plane
    Vec3 w;  // unit normal of the foot line, in the tangent plane, towards the splat point
};
inline constexpr int kMaxWalls = 2;
struct Walls {
    std::array<Wall, kMaxWalls> wall{};
    int count = 0;
    // How far from the splat point the walls were checked to go on (world units): a kernel
    // laid wider than that (on a coarse pyramid level, say) ignores them.
    double reach = 0;
};

struct Splat {
    int surface = -1;
    int prim = 0;         // triangle, for meshes
    Vec3 p;               // world point on the surface
    Vec3 power{0.0};      // RGB watts; negative for shadow deposits
    Vec3 a{0.0}, b{0.0};  // footprint vectors (1 sigma), on the tangent plane at p
    // The confusion disc (ALGORITHM.md 3.6): the ellipse {x da + y db : x^2 + y^2 <= 1} on the
    // tangent plane, a uniform top hat convolved with the Gaussian of a, b. Zero: a Gaussian.
    Vec3 da{0.0}, db{0.0};
    // The disc made exact: the luminaire seen through the apex from a receiver point q = x da
    // + y db. The apex lies s = 1 + perspective y apex distances from q along the line (to
    // first order in the disc, s = 1), so q sees through it the direction of angular offset
    // (x, y) / s, in units of the luminaire's half-angle beta: q is inside the luminaire's
    // cone where |(x, y)| <= s. A thin sheet at the apex blocks at q in proportion to its
    // solid angle times the receiver's cosine, cos(theta_q) cos(psi) / |q - apex|^2, which is
    // s^-3 cos^4(psi) up to a constant, with tan(psi) = tan(beta) |(x, y)| / s. Zero: the
    // uniform ellipse.
    double perspective = 0, tan_beta = 0;
    // A piece of the disc (caustics: pencil_tracer.cpp, where a wavefront through curved
    // glass bends the luminaire's image): the disc's weight at u = (x, y) times the window
    // max(0, w . u)^2 / |u|^2, w = (window_x, window_y) a unit vector. The four pieces along
    // +-da and +-db sum to the disc. A piece is laid where its centroid is: p, with the disc's
    // centre kPieceCentroid (w.x da + w.y db) behind it. Where the disc becomes a Gaussian it
    // takes the piece's own covariance about p. Zero: the whole disc.
    double window_x = 0, window_y = 0;
    // A caustic's cone from a mirror (pencil_tracer.cpp, cone_disc): the light through the
    // apex leaves the mirror with the cosine of its direction to the mirror's normal, not the
    // sheet's cos(psi), so the perspective weight takes a further factor max(0, 1 + t . u), t =
    // (tilt_x, tilt_y), at the angular offset u = (x, y) / s. Zero: the sheet's weight.
    double tilt_x = 0, tilt_y = 0;
    // Walls within the kernel's reach (planar maps of quads and polygons; other maps ignore
    // them).
    Walls walls;
    // A smooth field's deposit (diffuse interreflection): laid on a level where its sigma is
    // half as many texels, and with a smaller texel budget (kSmoothLevelScale, splat.cpp).
    bool smooth = false;
    // A shadow line's deposit (O or U) from a cell of the initial grid: its minor axis is
    // floored at kShadowMinorSigma texels, not half a texel (splat.cpp).
    bool lattice_floor = false;
};

// How much further than the first-order ellipse a confusion disc with this perspective reaches
// along its b axis (Splat::perspective): its section's far end lies at y = 1 / (1 - |g|). The
// perspective is held to kMaxPerspective (a cone that nearly grazes the receiver has a section
// reaching far out; it keeps the shape of one at that bound, ten first-order radii long).
// Caustic cones from mirrors reach it where light leaves a mirror at a grazing angle to the
// floor: on tests/caustic_cone_test.cpp's upright mirror (over a floor of half-size 3),
// holding them to 0.5 left the caustic's L1 at 0.033 against 0.015 at 0.9, and 0.97 gained
// nothing more. Shadow discs are held to 0.5 before they get here (pencil_tracer.cpp,
// kMaxShadowPerspective).
inline constexpr double kMaxPerspective = 0.9;

// A disc piece (Splat::window_x): its window max(0, u . w)^2 / |u|^2 is cos^2 of the angle
// from w over the half-plane u . w > 0, and the four windows sum to cos^2 + sin^2 = 1. (A
// smoothstep in cos(2 angle) over 60 degrees either side of w, which puts a texel under 4/3
// pieces instead of two, raised the wide-luminaire lens's profile error by a tenth and its
// ring RMS by a third, tests/caustic_profile_test.cpp, and saved no time.) Over
// the unit disc the window's centroid lies 16 / (9 pi) along w, and the piece's variance about
// it is 3/8 - that^2 along w and 1/8 across (splat_test checks them by quadrature).
inline constexpr double kPieceCentroid = 16 / (9 * kPi);
inline constexpr double kPieceVarianceAlong = 0.375 - kPieceCentroid * kPieceCentroid;
inline constexpr double kPieceVarianceAcross = 0.125;
inline double perspective_reach(double g) {
    return 1 / (1 - std::min(std::abs(g), kMaxPerspective));
}

// A uniform disc of radius `a` convolved with a unit Gaussian, at distance `r` from its
// centre, over the disc's area: P(|X + r e| < a) for X a standard 2D normal (1 - Marcum's
// Q1(r, a)). Tabulated for a < kDiscTableRadius, the curvature-corrected edge
// Phi(a - r) - phi(a - r) / (2 a) beyond. Accurate to about 1e-3 (splat_test measures it).
double disc_coverage(double r, double a);
// disc_coverage(0, a), the same value by a shorter path (one column of the table).
double disc_coverage_centre(double a);
constexpr double kDiscTableRadius = 12;
// The same by direct quadrature (slow; for the tests and the table).
double disc_coverage_exact(double r, double a);

// Whether splats may use AVX2 where the processor has it (on by default): the rows of disc
// kernels weighed four texels at a time, and the shares of a deposit rounded four at a time.
// Both ways give the same bits; the switch is for the test that checks it, and for
// benchmarks.
void set_vector_splats(bool on);

// Accumulated power of a texel in fixed point: order-independent under concurrent adds (atomic,
// or plain under a page lock, PageMarks), so maps are identical at any thread count (STYLE.md
// rule 10).
struct TexelPower {
    int64_t rgb[3] = {0, 0, 0};
};

// Kernel covariance in texel units along the map's tangent axes (sxx, sxy, syy), after the
// minor-axis floor, and whether it takes the bilinear path.
struct KernelShape {
    double sxx = 0, sxy = 0, syy = 0;
    bool bilinear = true;
    double floor = 0.25;  // the minor axis's floor it was given (texel^2; splat.cpp)
};
KernelShape kernel_shape(const TangentFrame& frame, Vec3 a, Vec3 b, SplatKernel kernel);

// The kernel's minor-axis sigma (texels): the square root of the smaller eigenvalue.
double minor_sigma(const KernelShape& k);
double major_sigma(const KernelShape& k);  // the larger eigenvalue's square root

// Deposits `splat` into the map's texels (`texels` points at the map's first texel) with
// `quanta_per_watt` fixed-point scale. Safe to call from many threads at once. Returns the
// number of texel writes (0 if the point was not on the map and nothing was deposited); a
// texel under a kernel and one of its mirror images counts twice.
int splat_into(const SurfaceMap& map, TexelPower* texels, double quanta_per_watt,
               const Splat& splat, SplatKernel kernel);

// Splats into a map pyramid (illumination_map.h): levels[0] is the map, levels[k] the same
// surface on a grid 2^k times coarser, texels[k] its texels. A kernel whose minor-axis sigma
// is sigma_k texels on level k goes to the level where sigma_k is in [kLevelSigma / 2,
// kLevelSigma), blended into the next coarser level by log2(sigma_k / (kLevelSigma / 2)) of
// its power, so that the choice never switches abruptly along a field of slowly changing
// kernels (a hard switch leaves a seam of ~2%). Its cost is then at most a few hundred texel
// writes whatever its size. Kernels under kLevelSigma / 2 texels on level 0 stay there, and
// the coarsest level takes whatever is wider still. The split is made in quanta, so the two
// parts add up to the splat's power exactly. `level` >= 0 forces one level instead. Bit k of
// *used is set if level k was written.
constexpr double kLevelSigma = 4.0;
// Which 4 KiB pages of a texel array were written: page k of the bytes from `base` is marked
// in flags[k] (relaxed stores). Readers then skip the pages never written, which are zero,
// without touching them (on some systems a read maps a fresh page).
//
// `locks` holds a byte per page, zero when free: a splat takes the locks of the pages its
// texels start in, in increasing order, and adds to them with plain adds. A splat without
// PageMarks (a lone texel array, as in the tests) makes an atomic add per texel channel. A splat
// writes a few hundred texels over a few dozen pages, so the locks cost a few dozen atomic
// operations where the adds cost three per texel (27% of a one-thread light pass). Integer sums do
// not depend on the order of the adds, so the maps stay bit-for-bit the same at any thread count.
// Every writer of a texel array must then take the locks (IlluminationMaps does).
struct PageMarks {
    const TexelPower* base = nullptr;
    uint8_t* flags = nullptr;
    uint8_t* locks = nullptr;
    static constexpr int kShift = 12;
    size_t page_of(const TexelPower* t) const {
        return size_t(reinterpret_cast<const char*>(t) - reinterpret_cast<const char*>(base)) >>
               kShift;
    }
};
// The page locks of PageMarks: taken with an atomic exchange, spinning while another thread
// holds them (they are held for one splat's adds to a page).
inline void lock_page(uint8_t* locks, size_t page) {
    std::atomic_ref<uint8_t> l(locks[page]);
    while (l.exchange(1, std::memory_order_acquire))
        while (l.load(std::memory_order_relaxed)) {
#if defined(__x86_64__) || defined(__i386__)
            __builtin_ia32_pause();
#endif
        }
}
inline void unlock_page(uint8_t* locks, size_t page) {
    std::atomic_ref<uint8_t>(locks[page]).store(0, std::memory_order_release);
}

// Where the eye pass can read what a splat wrote, on a planar map of one chart (a quad's or a
// polygon's): a box in level-0 texel coordinates holding every texel centre written, widened
// by two texels of the level written on each side. A lookup at a point reads, on each level,
// texels within one texel of it (its bilinear taps, or the taps of the folded texels around it,
// which read the level within one of its texels of their centres: fold() in
// illumination_map.h), and no coarser folded level than the one read. So a lookup that reads
// the splat's texels lies in its box. Empty (chart -1) on other maps or if nothing was written.
struct ReadBox {
    int chart = -1;
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    bool empty() const { return chart < 0; }
};

// `read`, if given, receives the splat's ReadBox.
int splat_into(std::span<const SurfaceMap* const> levels, std::span<TexelPower* const> texels,
               double quanta_per_watt, const Splat& splat, SplatKernel kernel, int level = -1,
               unsigned* used = nullptr, const PageMarks* marks = nullptr, ReadBox* read = nullptr);

// A bound on the ReadBox the splat would have, from its kernel alone (nothing is laid): the
// kernel's support, grown to hold its mirror images across the chart's borders and walls, and
// the read margin. *used receives the levels it would write (bit k: level k). `bounded` is
// false where no bound is made: maps other than one-chart planar ones, and kernels with a
// confusion disc.
struct PredictedReach {
    ReadBox box;
    unsigned used = 0;
    bool bounded = false;
};
PredictedReach predict_reach(std::span<const SurfaceMap* const> levels, const Splat& splat,
                             SplatKernel kernel);

}  // namespace penumbra
