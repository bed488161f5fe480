#include "maps/illumination_map.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "core/parallel.h"
#include "maps/map_tiles.h"

namespace penumbra {

// A map and its coarser levels; level k's texels start at offset[k] in the power array.
struct IlluminationMaps::Pyramid {
    std::vector<SurfaceMap> levels;
    std::vector<const SurfaceMap*> level_ptrs;
    std::vector<size_t> offset;
    size_t first_flag = 0;       // index of level 0's flag in touched_
    size_t fold_offset = 0;      // first texel in the folded map (room for level 0's texels)
    size_t fold_row_offset = 0;  // first row in the folded map's row flags
};

struct IlluminationMaps::Layout {
    std::vector<Pyramid> maps;
    std::vector<int> surface_map;  // surface -> index into maps, or -1
    std::vector<MapInfo> info;
    size_t texels = 0;       // all levels of all maps
    size_t fold_texels = 0;  // level 0 of all maps
    size_t fold_rows = 0;    // level 0's rows of all maps
    size_t levels = 0;       // all levels of all maps
    size_t table_bytes = 0;
    double quanta_per_watt = 1;
};

// Splat counters, sharded over cache lines so that threads do not fight over one counter.
struct IlluminationMaps::Counters {
    static constexpr int kShards = 64;
    struct alignas(64) Shard {
        std::atomic<uint64_t> splats{0}, dropped{0}, updates{0};
    };
    Shard shard[kShards];
    Shard& mine() {
        static std::atomic<int> next{0};
        thread_local int slot = next.fetch_add(1, std::memory_order_relaxed) % kShards;
        return shard[slot];
    }
    uint64_t sum(std::atomic<uint64_t> Shard::*field) const {
        uint64_t total = 0;
        for (const Shard& s : shard) total += (s.*field).load(std::memory_order_relaxed);
        return total;
    }
    void reset() {
        for (Shard& s : shard) {
            s.splats = 0;
            s.dropped = 0;
            s.updates = 0;
        }
    }
};

namespace {

size_t page_count(size_t texels) {
    return (texels * sizeof(TexelPower) + (size_t(1) << PageMarks::kShift) - 1) >>
           PageMarks::kShift;
}

constexpr double kMiB = 1024.0 * 1024.0;

// Levels per pyramid at most (the level pointers live on the stack in splat_impl()).
constexpr int kMaxLevels = 24;

// The fold (fold()): three floats and an edge byte per level-0 texel, in every set.
constexpr double kFoldBytesPerTexel = 3 * sizeof(float) + sizeof(uint8_t);

double estimated_bytes(const SurfaceMap& m) {
    double texels = m.planned_texels;
    double bytes = texels * double(sizeof(TexelPower));
    // A mesh's map keeps a `whole` byte per texel where its charts are curved.
    if (m.kind == MapKind::Planar)
        bytes += texels * (sizeof(float) + (m.mesh ? 1 : 0)) + m.table_bytes();
    if (m.kind == MapKind::Disc) bytes += texels * 2 * sizeof(float);
    if (m.kind == MapKind::Cube)
        bytes += texels * sizeof(float) + double(m.resolution) * m.resolution * sizeof(double);
    return bytes;
}

double estimated_bytes(const std::vector<SurfaceMap>& levels) {
    double bytes = 0;
    for (const SurfaceMap& m : levels) bytes += estimated_bytes(m);
    return bytes;
}

// The same with `sets` sets of texel power sharing the tables (estimated_bytes counts one),
// each set folded once.
double estimated_bytes(const std::vector<SurfaceMap>& levels, int sets) {
    double texels = 0;
    for (const SurfaceMap& m : levels) texels += m.planned_texels;
    return estimated_bytes(levels) + double(sets - 1) * texels * double(sizeof(TexelPower)) +
           double(sets) * levels[0].planned_texels * kFoldBytesPerTexel;
}

// Level 0 at resolution R, then R / 2^k (rounded up) while that is 4 texels or more and the
// grid still shrinks to at most half the texels of the level above.
// A mesh is segmented once for all its levels (and for every plan of its pyramid: `charts`).
std::vector<SurfaceMap> plan_pyramid(const Surface& s, int surface, int resolution, int log2,
                                     std::shared_ptr<const MeshCharts> charts = nullptr) {
    std::vector<SurfaceMap> levels{plan_surface_map(s, surface, resolution, std::move(charts))};
    levels[0].log2_resolution = log2;
    if (levels[0].too_large) return levels;
    for (int k = 1; k < kMaxLevels; ++k) {
        int r = int((int64_t(resolution) + (int64_t(1) << k) - 1) >> k);
        if (r < 4) break;
        SurfaceMap m = plan_surface_map(s, surface, r, levels[0].mesh);
        m.owns_mesh_tables = false;
        if (m.too_large || m.planned_texels > 0.5 * levels.back().planned_texels) break;
        m.log2_resolution = log2 >= 0 ? log2 - k : -1;
        levels.push_back(std::move(m));
    }
    return levels;
}

SurfaceKind kind_of(const SurfaceMap& m, const std::vector<Surface>& surfaces) {
    return surfaces[size_t(m.surface)].kind;
}

double nominal_texel_size(const SurfaceMap& m) {
    switch (m.kind) {
        case MapKind::Planar:
            return m.charts.empty() ? 0 : std::sqrt(m.charts[0].texel_area());
        case MapKind::Cube:
            return 2 * m.radius / m.resolution;
        default:
            return std::sqrt(m.uniform_texel_area);
    }
}

// The cap the maps must fit: --map-memory, or what --memory-limit leaves them.
double map_cap(const MapSettings& settings) {
    double cap = double(settings.memory_cap_bytes);
    if (settings.total_limit_bytes > 0)
        cap = std::min(cap, std::max(0.0, settings.total_limit_bytes - settings.other_bytes));
    return cap;
}

bool total_binds(const MapSettings& settings) {
    return settings.total_limit_bytes > 0 &&
           settings.total_limit_bytes - settings.other_bytes < double(settings.memory_cap_bytes);
}

[[noreturn]] void throw_over_cap(const std::vector<std::vector<SurfaceMap>>& plans,
                                 const std::vector<Surface>& surfaces, double total,
                                 const MapSettings& settings) {
    const std::vector<SurfaceMap>* big = &plans[0];
    for (const auto& m : plans)
        if (estimated_bytes(m, settings.texel_sets) > estimated_bytes(*big, settings.texel_sets))
            big = &m;
    const SurfaceMap& top = big->front();
    char buf[1024];
    std::string size =
        top.too_large ? "more than 2^36 texels"
                      : std::to_string(top.width) + " x " + std::to_string(top.height) + " texels";
    char over[384];
    if (total_binds(settings))
        std::snprintf(over, sizeof(over),
                      "with the image, the light pass's grid and the meshes (%.1f MiB) that is "
                      "%.1f MiB, over the memory limit of %.1f MiB (--memory-limit, "
                      "render.memory_limit_mb)",
                      settings.other_bytes / kMiB, (total + settings.other_bytes) / kMiB,
                      settings.total_limit_bytes / kMiB);
    else
        std::snprintf(over, sizeof(over),
                      "over the cap of %.1f MiB (--map-memory, render.map_memory_mb)",
                      double(settings.memory_cap_bytes) / kMiB);
    const char* advice =
        settings.map_density > 0 ? "Lower --map-density (render.map_density) or raise the cap."
        : total_binds(settings)  ? "Raise --memory-limit, or use fewer surfaces or triangles."
                                 : "Raise --map-memory, or use fewer surfaces or triangles.";
    std::snprintf(buf, sizeof(buf),
                  "illumination maps need %.1f MiB (%d map set%s), %s; the largest is surface "
                  "'%s' at resolution %d (%s, %.1f MiB with its coarser levels). %s",
                  total / kMiB, settings.texel_sets, settings.texel_sets == 1 ? "" : "s", over,
                  surfaces[size_t(top.surface)].name.c_str(), top.resolution, size.c_str(),
                  estimated_bytes(*big, settings.texel_sets) / kMiB, advice);
    throw std::runtime_error(buf);
}

}  // namespace

double min_mesh_map_bytes(size_t triangles, int texel_sets) {
    // The segmentation's two tables (MeshCharts): each triangle's chart, and the charts' lists
    // of their triangles, shared by every set and level. Texels depend on the area, not on the
    // triangle count, and are left to the planned estimate.
    (void)texel_sets;
    return double(triangles) * 2 * sizeof(int);
}

IlluminationMaps::IlluminationMaps()
    : layout_(std::make_shared<Layout>()), counters_(std::make_unique<Counters>()) {}
IlluminationMaps::IlluminationMaps(IlluminationMaps&&) noexcept = default;
IlluminationMaps& IlluminationMaps::operator=(IlluminationMaps&&) noexcept = default;
IlluminationMaps::~IlluminationMaps() = default;

void IlluminationMaps::build(const std::vector<Surface>& surfaces,
                             const std::vector<bool>& wants_map, const Camera& camera,
                             const MapSettings& settings) {
    assert(settings.reference_power > 0);
    auto layout = std::make_shared<Layout>();
    layout->quanta_per_watt = 0x1p50 / settings.reference_power;
    std::vector<std::vector<SurfaceMap>> plans;
    for (size_t i = 0; i < surfaces.size(); ++i) {
        if (i >= wants_map.size() || !wants_map[i]) continue;
        MapResolution r = choose_resolution(surfaces[i], camera, settings);
        plans.push_back(plan_pyramid(surfaces[i], int(i), r.resolution, r.log2));
    }
    std::vector<int> reduced(plans.size(), 0);
    auto total_bytes = [&] {
        double t = 0;
        for (const auto& m : plans) t += estimated_bytes(m, settings.texel_sets);
        return t;
    };
    // Over the cap: coarsen the largest view-dependent map one level at a time.
    const double cap = map_cap(settings);
    for (double total = total_bytes(); total > cap; total = total_bytes()) {
        if (settings.map_density > 0) throw_over_cap(plans, surfaces, total, settings);
        int pick = -1;
        for (size_t k = 0; k < plans.size(); ++k)
            if (plans[k][0].log2_resolution > settings.min_log2 &&
                (pick < 0 || estimated_bytes(plans[k], settings.texel_sets) >
                                 estimated_bytes(plans[size_t(pick)], settings.texel_sets)))
                pick = int(k);
        if (pick < 0) throw_over_cap(plans, surfaces, total, settings);
        std::vector<SurfaceMap>& m = plans[size_t(pick)];
        int n = m[0].log2_resolution - 1, surface = m[0].surface;
        m = plan_pyramid(surfaces[size_t(surface)], surface, 1 << n, n, m[0].mesh);
        ++reduced[size_t(pick)];
    }
    // Per pyramid: its levels' tables (a mesh's charts over all its levels at once).
    parallel_for(plans.size(), 0, [&](size_t k) {
        std::vector<SurfaceMap*> levels;
        for (SurfaceMap& m : plans[k]) levels.push_back(&m);
        build_tables(levels, surfaces[size_t(plans[k][0].surface)]);
    });

    layout->surface_map.assign(surfaces.size(), -1);
    layout->maps.resize(plans.size());
    for (size_t k = 0; k < plans.size(); ++k) {
        Pyramid& p = layout->maps[k];
        p.levels = std::move(plans[k]);
        p.first_flag = layout->levels;
        p.fold_offset = layout->fold_texels;
        layout->fold_texels += p.levels[0].texel_count();
        p.fold_row_offset = layout->fold_rows;
        layout->fold_rows += size_t(p.levels[0].height);
        layout->levels += p.levels.size();
        const SurfaceMap& m = p.levels[0];
        layout->surface_map[size_t(m.surface)] = int(k);
        MapInfo info;
        info.surface = m.surface;
        info.name = surfaces[size_t(m.surface)].name;
        info.kind = kind_of(m, surfaces);
        info.resolution = m.resolution;
        info.log2_resolution = m.log2_resolution;
        info.reduced_by = reduced[k];
        info.width = m.width;
        info.height = m.height;
        info.charts = m.kind == MapKind::Planar ? int(m.charts.size())
                      : m.kind == MapKind::Cube ? 6
                                                : 1;
        info.texels = m.texel_count();
        for (const PlanarChart& c : m.charts) info.overlapping += size_t(c.overlapping);
        info.levels = int(p.levels.size());
        info.texel_size = nominal_texel_size(m);
        for (const SurfaceMap& l : p.levels) {
            p.level_ptrs.push_back(&l);
            p.offset.push_back(layout->texels);
            layout->texels += l.texel_count();
            layout->table_bytes += l.table_bytes();
            info.pyramid_texels += l.texel_count();
            info.bytes += l.table_bytes() + l.texel_count() * sizeof(TexelPower);
        }
        layout->info.push_back(std::move(info));
    }
    layout_ = std::move(layout);
    power_.assign_zero(layout_->texels);
    touched_.assign(layout_->levels, 0);
    written_pages_.assign(page_count(layout_->texels), 0);
    page_locks_.assign(written_pages_.size(), 0);
    counters_->reset();
}

IlluminationMaps IlluminationMaps::empty_copy() const {
    IlluminationMaps copy;
    copy.layout_ = layout_;
    copy.power_.assign_zero(layout_->texels);
    copy.touched_.assign(layout_->levels, 0);
    copy.written_pages_.assign(page_count(layout_->texels), 0);
    copy.page_locks_.assign(copy.written_pages_.size(), 0);
    return copy;
}

void IlluminationMaps::clear() {
    unfold();
    power_.clear();
    std::fill(touched_.begin(), touched_.end(), 0);
    std::fill(written_pages_.begin(), written_pages_.end(), 0);
    counters_->reset();
}

bool IlluminationMaps::has_map(int surface) const { return map(surface) != nullptr; }

const IlluminationMaps::Pyramid* IlluminationMaps::pyramid(int surface) const {
    if (surface < 0 || size_t(surface) >= layout_->surface_map.size()) return nullptr;
    int k = layout_->surface_map[size_t(surface)];
    return k < 0 ? nullptr : &layout_->maps[size_t(k)];
}

const SurfaceMap* IlluminationMaps::map(int surface, int level) const {
    const Pyramid* p = pyramid(surface);
    if (!p || level < 0 || size_t(level) >= p->levels.size()) return nullptr;
    return &p->levels[size_t(level)];
}

int IlluminationMaps::levels(int surface) const {
    const Pyramid* p = pyramid(surface);
    return p ? int(p->levels.size()) : 0;
}

const TexelPower* IlluminationMaps::texels_of(const Pyramid& p, int level) const {
    return power_.data() + p.offset[size_t(level)];
}

TexelPower* IlluminationMaps::texels_of(const Pyramid& p, int level) {
    return power_.data() + p.offset[size_t(level)];
}

void IlluminationMaps::touch(const Pyramid& p, int level) {
    uint8_t& flag = touched_[p.first_flag + size_t(level)];
    std::atomic_ref<uint8_t> f(flag);
    if (!f.load(std::memory_order_relaxed)) f.store(1, std::memory_order_relaxed);
}

bool IlluminationMaps::touched(const Pyramid& p, int level) const {
    uint8_t& flag = const_cast<uint8_t&>(touched_[p.first_flag + size_t(level)]);
    return std::atomic_ref<uint8_t>(flag).load(std::memory_order_relaxed) != 0;
}

void IlluminationMaps::splat_impl(const Splat& s, SplatKernel kernel, int level, MapTiles* reach) {
    assert(folded_.size() == 0 && "splat after fold(): call unfold first (clear() does)");
    Counters::Shard& c = counters_->mine();
    const Pyramid* p = pyramid(s.surface);
    int written = 0;
    unsigned used = 0;
    ReadBox box;
    if (p) {
        std::array<TexelPower*, kMaxLevels> texels;
        for (size_t k = 0; k < p->levels.size(); ++k) texels[k] = texels_of(*p, int(k));
        PageMarks marks = page_marks();
        written = splat_into(p->level_ptrs, std::span(texels.data(), p->levels.size()),
                             layout_->quanta_per_watt, s, kernel, level, &used, &marks,
                             reach && reach->applies(s.surface) ? &box : nullptr);
    }
    if (written == 0) {
        c.dropped.fetch_add(1, std::memory_order_relaxed);
        return;
    }
    for (int k = 0; k < int(p->levels.size()); ++k)
        if (used >> k & 1) touch(*p, k);
    if (reach) {
        if (!reach->applies(s.surface))
            reach->mark_map(s.surface);
        else if (!box.empty())
            reach->mark(s.surface, box.x0, box.y0, box.x1, box.y1);
        else  // written, yet no box (splat_into makes one on every map with tiles): all of it
            reach->mark(s.surface, -INFINITY, -INFINITY, INFINITY, INFINITY);
    }
    c.splats.fetch_add(1, std::memory_order_relaxed);
    c.updates.fetch_add(uint64_t(written), std::memory_order_relaxed);
}

void IlluminationMaps::splat(const Splat& s, SplatKernel kernel, MapTiles& reach) {
    splat_impl(s, kernel, -1, &reach);
}

bool IlluminationMaps::reaches(const Splat& s, SplatKernel kernel, const MapTiles& reach) {
    const Pyramid* p = pyramid(s.surface);
    if (!p) return true;
    PredictedReach r = predict_reach(p->level_ptrs, s, kernel);
    bool needed =
        reach.applies(s.surface)
            ? !r.bounded || reach.any_in(s.surface, r.box.x0, r.box.y0, r.box.x1, r.box.y1)
            : reach.map_marked(s.surface);
    if (needed) return true;
    for (int k = 0; k < int(p->levels.size()); ++k)
        if (r.used >> k & 1) touch(*p, k);
    return false;
}

void IlluminationMaps::splat(const Splat& s, SplatKernel kernel) { splat_impl(s, kernel, -1); }

void IlluminationMaps::splat(std::span<const Splat> splats, SplatKernel kernel) {
    for (const Splat& s : splats) splat_impl(s, kernel, -1);
}

void IlluminationMaps::splat_at_level(const Splat& s, SplatKernel kernel, int level) {
    assert(level >= 0);
    splat_impl(s, kernel, level);
}

PageMarks IlluminationMaps::page_marks() {
    return {power_.data(), written_pages_.data(), page_locks_.data()};
}

bool IlluminationMaps::maybe_written(const Pyramid& p, int level, size_t index) const {
    PageMarks m{power_.data(), nullptr};
    return written_pages_[m.page_of(texels_of(p, level) + index)] != 0;
}

Vec3 IlluminationMaps::texel_irradiance(const Pyramid& p, int level, int chart,
                                        size_t index) const {
    const int64_t* t = texels_of(p, level)[index].rgb;
    double inv = 1 / (layout_->quanta_per_watt * p.levels[size_t(level)].texel_area(chart, index));
    return {double(t[0]) * inv, double(t[1]) * inv, double(t[2]) * inv};
}

Vec3 IlluminationMaps::lookup(const Pyramid& p, int level, MapCoord c) const {
    Taps taps = bilinear_taps(p.levels[size_t(level)], c);
    Vec3 e(0.0);
    for (int k = 0; k < taps.count; ++k)
        e += texel_irradiance(p, level, c.chart, taps.index[size_t(k)]) * taps.weight[size_t(k)];
    return e;
}

Vec3 IlluminationMaps::irradiance(int surface, Vec3 p, int prim) const {
    MapPoint at = locate(surface, p, prim);
    return irradiance(at);
}

MapPoint IlluminationMaps::locate(int surface, Vec3 p, int prim) const {
    MapPoint at;
    const Pyramid* py = pyramid(surface);
    if (!py) return at;
    at.surface = surface;
    const SurfaceMap& m = py->levels[0];
    at.c = m.kind == MapKind::Planar ? planar_to_map(m, p, prim) : to_map(m, p, prim);
    at.layout = layout_.get();
    return at;
}

Vec3 IlluminationMaps::irradiance(MapPoint& at) const {
    const Pyramid* py = pyramid(at.surface);
    if (!py) return Vec3(0.0);
    assert(at.layout == layout_.get() && "a MapPoint is read on the layout it was located on");
    const SurfaceMap& fine = py->levels[0];
    if (is_folded()) {
        int f = fold_level_[size_t(py - layout_->maps.data())];
        if (f < 0) return Vec3(0.0);  // nothing was deposited on any level
        if (at.level != f) {
            const SurfaceMap& m = py->levels[size_t(f)];
            MapCoord c = f == 0 ? at.c : to_level(fine, m, at.c);
            // Written in place: a whole Taps copied in would stall on its own pieces.
            if (!interior_taps(m, c, at.taps)) at.taps = bilinear_taps_general(m, c);
            at.level = f;
        }
        const Taps& taps = at.taps;
        // Fewer than four taps (a point by a polygon's slanted edge, its other taps off the
        // surface) renormalise: that extrapolates the coarse levels' share, so sum them.
        if (taps.count == 4) {
            // Both rows of the taps hold nothing (a shadow map away from its shadows): zero,
            // without touching the texels.
            if (taps.row >= 0) {
                const uint8_t* rows = fold_rows_.data() + py->fold_row_offset;
                if (!rows[taps.row] && !rows[taps.row + 1]) return Vec3(0.0);
            }
            const float* base = folded_.data() + 3 * py->fold_offset;
            double r = 0, g = 0, b = 0;
            for (int k = 0; k < 4; ++k) {
                const float* t = base + 3 * taps.index[size_t(k)];
                double w = taps.weight[size_t(k)];
                r += double(t[0]) * w;
                g += double(t[1]) * w;
                b += double(t[2]) * w;
            }
            // A tap by a bend of a coarser level holds NaN (fold()): then sum the levels.
            if (!std::isnan(r)) return {r, g, b};
        }
    }
    Vec3 e(0.0);
    for (int k = 0; k < int(py->levels.size()); ++k)
        if (touched(*py, k))
            e += lookup(*py, k, k == 0 ? at.c : to_level(fine, py->levels[size_t(k)], at.c));
    return e;
}

Vec3 IlluminationMaps::level_irradiance(int surface, int level, Vec3 p, int prim) const {
    const Pyramid* py = pyramid(surface);
    if (!py || level < 0 || size_t(level) >= py->levels.size()) return Vec3(0.0);
    return lookup(*py, level, to_map(py->levels[size_t(level)], p, prim));
}

Vec3 IlluminationMaps::surface_power(int surface) const {
    const Pyramid* py = pyramid(surface);
    if (!py) return Vec3(0.0);
    __int128 sum[3] = {0, 0, 0};
    for (int k = 0; k < int(py->levels.size()); ++k) {
        const TexelPower* t = texels_of(*py, k);
        for (size_t i = 0; i < py->levels[size_t(k)].texel_count(); ++i)
            for (int c = 0; c < 3; ++c) sum[c] += t[i].rgb[c];
    }
    double inv = 1 / layout_->quanta_per_watt;
    return Vec3(double(sum[0]), double(sum[1]), double(sum[2])) * inv;
}

Vec3 IlluminationMaps::total_power() const {
    Vec3 total(0.0);
    for (const auto& p : layout_->maps) total += surface_power(p.levels[0].surface);
    return total;
}

size_t IlluminationMaps::layout_bytes() const { return layout_->table_bytes; }
size_t IlluminationMaps::texel_bytes() const { return power_.size() * sizeof(TexelPower); }

size_t IlluminationMaps::written_bytes() const {
    size_t pages = size_t(std::count_if(written_pages_.begin(), written_pages_.end(),
                                        [](uint8_t w) { return w != 0; }));
    size_t bytes = std::min(pages << PageMarks::kShift, texel_bytes());
    if (!is_folded()) return bytes;
    for (size_t pi = 0; pi < layout_->maps.size(); ++pi) {
        int f = fold_level_[pi];
        if (f < 0) continue;
        const Pyramid& p = layout_->maps[pi];
        const SurfaceMap& m = p.levels[size_t(f)];
        for (int r = 0; r < m.height; ++r)
            if (fold_rows_[p.fold_row_offset + size_t(r)])
                bytes += 3 * sizeof(float) * size_t(m.width);
    }
    return bytes;
}

const std::vector<MapInfo>& IlluminationMaps::info() const { return layout_->info; }

// Every map's level-0 layout as an image, texel(pyramid, chart, i, j, index) at each texel on
// the surface; cube faces go to a 3 x 2 grid: +X -X +Y on top, -Y +Z -Z below.
template <typename TexelFn>
std::vector<MapImage> IlluminationMaps::layout_images(TexelFn texel) const {
    std::vector<MapImage> out;
    for (size_t k = 0; k < layout_->maps.size(); ++k) {
        const Pyramid& p = layout_->maps[k];
        const SurfaceMap& m = p.levels[0];
        MapImage mi;
        mi.surface = m.surface;
        mi.name = layout_->info[k].name;
        int charts = m.kind == MapKind::Planar ? int(m.charts.size())
                     : m.kind == MapKind::Cube ? 6
                                               : 1;
        if (m.kind == MapKind::Cube)
            mi.irradiance = Image(3 * m.resolution, 2 * m.resolution);
        else
            mi.irradiance = Image(m.width, m.height);
        for (int c = 0; c < charts; ++c) {
            GridRect r = m.chart_rect(c);
            int ox = m.kind == MapKind::Cube ? (c % 3) * m.resolution : r.x0;
            int oy = m.kind == MapKind::Cube ? (c / 3) * m.resolution : r.y0;
            for (int j = 0; j < r.h; ++j)
                for (int i = 0; i < r.w; ++i) {
                    size_t idx = m.texel_index(c, i, j);
                    if (m.texel_area(c, idx) > 0)
                        mi.irradiance.at(ox + i, oy + j) = texel(p, c, i, j, idx);
                }
        }
        out.push_back(std::move(mi));
    }
    return out;
}

Vec3 IlluminationMaps::texel_sum(const Pyramid& p, int c, int i, int j, size_t idx) const {
    const SurfaceMap& m = p.levels[0];
    Vec3 e = touched(p, 0) ? texel_irradiance(p, 0, c, idx) : Vec3(0.0);
    MapCoord centre{c, i + 0.5, j + 0.5};
    for (int l = 1; l < int(p.levels.size()); ++l)
        if (touched(p, l)) e += lookup(p, l, to_level(m, p.levels[size_t(l)], centre));
    return e;
}

std::vector<MapImage> IlluminationMaps::images() const {
    return layout_images([&](const Pyramid& p, int c, int i, int j, size_t idx) {
        return texel_sum(p, c, i, j, idx);
    });
}

namespace {

// Every (chart, row) of a map: the tasks of a pass over its texels.
std::vector<std::array<int, 2>> rows_of(const SurfaceMap& m) {
    int charts = m.kind == MapKind::Planar ? int(m.charts.size()) : m.kind == MapKind::Cube ? 6 : 1;
    std::vector<std::array<int, 2>> rows;
    for (int c = 0; c < charts; ++c)
        for (int j = 0; j < m.chart_rect(c).h; ++j) rows.push_back({c, j});
    return rows;
}

// Whether a coarse level's bilinear interpolant may bend inside the fine texel whose centre
// is at (x, y) on it, a texel whose taps there leave the grid or touch a partly covered texel
// (IlluminationMaps::fold); sx and sy are the coarse length of a fine texel. Inside the grid
// the interpolant bends only by its second differences at the coarse texel centres, which a
// fine bilinear lookup of the folded samples follows closely. Elsewhere:
//  - across a cube seam the taps continue on the next face, whose grid is not this one's;
//  - by a partly covered or missing texel (a polygon's slanted edge, a mesh chart's outline)
//    the renormalised taps change with the effective areas;
//  - past the straight edge of a grid of whole texels (a quad's, a disc's, a band's ends)
//    the renormalised taps carry the edge texels' values outward unchanged: flat beyond the
//    last texel centres, where the slope drops to zero. That bend is as large as the slope,
//    so the fine texels whose lookups straddle it (those within a fine texel of that line,
//    on its outer side) are flagged; beyond it the field is flat, and read as such.
bool bends_near(const SurfaceMap& cm, GridRect r, int chart, double x, double y, double sx,
                double sy) {
    if (cm.kind == MapKind::Cube) return true;
    if (cm.kind == MapKind::Planar) {
        const int i0 = int(std::floor(x - 0.5)), j0 = int(std::floor(y - 0.5));
        for (int k = 0; k < 4; ++k) {
            int i = i0 + (k & 1), j = j0 + (k >> 1);
            if (i < 0 || j < 0 || i >= r.w || j >= r.h) continue;
            size_t index = cm.texel_index(chart, i, j);
            if (!(cm.area_rel[index] > 0) || !cm.whole_texel(index)) return true;
        }
    }
    const bool wraps = cm.kind == MapKind::Band;  // round the band: no edge in x
    auto near_edge = [](double v, double n, double step) {
        return std::abs(v - 0.5) < step || std::abs(v - (n - 0.5)) < step;
    };
    return (!wraps && near_edge(x, r.w, std::abs(sx))) || near_edge(y, r.h, std::abs(sy));
}

}  // namespace

void IlluminationMaps::fold(const IlluminationMaps* support) {
    unfold();
    assert(!support || (support->layout_ == layout_ && support->is_folded()));
    std::vector<uint8_t> fold_rows(layout_->fold_rows, 0);
    // Zero pages until written: rows left zero (shadow maps away from their shadows) cost
    // neither the time to clear them nor memory.
    ZeroedArray<float> folded;
    folded.assign_zero(3 * layout_->fold_texels);
    // Each texel of the finest level written takes its own irradiance plus, for every coarser
    // level, that level's bilinear lookup at the texel's centre: the sum a lookup would make
    // there. Coarser levels are first turned into irradiance (floats) once per texel; a level
    // whose rows near a row are all zero is skipped for that row (shadow maps are zero away
    // from the shadows).
    struct Level {
        const SurfaceMap* m = nullptr;
        ZeroedArray<float> e;       // irradiance, 3 per texel
        std::vector<uint8_t> rows;  // storage rows holding anything non-zero
    };
    std::vector<int8_t> fold_level(layout_->maps.size(), -1);
    for (const Pyramid& p : layout_->maps) {
        // The finest level anything reached: the fold is kept at its resolution (fields that
        // only coarse kernels reached, such as most interreflection, stay coarse).
        int f = 0;
        while (f < int(p.levels.size()) && !touched(p, f)) ++f;
        if (f == int(p.levels.size())) continue;  // nothing deposited: the lookups read zero
        size_t pi = size_t(&p - layout_->maps.data());
        fold_level[pi] = int8_t(f);
        // With a support set folded on the same level: only texels next to its non-zero ones.
        const IlluminationMaps* need = support && support->fold_level_[pi] == f ? support : nullptr;
        std::vector<Level> coarse;
        for (int l = f + 1; l < int(p.levels.size()); ++l) {
            if (!touched(p, l)) continue;
            Level lv;
            lv.m = &p.levels[size_t(l)];
            const SurfaceMap& m = *lv.m;
            lv.e.assign_zero(3 * m.texel_count());
            lv.rows.assign(size_t(m.height), 0);
            std::vector<std::array<int, 2>> chart_rows = rows_of(m);
            parallel_for(chart_rows.size(), 0, [&](size_t k) {
                auto [c, j] = chart_rows[k];
                GridRect r = m.chart_rect(c);
                bool any = false;
                for (int i = 0; i < r.w; ++i) {
                    size_t idx = m.texel_index(c, i, j);
                    if (!maybe_written(p, l, idx) || !(m.texel_area(c, idx) > 0)) continue;
                    Vec3 e = texel_irradiance(p, l, c, idx);
                    if (e[0] == 0 && e[1] == 0 && e[2] == 0) continue;
                    for (int q = 0; q < 3; ++q) lv.e.data()[3 * idx + size_t(q)] = float(e[q]);
                    any = true;
                }
                // Mesh charts packed side by side share storage rows.
                if (any)
                    std::atomic_ref<uint8_t>(lv.rows[size_t(r.y0 + j)])
                        .store(1, std::memory_order_relaxed);
            });
            coarse.push_back(std::move(lv));
        }
        const SurfaceMap& m = p.levels[size_t(f)];
        float* out = folded.data() + 3 * p.fold_offset;
        std::vector<std::array<int, 2>> rows = rows_of(m);
        parallel_for(rows.size(), 0, [&](size_t r) {
            auto [c, j] = rows[r];
            GridRect rect = m.chart_rect(c);
            const size_t first = m.texel_index(c, 0, j);  // the row's texels are consecutive
            std::vector<uint8_t> on(size_t(rect.w));
            std::vector<uint8_t> edge(size_t(rect.w), 0);  // by a coarser level's bend
            if (need) {
                // The support's texels in rows j - 1 .. j + 1 that are non-zero or sum the levels
                // (NaN, which is not zero either): a bilinear lookup where the support is
                // non-zero has all its taps in their 3 x 3 neighbourhoods. Rows flagged all zero
                // are not read.
                const float* sv = need->folded_.data() + 3 * p.fold_offset;
                bool any = false;
                for (int jj = std::max(0, j - 1); jj <= std::min(rect.h - 1, j + 1); ++jj) {
                    if (!need->fold_rows_[p.fold_row_offset + size_t(rect.y0 + jj)]) continue;
                    size_t base = m.texel_index(c, 0, jj);
                    for (int i = 0; i < rect.w; ++i) {
                        size_t t = base + size_t(i);
                        if (sv[3 * t] != 0 || sv[3 * t + 1] != 0 || sv[3 * t + 2] != 0) {
                            for (int ii = std::max(0, i - 1); ii <= std::min(rect.w - 1, i + 1);
                                 ++ii)
                                on[size_t(ii)] = 1;
                            any = true;
                        }
                    }
                }
                if (!any) return;
            } else {
                std::fill(on.begin(), on.end(), uint8_t(1));
            }
            std::vector<double> row(3 * size_t(rect.w), 0.0);
            for (int i = 0; i < rect.w; ++i) {
                on[size_t(i)] = on[size_t(i)] && m.texel_area(c, first + size_t(i)) > 0;
                if (!on[size_t(i)] || !maybe_written(p, f, first + size_t(i))) continue;
                Vec3 e = texel_irradiance(p, f, c, first + size_t(i));
                for (int q = 0; q < 3; ++q) row[3 * size_t(i) + size_t(q)] = e[q];
            }
            std::vector<float> line;  // a coarse level interpolated to this row's height
            std::vector<uint8_t> line_on;
            for (const Level& lv : coarse) {
                const SurfaceMap& cm = *lv.m;
                GridRect crect = cm.chart_rect(c);
                // to_level is affine along each axis: x' = x0 + sx i along the row, y' fixed.
                MapCoord at = to_level(m, cm, {c, 0.5, j + 0.5});
                MapCoord next = to_level(m, cm, {c, 1.5, j + 0.5});
                int cj = int(std::floor(at.y - 0.5));
                double fy = at.y - 0.5 - cj;
                // Skip the level where its rows around this one are all zero; charts of meshes
                // and cube faces look past their edges, so those rows are always done.
                bool needed = cj < 0 || cj + 1 >= crect.h;
                for (int jj = cj - 1; jj <= cj + 2 && !needed; ++jj)
                    needed = jj >= 0 && jj < crect.h && lv.rows[size_t(crect.y0 + jj)];
                if (!needed) continue;
                // Interior rows: interpolate the two coarse rows in y once, then each texel
                // in x; a column whose two taps are not both on the surface is marked off and
                // the texels that need it take the general lookup.
                bool rows_in = cj >= 0 && cj + 1 < crect.h;
                if (rows_in) {
                    line.assign(3 * size_t(crect.w), 0.0f);
                    line_on.assign(size_t(crect.w), 0);
                    const float* area = cm.kind == MapKind::Planar ? cm.area_rel.data() : nullptr;
                    size_t t0 = cm.texel_index(c, 0, cj), t1 = cm.texel_index(c, 0, cj + 1);
                    for (int ci = 0; ci < crect.w; ++ci) {
                        size_t a = t0 + size_t(ci), b = t1 + size_t(ci);
                        // Partly covered texels (and their neighbours, whose effective
                        // areas they share) make the interpolant bend sharply: those lookups
                        // sum the levels too.
                        if (area && !(cm.whole_texel(a) && cm.whole_texel(b))) continue;
                        line_on[size_t(ci)] = 1;
                        for (int q = 0; q < 3; ++q)
                            line[3 * size_t(ci) + size_t(q)] =
                                float((1 - fy) * lv.e.data()[3 * a + size_t(q)] +
                                      fy * lv.e.data()[3 * b + size_t(q)]);
                    }
                }
                double sx = next.x - at.x;
                double sy = to_level(m, cm, {c, 0.5, j + 1.5}).y - at.y;
                for (int i = 0; i < rect.w; ++i) {
                    if (!on[size_t(i)]) continue;
                    double x = at.x + sx * i;
                    int ci = int(std::floor(x - 0.5));
                    double fx = x - 0.5 - ci;
                    double* o = &row[3 * size_t(i)];
                    if (rows_in && ci >= 0 && ci + 1 < crect.w && line_on[size_t(ci)] &&
                        line_on[size_t(ci) + 1]) {
                        const float* a = &line[3 * size_t(ci)];
                        for (int q = 0; q < 3; ++q) o[q] += (1 - fx) * a[q] + fx * a[3 + q];
                    } else {
                        // Taps off the chart or the face (renormalised, or across a seam), or
                        // on partly covered texels.
                        Taps t = bilinear_taps(cm, {c, x, at.y});
                        // Where the coarse interpolant may bend inside this texel, lookups
                        // near it sum the levels instead (irradiance()).
                        if (bends_near(cm, crect, c, x, at.y, sx, sy)) edge[size_t(i)] = 1;
                        for (int k = 0; k < t.count; ++k) {
                            const float* a = lv.e.data() + 3 * t.index[size_t(k)];
                            for (int q = 0; q < 3; ++q) o[q] += t.weight[size_t(k)] * a[q];
                        }
                    }
                }
            }
            // Zeros are not written, so the pages they would fill stay unmapped. A texel by a bend
            // takes NaN: a lookup with it among its taps sums the levels instead, so its own
            // value would never be read.
            bool any = false;
            for (size_t k = 0; k < row.size(); k += 3) {
                if (edge[k / 3]) {
                    for (size_t q = 0; q < 3; ++q)
                        out[3 * first + k + q] = std::numeric_limits<float>::quiet_NaN();
                    any = true;
                } else if (row[k] != 0 || row[k + 1] != 0 || row[k + 2] != 0) {
                    for (size_t q = 0; q < 3; ++q) out[3 * first + k + q] = float(row[k + q]);
                    any = true;
                }
            }
            // Mesh charts packed side by side share storage rows.
            if (any)
                std::atomic_ref<uint8_t>(fold_rows[p.fold_row_offset + size_t(rect.y0 + j)])
                    .store(1, std::memory_order_relaxed);
        });
    }
    folded_ = std::move(folded);
    fold_level_ = std::move(fold_level);
    fold_rows_ = std::move(fold_rows);
}

void IlluminationMaps::unfold() {
    folded_.assign_zero(0);
    fold_level_.clear();
    fold_rows_.clear();
}

std::vector<MapImage> IlluminationMaps::images(const TexelValue& value,
                                               std::span<const Surface* const> surfaces) const {
    // A triangle of each chart, for the meshes' lookups off the surface; found once per map.
    const Pyramid* charted = nullptr;
    std::vector<int> chart_prim;
    // The mesh points under the texels of the chart being drawn (layout_images goes chart by
    // chart).
    const SurfaceMap* points_map = nullptr;
    int points_chart = -1;
    std::vector<SurfacePoint> points;
    return layout_images([&](const Pyramid& p, int c, int i, int j, size_t) {
        const SurfaceMap& m = p.levels[0];
        if (charted != &p) {
            charted = &p;
            chart_prim.assign(std::max<size_t>(1, m.charts.size()), 0);
            if (m.mesh)
                for (int c = 0; c < m.mesh->count(); ++c)
                    chart_prim[size_t(c)] = m.mesh->tris[size_t(m.mesh->start[size_t(c)])];
        }
        MapCoord centre{c, i + 0.5, j + 0.5};
        if (m.mesh && size_t(m.surface) < surfaces.size() && surfaces[size_t(m.surface)]) {
            if (points_map != &m || points_chart != c) {
                points_map = &m;
                points_chart = c;
                points = chart_surface_points(m, *surfaces[size_t(m.surface)], c);
            }
            const SurfacePoint& q =
                points[size_t(j) * size_t(m.charts[size_t(c)].rect.w) + size_t(i)];
            if (q.prim >= 0) return value(m.surface, q.p, q.prim, q.n);
        }
        Vec3 x = from_map(m, centre);
        int prim = m.kind == MapKind::Planar ? chart_prim[size_t(c)] : 0;
        return value(m.surface, x, prim, tangent_frame(m, x, centre).n);
    });
}

uint64_t IlluminationMaps::splats() const { return counters_->sum(&Counters::Shard::splats); }
uint64_t IlluminationMaps::dropped_splats() const {
    return counters_->sum(&Counters::Shard::dropped);
}
uint64_t IlluminationMaps::texel_updates() const {
    return counters_->sum(&Counters::Shard::updates);
}

void IlluminationMaps::add_texel_power(int surface, int level, size_t texel, Vec3 power) {
    assert(map(surface, level) && texel < map(surface, level)->texel_count());
    assert(folded_.size() == 0 && "add_texel_power after fold()");
    const Pyramid& p = *pyramid(surface);
    int64_t* t = texels_of(p, level)[texel].rgb;
    PageMarks marks = page_marks();
    size_t page = marks.page_of(texels_of(p, level) + texel);
    lock_page(marks.locks, page);
    written_pages_[page] = 1;
    for (int c = 0; c < 3; ++c) {
        double q = power[c] * layout_->quanta_per_watt;
        t[c] += int64_t(q + (q >= 0 ? 0.5 : -0.5));
    }
    unlock_page(marks.locks, page);
    touch(p, level);
}

Vec3 IlluminationMaps::texel_power(int surface, int level, size_t texel) const {
    const int64_t* t = texels_of(*pyramid(surface), level)[texel].rgb;
    double inv = 1 / layout_->quanta_per_watt;
    return Vec3(double(t[0]) * inv, double(t[1]) * inv, double(t[2]) * inv);
}

double IlluminationMaps::quanta_per_watt() const { return layout_->quanta_per_watt; }

}  // namespace penumbra
