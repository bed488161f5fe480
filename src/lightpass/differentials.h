// First-order propagation of a pencil's paraxial rays as ray differentials (Igehy, "Tracing
// ray differentials", 1999): each paraxial ray is the axial ray plus a position offset dp and
// a direction offset dd, carried through transfer, reflection and refraction. ALGORITHM.md
// 3.3 allows this or exact paraxial rays; tests hold the two against each other on a lens.
#pragma once

#include <array>

#include "core/math.h"
#include "geometry/surface.h"

namespace penumbra {

struct RayDifferentials {
    std::array<Vec3, 2> dp{};  // position offsets, in the plane across the ray
    std::array<Vec3, 2> dd{};  // direction offsets
    // The footprint the two differentials cut on the plane they were last transferred to.
    double area() const { return length(cross(dp[0], dp[1])); }
};

// Moves the differentials along a ray of unit direction d by distance t onto the tangent
// plane with normal n at the hit (the offsets end up on that plane).
RayDifferentials transfer(const RayDifferentials& r, Vec3 d, double t, Vec3 n);

// Derivative of the unit normal along a surface offset dp: the shape operator of each kind
// (spheres dp / r, cylinder bands the part of dp across the axis over r, flat surfaces 0),
// for the geometric normal; `sign` flips it with the normal used.
Vec3 normal_derivative(const Surface& s, Vec3 dp, double sign);

// Mirror reflection of the differentials at a hit with normal n facing the incoming unit
// direction d (dot(d, n) < 0); `s` and `sign` (n = sign * geometric normal) give dn.
RayDifferentials reflect_differentials(const RayDifferentials& r, Vec3 d, Vec3 n, const Surface& s,
                                       double sign);

// Refraction of the differentials into direction `t_dir` = refract(d, n, eta).
RayDifferentials refract_differentials(const RayDifferentials& r, Vec3 d, Vec3 n, double eta,
                                       Vec3 t_dir, const Surface& s, double sign);

}  // namespace penumbra
