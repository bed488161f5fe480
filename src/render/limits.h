// What a render will cost, estimated from the scene and settings before anything is allocated
// or traced, and refused at once when over a limit (docs/scene-format.md, "Limits"). Each
// refusal names the estimate, the limit and the flag or key that changes it.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "scene/scene.h"

namespace penumbra {

class LimitError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

// Bytes each item costs, from peak resident memory of renders against their size
// (docs/scene-format.md, "Limits"), rounded up: a 2000 x 2000 image peaked at about 50 bytes a
// pixel, a 1 M triangle mesh at about 244 bytes a triangle under the path tracer.
constexpr double kImageBytesPerPixel = 96;      // accumulation, result, coverage, EXR, PNG
constexpr double kSceneBytesPerTriangle = 320;  // the mesh, its surface copies, Embree's BVH
constexpr int kMaxLuminaires = 1024;
// Above this many light-pass pencils in all, the command line warns that the pass will be long.
constexpr double kLongLightPassPencils = double(1 << 30);

struct ResourceEstimate {
    double image_bytes = 0;
    double grid_bytes = 0;     // light pass, one luminaire at a time
    double scene_bytes = 0;    // meshes and the acceleration structure
    double min_map_bytes = 0;  // two-pass: lower bound from meshes (their charts' tables)
    double pencils = 0;        // light pass: luminaires x light_rays
    int map_sets = 1;          // two-pass: map sets sharing one layout
    // The mesh with the most triangles ("shapes[2] 'bunny' (bunny.ply)"), for messages, and
    // whether any count is from a file not read yet (MeshShape::counted_triangles).
    std::string largest_mesh;
    double largest_mesh_triangles = 0;
    bool counted = false;
    // Everything but the maps, whose size is known only once they are planned (map_budget).
    double total_bytes() const { return image_bytes + grid_bytes + scene_bytes; }
};

// The map sets the two-pass keeps for this scene (MapSets::set_count): one in the paper's
// negative form; in the ratio form an occluded and an unoccluded set per luminaire plus one
// for indirect light; two more with --maps-out.
int map_sets_for(const Scene& scene, const RenderSettings& settings);

// Meshes count their triangles, or, for a mesh file not read yet, what count_mesh_file found
// in it; so the same check can run before the mesh files are read and after.
ResourceEstimate estimate_resources(const Scene& scene, const RenderSettings& settings);

// Throws LimitError if the render would exceed a limit; returns warnings otherwise (a light
// pass long enough to deserve one). Cheap: no allocation beyond the estimate.
std::vector<std::string> check_limits(const Scene& scene, const RenderSettings& settings);

// The two-pass maps' caps: --map-memory, and --memory-limit less everything else the render is
// estimated to hold (the cap is on the total). IlluminationMaps::build coarsens the maps to fit
// both, or refuses naming the one that binds.
struct MapBudget {
    double map_cap_bytes = 0;
    double total_limit_bytes = 0;
    double other_bytes = 0;
};
MapBudget map_budget(const Scene& scene, const RenderSettings& settings);

}  // namespace penumbra
