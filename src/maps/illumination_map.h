// The illumination maps (ALGORITHM.md section 5): one map per diffuse surface, holding the
// power the light pass deposits (shadows as negative power, caustics and interreflection as
// positive) and answering the eye pass's irradiance lookups, E = power / texel area,
// interpolated bilinearly.
//
// Storage is fixed point: each texel channel is an int64 count of quanta of
// reference_power * 2^-50 (MapSettings), accumulated with plain adds under a lock per 4 KiB
// page (PageMarks, splat.h). Integer sums do not depend on the order of the adds, so a map
// built by any number of threads is bit-for-bit the same. The range is +-8192 * reference_power per
// texel and channel; a quantum is ~1e-15 of the reference, far below what a pencil cell carries.
//
// A pyramid per map: level 0 is the map at its chosen resolution R, level k the same
// parameterisation on a grid of about R / 2^k (a disc's or band's grid, each cube face, each
// mesh chart coarsened; polygon and chart grids refitted to their domain, so texels stay
// whole). A splat goes to the level where its kernel's minor-axis sigma is 2 to 4 texels
// (splat.h), so the light pass's wide interreflection and caustic kernels cost a few hundred
// texel writes instead of (6 sigma)^2. Each level is a complete map in its own right (E =
// power / that level's effective texel area), and a lookup adds the bilinear lookups of all
// levels; after the light pass, fold() sums the levels once per texel so that the eye pass's
// lookups read one level. Levels stop where the grid would be under 4 texels across (R / 2^k < 4)
// or would no longer shrink to at most half the texels (a mesh whose charts are a texel or two
// each: its kernels are bounded by their charts anyway).
//
// Layout (the parameterisations, parameterisation.h) is immutable after build() and shared:
// empty_copy() makes a second map set on the same layout, e.g. the "unoccluded" map U kept
// beside the "occluded" map O (ALGORITHM.md section 3.8).
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/zeroed_array.h"
#include "geometry/surface.h"
#include "maps/parameterisation.h"
#include "maps/resolution.h"
#include "maps/splat.h"
#include "scene/scene.h"

namespace penumbra {

class MapTiles;  // map_tiles.h

// One map, for statistics and --maps-out.
struct MapInfo {
    int surface = -1;
    std::string name;
    SurfaceKind kind = SurfaceKind::Polygon;
    int resolution = 0;         // R (resolution.h)
    int log2_resolution = -1;   // n, or -1 in density mode
    int reduced_by = 0;         // levels taken off n to fit the memory cap
    int width = 0, height = 0;  // storage grid (cube maps: R x 6R)
    int charts = 1;             // planar charts (meshes), cube faces (6), or 1
    size_t texels = 0;          // level 0
    int levels = 1;             // pyramid levels, level 0 included
    size_t pyramid_texels = 0;  // all levels
    double texel_size = 0;      // world length of a texel side (nominal; exact for planar maps)
    size_t bytes = 0;           // tables plus one set of texel power, all levels
    size_t overlapping = 0;     // level-0 texels a mesh chart covers twice (PlanarChart)
};

struct MapImage {
    int surface = -1;
    std::string name;  // the surface's name
    Image irradiance;  // level 0's texel layout; cube maps as a 3 x 2 grid of faces. Each
                       // texel shows the irradiance of all levels summed at its centre.
};

// A lower bound on the map memory of a mesh of `triangles`, with `texel_sets` map sets: the
// tables of its charts, a few bytes a triangle whatever the charts. Checked before the mesh
// is read or segmented.
double min_mesh_map_bytes(size_t triangles, int texel_sets);

// A point located on a map, for reading several sets on the same layout (the eye pass reads
// O, U and the indirect set at each point): the coordinates are found once, and the bilinear
// taps of the level last read are kept.
struct MapPoint {
    int surface = -1;
    MapCoord c;      // on level 0
    int level = -1;  // the level `taps` belong to, or -1
    Taps taps;
    const void* layout = nullptr;  // the layout it was located on (checked in debug builds)
};

class IlluminationMaps {
  public:
    IlluminationMaps();
    IlluminationMaps(IlluminationMaps&&) noexcept;
    IlluminationMaps& operator=(IlluminationMaps&&) noexcept;
    ~IlluminationMaps();

    // Lays out a map for every surface i with wants_map[i] (mirrors and glass need none) and
    // zeroes it. Throws std::runtime_error if the maps cannot fit settings.memory_cap_bytes.
    void build(const std::vector<Surface>& surfaces, const std::vector<bool>& wants_map,
               const Camera& camera, const MapSettings& settings);
    // A second map set on the same layout, all zero.
    IlluminationMaps empty_copy() const;
    void clear();

    bool has_map(int surface) const;

    // Thread-safe; the result does not depend on the order or the thread of the calls. A
    // splat on a surface without a map is ignored (and counted).
    void splat(const Splat& splat, SplatKernel kernel);
    void splat(std::span<const Splat> splats, SplatKernel kernel);
    // The same, and the tiles that the splat's ReadBox (splat.h) overlaps are marked in
    // `reach`; on maps without tiles, the map is.
    void splat(const Splat& splat, SplatKernel kernel, MapTiles& reach);
    // Whether the splat, laid, could be read where `reach` is marked: false on a map with
    // tiles where the bound on its ReadBox (predict_reach) overlaps no marked tile, and on a
    // map without tiles that is not marked (MapTiles::map_marked) at all. A splat found
    // unneeded marks the levels it would have written as written, so that fold() keeps the
    // level the whole field would have given it.
    bool reaches(const Splat& splat, SplatKernel kernel, const MapTiles& reach);

    // Irradiance (W/m^2, RGB) at point p of a surface (prim selects a mesh's triangle), all
    // pyramid levels summed; zero on surfaces without a map. After fold(), one bilinear
    // lookup of the folded map.
    Vec3 irradiance(int surface, Vec3 p, int prim = 0) const;
    // The same in two steps: locate() once, then irradiance() of this set or of any set made
    // from it by empty_copy() (they share the layout).
    MapPoint locate(int surface, Vec3 p, int prim = 0) const;
    Vec3 irradiance(MapPoint& at) const;

    // Folds every pyramid for the eye pass: each texel of its finest written level (level 0,
    // unless only coarser kernels reached the surface) takes the sum of all levels'
    // irradiance at its centre, kept as three floats per texel. A lookup then costs one
    // bilinear interpolation instead of one per level. The folded field differs from the
    // direct sum of the levels only where a coarser level's interpolant bends inside a level-0
    // texel. Where that bend can reach 0.5% (across cube seams, by partly covered texels, and
    // along the line through a grid's outermost texel centres, past which the interpolant runs
    // flat to the edge), lookups still sum the levels (bends_near in the .cpp;
    // illumination_map_test measures both). Splatting again drops the fold (clear() does);
    // fold() again after.
    //
    // With `support` (another set on the same layout, folded already), texels are folded only
    // next to the support's non-zero ones and read zero elsewhere: the ratio form's U is read
    // only where O is non-zero (EyePass), so U's wide field of unoccluded lines need not be
    // kept where no shadow is.
    void fold(const IlluminationMaps* support = nullptr);
    bool is_folded() const { return folded_.size() > 0; }
    size_t folded_bytes() const { return folded_.size() * sizeof(float); }

    // Sum of the power deposited on a surface, or on all of them.
    Vec3 surface_power(int surface) const;
    Vec3 total_power() const;

    size_t memory_bytes() const { return layout_bytes() + texel_bytes(); }
    size_t layout_bytes() const;  // the layout tables, shared by every set made by empty_copy()
    size_t texel_bytes() const;   // this set's texel power, all levels
    // Of texel_bytes() and folded_bytes(), what was written: the texel power's 4 KiB pages that
    // splats wrote, and the folded rows that hold anything. Pages never written are never read
    // either (PageMarks), so on Linux they take no memory.
    size_t written_bytes() const;
    const std::vector<MapInfo>& info() const;
    std::vector<MapImage> images() const;
    // Images in the same layout as images(), each texel `value(surface, p, prim, n)` at its
    // centre: p the world point, prim the triangle there (meshes), n the surface's normal. A
    // mesh's points are on its triangles (chart_surface_points), given the surfaces the maps
    // were built from (indexed by MapInfo::surface); without them, on each chart's plane,
    // with the chart's axis as normal.
    using TexelValue = std::function<Vec3(int surface, Vec3 p, int prim, Vec3 n)>;
    std::vector<MapImage> images(const TexelValue& value,
                                 std::span<const Surface* const> surfaces = {}) const;

    uint64_t splats() const;          // splats deposited
    uint64_t dropped_splats() const;  // splats that found no map or no texel
    uint64_t texel_updates() const;   // texels written by splats

    // Low level, for tests and inspection: a surface's map layout (nullptr if none) on level
    // 0 or a coarser level, the number of levels (0 without a map), direct texel access by a
    // level's texel index, and a splat forced onto a given level.
    const SurfaceMap* map(int surface, int level = 0) const;
    int levels(int surface) const;
    void add_texel_power(int surface, size_t texel, Vec3 power) {
        add_texel_power(surface, 0, texel, power);
    }
    void add_texel_power(int surface, int level, size_t texel, Vec3 power);
    Vec3 texel_power(int surface, size_t texel) const { return texel_power(surface, 0, texel); }
    Vec3 texel_power(int surface, int level, size_t texel) const;
    // Irradiance of one level alone.
    Vec3 level_irradiance(int surface, int level, Vec3 p, int prim = 0) const;
    void splat_at_level(const Splat& splat, SplatKernel kernel, int level);
    double quanta_per_watt() const;

  private:
    struct Layout;
    struct Pyramid;
    struct Counters;
    std::shared_ptr<const Layout> layout_;
    ZeroedArray<TexelPower> power_;  // zero until written: untouched levels cost nothing
    // Per level of every pyramid: whether anything was deposited there (lookups skip the
    // levels that are still empty). Set with relaxed atomic stores; only ever 0 -> 1.
    std::vector<uint8_t> touched_;
    // Per 4 KiB page of power_: whether a splat wrote it (PageMarks, splat.h).
    std::vector<uint8_t> written_pages_;
    // Per page of power_: its lock while a splat adds to it (PageMarks::locks).
    std::vector<uint8_t> page_locks_;
    // fold(): the fold level of every pyramid, RGB irradiance per texel; empty when not
    // folded. NaN where a coarser level's interpolant may bend inside the texel (its taps left
    // the chart or crossed a seam): lookups with such a tap sum the levels instead.
    ZeroedArray<float> folded_;
    // Per pyramid: the level folded into (the finest one written), or -1 if none was.
    std::vector<int8_t> fold_level_;
    // Per level-0 storage row of every pyramid (the fold level's rows): whether the folded
    // row holds anything non-zero or an edge texel.
    std::vector<uint8_t> fold_rows_;
    std::unique_ptr<Counters> counters_;

    const Pyramid* pyramid(int surface) const;
    const TexelPower* texels_of(const Pyramid& p, int level) const;
    TexelPower* texels_of(const Pyramid& p, int level);
    void touch(const Pyramid& p, int level);
    bool touched(const Pyramid& p, int level) const;
    void splat_impl(const Splat& splat, SplatKernel kernel, int level, MapTiles* reach = nullptr);
    template <typename TexelFn>
    std::vector<MapImage> layout_images(TexelFn texel) const;
    Vec3 lookup(const Pyramid& p, int level, MapCoord c) const;
    Vec3 texel_irradiance(const Pyramid& p, int level, int chart, size_t index) const;
    // False if the texel's page was never written (so it is zero), without reading it.
    bool maybe_written(const Pyramid& p, int level, size_t index) const;
    PageMarks page_marks();
    // All levels' irradiance at the centre of level-0 texel (i, j) of a chart, index its index.
    Vec3 texel_sum(const Pyramid& p, int chart, int i, int j, size_t index) const;
    void unfold();
};

}  // namespace penumbra
