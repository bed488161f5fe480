// The confusion disc's kernel profile (ALGORITHM.md 3.6), for splat.cpp's grid_disc: the
// tables of a disc convolved with a Gaussian, the profile of one kernel, and its rows weighed
// one texel or four (AVX2) at a time. Internal to src/maps; maps/splat.h has the public
// coverage functions.
#pragma once

namespace penumbra {

constexpr double kDiscCut = 4;  // kernels end 4 sigma past the rim: Phi(-4) = 3e-5

// Whether splats take their AVX2 paths: the processor has AVX2 and set_vector_splats
// (maps/splat.h) allows it.
bool use_avx2();

struct DiscTable;
struct EdgeTable;

// A disc kernel's profile at y, the offset from its centre in the disc's own coordinates,
// from r2 = |y|^2 and q = y^T S' y (S' the Gaussian's covariance there). Along the radius
// through y the Gaussian's spread is sg = sqrt(q / r2), and the rim's variable is
// x = (1 - r) / sg. Each direction's profile is scaled to one common centre value, so that a
// Gaussian wider along one axis than another does not give the kernel a ridge at its centre.
struct DiscProfile {
    double pxx = 0, pxy = 0, pyy = 0;  // S'
    double pm = 0;                     // the mean of its eigenvalues
    double centre = 0;                 // the common centre value
    double reach2 = 0;                 // the support, in normalised radius squared
    double plateau2 = -1;              // nearer than this every texel takes `centre`
    double sg0 = 0, inv0 = 0;          // sg and 1 / sg at the centre (flat_row_avx2's)
    bool edge_only = false;            // every radius on the edge table (1 / sg >= 12)
    const DiscTable* table = nullptr;
    const EdgeTable* edge = nullptr;

    // The profile for S' = (pxx, pxy, pyy), whose largest spread is smax, over the support
    // reach2; `flat`: the kernel has no perspective (rows by flat_row).
    static DiscProfile make(double pxx, double pxy, double pyy, double smax, double reach2,
                            bool flat);
    // The weight of a kernel without perspective (Splat::perspective and tan_beta 0).
    double weight(double r2, double q) const;
    // The profile alone, for S' whose eigenvalues' mean is `mean` (the perspective scales
    // S'); at the centre, where no radius is defined, sg is sqrt(mean).
    double profile(double r2, double q, double mean) const;
};

// The weights of a row's texels k0, k0 + 1, ..., k0 + n - 1 (y = (yx, yy) + k (sx, sy)) of a
// kernel without perspective, into out.
void flat_row(const DiscProfile& d, double yx, double yy, double sx, double sy, int k0, int n,
              double* out);

}  // namespace penumbra
