#include "maps/illumination_map.h"

#include <algorithm>
#include <cassert>
#include <cstdio>
#include <stdexcept>

#include "core/parallel.h"

namespace penumbra {

struct IlluminationMaps::Layout {
    std::vector<SurfaceMap> maps;
    std::vector<int> surface_map;  // surface -> index into maps, or -1
    std::vector<size_t> offset;    // first texel of each map in the power array
    std::vector<MapInfo> info;
    size_t texels = 0;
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

constexpr double kMiB = 1024.0 * 1024.0;

double estimated_bytes(const SurfaceMap& m) {
    double texels = m.planned_texels;
    double bytes = texels * double(sizeof(TexelPower));
    if (m.kind == MapKind::Planar) bytes += texels * sizeof(float) + m.table_bytes();
    if (m.kind == MapKind::Disc) bytes += texels * 2 * sizeof(float);
    if (m.kind == MapKind::Cube)
        bytes += texels * sizeof(float) + double(m.resolution) * m.resolution * sizeof(double);
    return bytes;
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

[[noreturn]] void throw_over_cap(const std::vector<SurfaceMap>& plans,
                                 const std::vector<Surface>& surfaces, double total,
                                 const MapSettings& settings) {
    const SurfaceMap* big = &plans[0];
    for (const auto& m : plans)
        if (estimated_bytes(m) > estimated_bytes(*big)) big = &m;
    char buf[512];
    std::string size = big->too_large ? "more than 2^36 texels"
                                      : std::to_string(big->width) + " x " +
                                            std::to_string(big->height) + " texels";
    std::snprintf(buf, sizeof(buf),
                  "illumination maps need %.1f MiB, over the memory cap of %.1f MiB; the largest "
                  "is surface '%s' at resolution %d (%s, %.1f MiB). %s",
                  total / kMiB, double(settings.memory_cap_bytes) / kMiB,
                  surfaces[size_t(big->surface)].name.c_str(), big->resolution, size.c_str(),
                  estimated_bytes(*big) / kMiB,
                  settings.map_density > 0 ? "Lower map_density or raise the memory cap."
                                           : "Lower max_log2 or raise the memory cap.");
    throw std::runtime_error(buf);
}

}  // namespace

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
    std::vector<SurfaceMap> plans;
    for (size_t i = 0; i < surfaces.size(); ++i) {
        if (i >= wants_map.size() || !wants_map[i]) continue;
        MapResolution r = choose_resolution(surfaces[i], camera, settings);
        plans.push_back(plan_surface_map(surfaces[i], int(i), r.resolution));
        plans.back().log2_resolution = r.log2;
    }
    std::vector<int> reduced(plans.size(), 0);
    auto total_bytes = [&] {
        double t = 0;
        for (const auto& m : plans) t += estimated_bytes(m);
        return t;
    };
    // Over the cap: coarsen the largest view-dependent map one level at a time.
    for (double total = total_bytes(); total > double(settings.memory_cap_bytes);
         total = total_bytes()) {
        if (settings.map_density > 0) throw_over_cap(plans, surfaces, total, settings);
        int pick = -1;
        for (size_t k = 0; k < plans.size(); ++k)
            if (plans[k].log2_resolution > settings.min_log2 &&
                (pick < 0 || estimated_bytes(plans[k]) > estimated_bytes(plans[size_t(pick)])))
                pick = int(k);
        if (pick < 0) throw_over_cap(plans, surfaces, total, settings);
        SurfaceMap& m = plans[size_t(pick)];
        int n = m.log2_resolution - 1;
        m = plan_surface_map(surfaces[size_t(m.surface)], m.surface, 1 << n);
        m.log2_resolution = n;
        ++reduced[size_t(pick)];
    }
    parallel_for(plans.size(), 0, [&](size_t k) { build_tables(plans[k]); });

    layout->surface_map.assign(surfaces.size(), -1);
    for (size_t k = 0; k < plans.size(); ++k) {
        const SurfaceMap& m = plans[k];
        layout->surface_map[size_t(m.surface)] = int(k);
        layout->offset.push_back(layout->texels);
        layout->texels += m.texel_count();
        layout->table_bytes += m.table_bytes();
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
        info.texel_size = nominal_texel_size(m);
        info.bytes = m.table_bytes() + m.texel_count() * sizeof(TexelPower);
        layout->info.push_back(std::move(info));
    }
    layout->maps = std::move(plans);
    layout_ = std::move(layout);
    power_.assign(layout_->texels, TexelPower{});
    counters_->reset();
}

IlluminationMaps IlluminationMaps::empty_copy() const {
    IlluminationMaps copy;
    copy.layout_ = layout_;
    copy.power_.assign(layout_->texels, TexelPower{});
    return copy;
}

void IlluminationMaps::clear() {
    std::fill(power_.begin(), power_.end(), TexelPower{});
    counters_->reset();
}

bool IlluminationMaps::has_map(int surface) const { return map(surface) != nullptr; }

const SurfaceMap* IlluminationMaps::map(int surface) const {
    if (surface < 0 || size_t(surface) >= layout_->surface_map.size()) return nullptr;
    int k = layout_->surface_map[size_t(surface)];
    return k < 0 ? nullptr : &layout_->maps[size_t(k)];
}

const TexelPower* IlluminationMaps::texels_of(int surface) const {
    return power_.data() + layout_->offset[size_t(layout_->surface_map[size_t(surface)])];
}

TexelPower* IlluminationMaps::texels_of(int surface) {
    return power_.data() + layout_->offset[size_t(layout_->surface_map[size_t(surface)])];
}

void IlluminationMaps::splat(const Splat& s, SplatKernel kernel) {
    Counters::Shard& c = counters_->mine();
    const SurfaceMap* m = map(s.surface);
    int written = m ? splat_into(*m, texels_of(s.surface), layout_->quanta_per_watt, s, kernel) : 0;
    if (written == 0) {
        c.dropped.fetch_add(1, std::memory_order_relaxed);
        return;
    }
    c.splats.fetch_add(1, std::memory_order_relaxed);
    c.updates.fetch_add(uint64_t(written), std::memory_order_relaxed);
}

void IlluminationMaps::splat(std::span<const Splat> splats, SplatKernel kernel) {
    for (const Splat& s : splats) splat(s, kernel);
}

Vec3 IlluminationMaps::texel_irradiance(const SurfaceMap& m, int chart, size_t index) const {
    const int64_t* p = texels_of(m.surface)[index].rgb;
    double inv = 1 / (layout_->quanta_per_watt * m.texel_area(chart, index));
    return {double(p[0]) * inv, double(p[1]) * inv, double(p[2]) * inv};
}

Vec3 IlluminationMaps::irradiance(int surface, Vec3 p, int prim) const {
    const SurfaceMap* m = map(surface);
    if (!m) return Vec3(0.0);
    MapCoord c = to_map(*m, p, prim);
    Taps taps = bilinear_taps(*m, c);
    Vec3 e(0.0);
    for (int k = 0; k < taps.count; ++k)
        e += texel_irradiance(*m, c.chart, taps.index[size_t(k)]) * taps.weight[size_t(k)];
    return e;
}

Vec3 IlluminationMaps::surface_power(int surface) const {
    const SurfaceMap* m = map(surface);
    if (!m) return Vec3(0.0);
    const TexelPower* t = texels_of(surface);
    __int128 sum[3] = {0, 0, 0};
    for (size_t i = 0; i < m->texel_count(); ++i)
        for (int c = 0; c < 3; ++c) sum[c] += t[i].rgb[c];
    double inv = 1 / layout_->quanta_per_watt;
    return Vec3(double(sum[0]), double(sum[1]), double(sum[2])) * inv;
}

Vec3 IlluminationMaps::total_power() const {
    Vec3 total(0.0);
    for (const auto& m : layout_->maps) total += surface_power(m.surface);
    return total;
}

size_t IlluminationMaps::memory_bytes() const {
    return layout_->table_bytes + power_.size() * sizeof(TexelPower);
}

const std::vector<MapInfo>& IlluminationMaps::info() const { return layout_->info; }

std::vector<MapImage> IlluminationMaps::images() const {
    std::vector<MapImage> out;
    for (size_t k = 0; k < layout_->maps.size(); ++k) {
        const SurfaceMap& m = layout_->maps[k];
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
            // Cube faces go to a 3 x 2 grid: +X -X +Y on top, -Y +Z -Z below.
            int ox = m.kind == MapKind::Cube ? (c % 3) * m.resolution : r.x0;
            int oy = m.kind == MapKind::Cube ? (c / 3) * m.resolution : r.y0;
            for (int j = 0; j < r.h; ++j)
                for (int i = 0; i < r.w; ++i) {
                    size_t idx = m.texel_index(c, i, j);
                    if (m.texel_area(c, idx) > 0)
                        mi.irradiance.at(ox + i, oy + j) = texel_irradiance(m, c, idx);
                }
        }
        out.push_back(std::move(mi));
    }
    return out;
}

uint64_t IlluminationMaps::splats() const { return counters_->sum(&Counters::Shard::splats); }
uint64_t IlluminationMaps::dropped_splats() const {
    return counters_->sum(&Counters::Shard::dropped);
}
uint64_t IlluminationMaps::texel_updates() const {
    return counters_->sum(&Counters::Shard::updates);
}

void IlluminationMaps::add_texel_power(int surface, size_t texel, Vec3 power) {
    assert(map(surface) && texel < map(surface)->texel_count());
    int64_t* t = texels_of(surface)[texel].rgb;
    for (int c = 0; c < 3; ++c) {
        double q = power[c] * layout_->quanta_per_watt;
        std::atomic_ref<int64_t>(t[c]).fetch_add(int64_t(q + (q >= 0 ? 0.5 : -0.5)),
                                                 std::memory_order_relaxed);
    }
}

Vec3 IlluminationMaps::texel_power(int surface, size_t texel) const {
    const int64_t* t = texels_of(surface)[texel].rgb;
    double inv = 1 / layout_->quanta_per_watt;
    return Vec3(double(t[0]), double(t[1]), double(t[2])) * inv;
}

double IlluminationMaps::quanta_per_watt() const { return layout_->quanta_per_watt; }

}  // namespace penumbra
