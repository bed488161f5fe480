// The traceable scene: surfaces, luminaires and materials with an acceleration structure
// (Embree, hidden in traceable_scene.cpp). Everything that casts rays goes through here.
#pragma once

#include <memory>
#include <utility>
#include <vector>

#include "geometry/emitter.h"
#include "geometry/surface.h"
#include "scene/scene.h"

namespace penumbra {

struct RayQuery {
    // Light-pass rays start at a luminaire's centre and must not see that luminaire (or any
    // luminaire: the method assumes light is not scattered by luminaires, ALGORITHM.md 2).
    bool ignore_luminaires = false;
};

// The rays a pass casts, kept for the benchmarks that compare a pass with Embree casting the
// same rays alone (bench/passes_bench.cpp).
struct RayLog {
    struct Entry {
        Ray ray;
        RayQuery query;
        bool any_hit = false;  // occluded() rather than intersect()
    };
    std::vector<Entry> rays;
};

// An axis-aligned box holding the surface: its corners, low and high.
std::pair<Vec3, Vec3> surface_bounds(const Surface& s);

class TraceableScene {
  public:
    explicit TraceableScene(const Scene& scene);
    ~TraceableScene();
    TraceableScene(const TraceableScene&) = delete;
    TraceableScene& operator=(const TraceableScene&) = delete;

    // Closest hit with t in (0, ray.tmax); `hit_anything()` is false on a miss.
    Hit intersect(const Ray& ray, RayQuery q = {}) const;
    // Any hit with t in (0, ray.tmax).
    bool occluded(const Ray& ray, RayQuery q = {}) const;

    // Benchmarks only, and only with one thread casting: while a log is set, every ray cast
    // through intersect() and occluded() is appended to it. nullptr stops it.
    void set_ray_log(RayLog* log) const { log_ = log; }
    // Casts the logged rays through Embree (the shapes' own intersection routines included)
    // and nothing else: no hit record, no normals. Returns the number of rays that hit.
    size_t cast_raw(const RayLog& log) const;

    // A ray leaving hit point `h` in direction `dir`, its origin nudged off the surface to the
    // side `dir` points to, by an amount relative to the coordinates' magnitude so that it is
    // robust at any scene scale.
    Ray spawn_ray(const Hit& h, Vec3 dir) const;
    // A segment from `h` towards `target`, stopping just short of it.
    Ray spawn_segment(const Hit& h, Vec3 target) const;
    double offset_scale(Vec3 p) const;

    const std::vector<Surface>& surfaces() const { return surfaces_; }
    const Surface& surface(int i) const { return surfaces_[size_t(i)]; }
    const Material& material_of(int surface) const {
        return materials_[size_t(surfaces_[size_t(surface)].material)];
    }
    const std::vector<Material>& materials() const { return materials_; }
    const std::vector<Emitter>& luminaires() const { return luminaires_; }
    // Marks luminaire `i` sealed (Emitter::sealed); render/enclosure.h decides which are.
    void set_sealed(size_t i) { luminaires_[i].sealed = true; }
    Vec3 bounds_min() const { return bmin_; }
    Vec3 bounds_max() const { return bmax_; }
    double extent() const { return length(bmax_ - bmin_); }

  private:
    struct Accel;
    std::vector<Surface> surfaces_;
    std::vector<Material> materials_;
    std::vector<Emitter> luminaires_;
    Vec3 bmin_, bmax_;
    std::unique_ptr<Accel> accel_;
    mutable RayLog* log_ = nullptr;
};

}  // namespace penumbra
