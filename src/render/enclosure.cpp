#include "render/enclosure.h"

#include <algorithm>
#include <atomic>
#include <map>
#include <optional>
#include <set>

#include "core/parallel.h"
#include "core/rng.h"
#include "lightpass/pencil.h"
#include "maps/resolution.h"
#include "optics/bsdf.h"

namespace penumbra {

namespace {

constexpr RayQuery kSurfacesOnly{true};

// Crossings of shape `shape` along a ray from x, by parity: inside when odd. Three directions
// vote, so a ray grazing an edge of a mesh does not decide alone.
bool inside_shape(const TraceableScene& scene, int shape, Vec3 x) {
    const Vec3 directions[3] = {normalize(Vec3(0.5377, 0.7071, 0.4593)),
                                normalize(Vec3(-0.6312, 0.2214, -0.7433)),
                                normalize(Vec3(0.1178, -0.9431, 0.3109))};
    int votes = 0;
    for (const Vec3& d : directions) {
        Ray ray{x, d, INFINITY};
        int crossings = 0;
        for (int guard = 0; guard < 10000; ++guard) {
            Hit h = scene.intersect(ray, kSurfacesOnly);
            if (!h.hit_anything()) break;
            if (scene.surface(h.surface).shape == shape) ++crossings;
            ray = scene.spawn_ray(h, ray.direction);
        }
        votes += crossings % 2;
    }
    return votes >= 2;
}

// The shape a surface belongs to, by name: a capped cylinder's "can.band" is "can".
std::string shape_name(const TraceableScene& scene, int surface) {
    const Surface& s = scene.surface(surface);
    for (size_t i = 0; i < scene.surfaces().size(); ++i) {
        if (int(i) != surface && scene.surface(int(i)).shape == s.shape)
            return s.name.substr(0, s.name.rfind('.'));
    }
    return s.name;
}

// Whether the shape made of `surfaces` holds luminaire l's whole sphere: its centre inside by
// parity, and every surface clear of it by more than its radius.
bool holds(const TraceableScene& scene, int shape, const std::vector<int>& surfaces,
           const Emitter& l) {
    double clearance = INFINITY;
    for (int s : surfaces)
        clearance = std::min(clearance, nearest_distance(scene.surface(s), l.center));
    return clearance > l.radius && inside_shape(scene, shape, l.center);
}

// The closed opaque shape that holds luminaire `l` with the camera outside, or -1.
int enclosing_closed_shape(const TraceableScene& scene, const Emitter& l, const Camera& camera) {
    std::map<int, std::vector<int>> shapes;
    std::map<int, bool> candidate;
    for (size_t i = 0; i < scene.surfaces().size(); ++i) {
        const Surface& s = scene.surface(int(i));
        shapes[s.shape].push_back(int(i));
        bool ok = s.closed && scene.material_of(int(i)).type != MaterialType::Dielectric;
        auto [it, inserted] = candidate.emplace(s.shape, ok);
        if (!inserted) it->second = it->second && ok;
    }
    for (const auto& [shape, surfaces] : shapes) {
        if (!candidate[shape] || !holds(scene, shape, surfaces, l)) continue;
        if (inside_shape(scene, shape, camera.position)) continue;
        return surfaces.front();
    }
    return -1;
}

// The flood fill of enclosure.h: the surfaces met, or nothing when light gets out (a walk
// escaped or met glass), the camera is in the same space, or a surface cuts the luminaire.
constexpr int kWalkGrid = 128;  // kWalkGrid^2 walks, one per stratum of directions
constexpr int kWalkBounces = 12;

std::optional<std::vector<int>> sealed_by(const TraceableScene& scene, const Emitter& l,
                                          const Camera& camera, int threads) {
    const size_t walks = size_t(kWalkGrid) * kWalkGrid;
    std::atomic<bool> open{false};
    std::vector<std::vector<int>> met(walks);
    parallel_for(walks, threads, [&](size_t w) {
        if (open.load(std::memory_order_relaxed)) return;
        Rng rng(0x656e636c6f736564ULL, w);
        Vec2 j = rng.uniform2();
        double u = (double(w / kWalkGrid) + j.x) / kWalkGrid;
        double v = (double(w % kWalkGrid) + j.y) / kWalkGrid;
        Ray ray{l.center, sphere_direction(u, v), INFINITY};
        for (int bounce = 0; bounce <= kWalkBounces; ++bounce) {
            Hit h = scene.intersect(ray, kSurfacesOnly);
            if (!h.hit_surface() || scene.material_of(h.surface).type == MaterialType::Dielectric ||
                (bounce == 0 && !(h.t > l.radius))) {
                open.store(true, std::memory_order_relaxed);
                return;
            }
            met[w].push_back(h.surface);
            // The side the walk arrived on; the camera counts only if it is on that side.
            Vec3 n = dot(ray.direction, h.ng) < 0 ? h.ng : -h.ng;
            if (dot(camera.position - h.p, n) > 0 &&
                !scene.occluded(scene.spawn_segment(h, camera.position), kSurfacesOnly)) {
                open.store(true, std::memory_order_relaxed);
                return;
            }
            ray = scene.spawn_ray(h, sample_cosine_hemisphere(n, rng.uniform2()));
        }
    });
    if (open.load()) return std::nullopt;
    std::set<int> surfaces;
    for (const auto& m : met) surfaces.insert(m.begin(), m.end());
    for (int s : surfaces)
        if (!(nearest_distance(scene.surface(s), l.center) > l.radius)) return std::nullopt;
    return std::vector<int>(surfaces.begin(), surfaces.end());
}

}  // namespace

std::vector<EnclosedLuminaire> enclosed_luminaires(const TraceableScene& scene,
                                                   const Camera& camera, int threads) {
    std::vector<EnclosedLuminaire> out;
    const auto& lights = scene.luminaires();
    for (size_t li = 0; li < lights.size(); ++li) {
        const Emitter& l = lights[li];
        if (int s = enclosing_closed_shape(scene, l, camera); s >= 0) {
            out.push_back({int(li), {shape_name(scene, s)}, true});
            continue;
        }
        if (auto surfaces = sealed_by(scene, l, camera, threads)) {
            EnclosedLuminaire e{int(li), {}, false};
            for (int s : *surfaces) {
                std::string name = shape_name(scene, s);
                if (std::find(e.enclosure.begin(), e.enclosure.end(), name) == e.enclosure.end())
                    e.enclosure.push_back(name);
            }
            out.push_back(std::move(e));
        }
    }
    return out;
}

std::vector<int> sealed_luminaires(const TraceableScene& scene) {
    // Each shape's surfaces, whether they are all closed mirror or glass, and its box.
    struct ShapeInfo {
        std::vector<int> surfaces;
        bool specular = true;
        Vec3 lo{INFINITY}, hi{-INFINITY};
    };
    std::map<int, ShapeInfo> shapes;
    for (size_t i = 0; i < scene.surfaces().size(); ++i) {
        const Surface& s = scene.surface(int(i));
        ShapeInfo& info = shapes[s.shape];
        info.surfaces.push_back(int(i));
        info.specular =
            info.specular && s.closed && scene.material_of(int(i)).type != MaterialType::Diffuse;
        auto [lo, hi] = surface_bounds(s);
        info.lo = min(info.lo, lo);
        info.hi = max(info.hi, hi);
    }
    auto overlap = [](Vec3 alo, Vec3 ahi, Vec3 blo, Vec3 bhi) {
        return alo.x <= bhi.x && blo.x <= ahi.x && alo.y <= bhi.y && blo.y <= ahi.y &&
               alo.z <= bhi.z && blo.z <= ahi.z;
    };
    std::vector<int> out;
    const auto& lights = scene.luminaires();
    for (size_t li = 0; li < lights.size(); ++li) {
        const Emitter& l = lights[li];
        for (const auto& [shape, info] : shapes) {
            if (!info.specular || !holds(scene, shape, info.surfaces, l)) continue;
            bool alone = true;
            for (size_t i = 0; i < scene.surfaces().size() && alone; ++i) {
                const Surface& s = scene.surface(int(i));
                if (s.shape == shape) continue;
                auto [lo, hi] = surface_bounds(s);
                alone = !overlap(lo, hi, info.lo, info.hi);
            }
            if (alone) {
                out.push_back(int(li));
                break;
            }
        }
    }
    return out;
}

void mark_sealed_luminaires(TraceableScene& scene) {
    for (int li : sealed_luminaires(scene)) scene.set_sealed(size_t(li));
}

std::string enclosure_warning(const EnclosedLuminaire& e) {
    std::string text = "luminaires[" + std::to_string(e.luminaire) + "] is enclosed by ";
    if (e.closed_shape) {
        text += "'" + e.enclosure.front() + "' (closed and opaque, with the camera outside)";
    } else {
        constexpr size_t kNamed = 6;
        text += "opaque surfaces all round it, with the camera outside (";
        for (size_t i = 0; i < e.enclosure.size() && i < kNamed; ++i)
            text += (i ? ", '" : "'") + e.enclosure[i] + "'";
        if (e.enclosure.size() > kNamed)
            text += " and " + std::to_string(e.enclosure.size() - kNamed) + " more";
        text += ")";
    }
    return text + ": no light gets out, so it is left out";
}

}  // namespace penumbra
