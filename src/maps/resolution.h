// How fine each illumination map is (ALGORITHM.md section 5, "Resolution"): view-dependent
// R = 2^n chosen so that one texel projects to at most half a camera pixel, or a
// view-independent density in texels per unit length; and the memory cap that turns an absurd
// request into a clear error instead of an out-of-memory crash.
#pragma once

#include <cstddef>

#include "geometry/surface.h"
#include "scene/scene.h"

namespace penumbra {

struct MapSettings {
    // Texels per unit length (view independent); 0 = view dependent (R = 2^n from the camera).
    double map_density = 0;
    // Clamp for the view-dependent exponent n. (Ignored in density mode.)
    int min_log2 = 3;
    int max_log2 = 11;
    // Layout tables plus `texel_sets` sets of texel power. In view-dependent mode the largest maps
    // are coarsened (n -= 1, reported in MapInfo::reduced_by) until the total fits; in density
    // mode, or if even the coarsest maps do not fit, build() throws std::runtime_error.
    size_t memory_cap_bytes = size_t(1) << 30;
    // The whole render's memory limit (--memory-limit; 0 = none) and the estimated memory of
    // everything else the render holds (image, light-pass grid, meshes): the maps also get at
    // most total_limit_bytes - other_bytes, and a refusal names whichever cap binds.
    double total_limit_bytes = 0;
    double other_bytes = 0;
    // Map sets that will share the layout (each holds its own texel power): the cap is on the
    // layout tables plus all of them, not on one set.
    int texel_sets = 1;
    // Fixed-point scale of the texel power (see illumination_map.h): one quantum is
    // reference_power * 2^-50 and a texel holds up to +-8192 * reference_power per channel. Set
    // it to the total emitted power of the scene (largest RGB channel).
    double reference_power = 1.0;
};

// Angular size of one camera pixel (radians), measured vertically at the image centre.
double pixel_angle(const Camera& camera);

// Distance from `point` to the nearest point of the surface.
double nearest_distance(const Surface& surface, Vec3 point);

// The length the resolution R counts texels along: the longest side of a polygon's bounding
// rectangle in its plane (aligned with its longest edge), of a mesh's world bounding box, a
// disc's diameter, the longer of a band's circumference and height,
// a sphere's diameter (one cube face spans 2r).
double map_extent(const Surface& surface);

// The resolution R of a surface's map: texels along map_extent(). `log2` is n with R = 2^n in
// view-dependent mode and -1 in density mode (R = ceil(extent * density), not a power of two).
struct MapResolution {
    int resolution = 1;
    int log2 = -1;
};
MapResolution choose_resolution(const Surface& surface, const Camera& camera,
                                const MapSettings& settings);

// The view-dependent exponent before clamping to [min_log2, max_log2]: the smallest n with
// extent / 2^n <= 0.5 * nearest_distance * pixel_angle. Exposed for tests and statistics.
int unclamped_view_log2(const Surface& surface, const Camera& camera);

}  // namespace penumbra
