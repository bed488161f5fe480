// The only file that talks to Embree (STYLE.md rule 5). Planar surfaces and meshes are
// Embree triangles whose float hits are refined in double precision; spheres, discs, bands
// and luminaires are user geometries intersected in double precision by geometry/shapes.
#include "geometry/traceable_scene.h"

#include <embree3/rtcore.h>

#include <cassert>
#include <stdexcept>
#include <string>

#include "geometry/shapes.h"

namespace penumbra {

namespace {

// Embree hands our intersection callbacks its float copy of the ray; this context extension
// carries the original double-precision ray and the query flags alongside it.
struct QueryContext {
    RTCIntersectContext embree;
    const Ray* ray;
    RayQuery query;
};

// What a user geometry stands for: a surface or a luminaire.
struct UserGeometry {
    const Surface* surface = nullptr;
    const Emitter* luminaire = nullptr;
};

std::optional<double> user_intersect(const UserGeometry& g, const QueryContext& ctx, double tmin,
                                     double tmax) {
    if (g.luminaire) {
        if (ctx.query.ignore_luminaires) return std::nullopt;
        return intersect_emitter(*g.luminaire, *ctx.ray, tmin, tmax);
    }
    return intersect_analytic(*g.surface, *ctx.ray, tmin, tmax);
}

void user_bounds(const RTCBoundsFunctionArguments* args) {
    const auto* g = static_cast<const UserGeometry*>(args->geometryUserPtr);
    Vec3 lo, hi;
    if (g->luminaire) {
        lo = g->luminaire->center - Vec3(g->luminaire->radius);
        hi = g->luminaire->center + Vec3(g->luminaire->radius);
    } else {
        const Surface& s = *g->surface;
        if (s.kind == SurfaceKind::CylinderBand) {
            Vec3 top = s.center + s.frame.n * s.height;
            lo = min(s.center, top) - Vec3(s.radius);
            hi = max(s.center, top) + Vec3(s.radius);
        } else {
            lo = s.center - Vec3(s.radius);
            hi = s.center + Vec3(s.radius);
        }
    }
    // Pad by a little more than float rounding so the float box always contains the shape.
    double pad = 1e-6 * (max_abs_component(lo) + max_abs_component(hi)) + 1e-30;
    RTCBounds* b = args->bounds_o;
    b->lower_x = float(lo.x - pad);
    b->lower_y = float(lo.y - pad);
    b->lower_z = float(lo.z - pad);
    b->upper_x = float(hi.x + pad);
    b->upper_y = float(hi.y + pad);
    b->upper_z = float(hi.z + pad);
}

void user_intersect_cb(const RTCIntersectFunctionNArguments* args) {
    assert(args->N == 1);
    if (!args->valid[0]) return;
    const auto* g = static_cast<const UserGeometry*>(args->geometryUserPtr);
    const auto* ctx = reinterpret_cast<const QueryContext*>(args->context);
    RTCRayHit* rh = reinterpret_cast<RTCRayHit*>(args->rayhit);
    // Embree's float tfar may round above the caller's double limit.
    auto t = user_intersect(*g, *ctx, 0.0, std::min(double(rh->ray.tfar), ctx->ray->tmax));
    if (!t) return;
    rh->ray.tfar = float(*t);
    rh->hit.geomID = args->geomID;
    rh->hit.primID = args->primID;
    rh->hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rh->hit.u = rh->hit.v = 0;
    rh->hit.Ng_x = rh->hit.Ng_y = rh->hit.Ng_z = 0;
}

void user_occluded_cb(const RTCOccludedFunctionNArguments* args) {
    assert(args->N == 1);
    if (!args->valid[0]) return;
    const auto* g = static_cast<const UserGeometry*>(args->geometryUserPtr);
    const auto* ctx = reinterpret_cast<const QueryContext*>(args->context);
    RTCRay* ray = reinterpret_cast<RTCRay*>(args->ray);
    if (user_intersect(*g, *ctx, 0.0, std::min(double(ray->tfar), ctx->ray->tmax)))
        ray->tfar = -INFINITY;
}

// Embree calls this from inside its own code (and its build threads), where an exception
// must not pass: keep the first message, and the constructor reports it.
void embree_error(void* user, RTCError code, const char* message) {
    auto* first = static_cast<std::string*>(user);
    if (first->empty())
        *first = "Embree error " + std::to_string(int(code)) + ": " + (message ? message : "");
}

}  // namespace

struct TraceableScene::Accel {
    RTCDevice device = nullptr;
    RTCScene scene = nullptr;
    // geomID -> surface index (or -1 - luminaire index).
    std::vector<int> geometry_owner;
    std::vector<UserGeometry> user;  // stable storage for user pointers
    std::string error;               // the first error Embree reported
    ~Accel() {
        if (scene) rtcReleaseScene(scene);
        if (device) rtcReleaseDevice(device);
    }
};

std::pair<Vec3, Vec3> surface_bounds(const Surface& s) {
    Vec3 lo(INFINITY), hi(-INFINITY);
    auto grow = [&](Vec3 p) {
        lo = min(lo, p);
        hi = max(hi, p);
    };
    switch (s.kind) {
        case SurfaceKind::Polygon:
            for (Vec3 p : s.polygon) grow(p);
            break;
        case SurfaceKind::Mesh:
            for (Vec3 p : s.mesh_vertices) grow(p);
            break;
        case SurfaceKind::CylinderBand:
            grow(s.center - Vec3(s.radius));
            grow(s.center + Vec3(s.radius));
            grow(s.center + s.frame.n * s.height - Vec3(s.radius));
            grow(s.center + s.frame.n * s.height + Vec3(s.radius));
            break;
        default:  // spheres and discs: the ball of the radius about the centre
            grow(s.center - Vec3(s.radius));
            grow(s.center + Vec3(s.radius));
    }
    return {lo, hi};
}

TraceableScene::TraceableScene(const Scene& scene)
    : surfaces_(build_surfaces(scene)), materials_(scene.materials), accel_(new Accel) {
    for (const auto& l : scene.luminaires) luminaires_.push_back(make_emitter(l));

    Accel& a = *accel_;
    a.device = rtcNewDevice(nullptr);
    if (!a.device) throw std::runtime_error("could not create an Embree device");
    rtcSetDeviceErrorFunction(a.device, embree_error, &a.error);
    a.scene = rtcNewScene(a.device);
    rtcSetSceneBuildQuality(a.scene, RTC_BUILD_QUALITY_HIGH);
    rtcSetSceneFlags(a.scene, RTC_SCENE_FLAG_ROBUST);

    bmin_ = Vec3(INFINITY);
    bmax_ = Vec3(-INFINITY);
    auto grow = [&](Vec3 p) {
        bmin_ = min(bmin_, p);
        bmax_ = max(bmax_, p);
    };

    a.user.reserve(surfaces_.size() + luminaires_.size());
    auto add_user = [&](UserGeometry g, int owner) {
        a.user.push_back(g);
        RTCGeometry geom = rtcNewGeometry(a.device, RTC_GEOMETRY_TYPE_USER);
        rtcSetGeometryUserPrimitiveCount(geom, 1);
        rtcSetGeometryUserData(geom, &a.user.back());
        rtcSetGeometryBoundsFunction(geom, user_bounds, &a.user.back());
        rtcSetGeometryIntersectFunction(geom, user_intersect_cb);
        rtcSetGeometryOccludedFunction(geom, user_occluded_cb);
        rtcCommitGeometry(geom);
        unsigned id = rtcAttachGeometry(a.scene, geom);
        rtcReleaseGeometry(geom);
        if (a.geometry_owner.size() <= id) a.geometry_owner.resize(id + 1, -1);
        a.geometry_owner[id] = owner;
    };
    auto add_triangles = [&](const std::vector<Vec3>& verts,
                             const std::vector<std::array<int, 3>>& tris, int owner) {
        RTCGeometry geom = rtcNewGeometry(a.device, RTC_GEOMETRY_TYPE_TRIANGLE);
        auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
            geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), verts.size()));
        for (size_t i = 0; i < verts.size(); ++i) {
            vb[3 * i + 0] = float(verts[i].x);
            vb[3 * i + 1] = float(verts[i].y);
            vb[3 * i + 2] = float(verts[i].z);
        }
        auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
            geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), tris.size()));
        for (size_t i = 0; i < tris.size(); ++i)
            for (int k = 0; k < 3; ++k) ib[3 * i + size_t(k)] = unsigned(tris[i][size_t(k)]);
        rtcCommitGeometry(geom);
        unsigned id = rtcAttachGeometry(a.scene, geom);
        rtcReleaseGeometry(geom);
        if (a.geometry_owner.size() <= id) a.geometry_owner.resize(id + 1, -1);
        a.geometry_owner[id] = owner;
    };

    for (size_t i = 0; i < surfaces_.size(); ++i) {
        const Surface& s = surfaces_[i];
        switch (s.kind) {
            case SurfaceKind::Polygon: {
                std::vector<std::array<int, 3>> fan;
                for (int k = 0; k < polygon_triangle_count(s); ++k)
                    fan.push_back({0, k + 1, k + 2});
                add_triangles(s.polygon, fan, int(i));
                break;
            }
            case SurfaceKind::Mesh:
                add_triangles(s.mesh_vertices, s.mesh_triangles, int(i));
                break;
            default:
                add_user({&s, nullptr}, int(i));
        }
        if (auto [lo, hi] = surface_bounds(s); lo.x <= hi.x) {
            grow(lo);
            grow(hi);
        }
    }
    for (size_t i = 0; i < luminaires_.size(); ++i) {
        add_user({nullptr, &luminaires_[i]}, -1 - int(i));
        grow(luminaires_[i].center - Vec3(luminaires_[i].radius));
        grow(luminaires_[i].center + Vec3(luminaires_[i].radius));
    }
    if (!(bmin_.x <= bmax_.x)) bmin_ = bmax_ = Vec3(0.0);
    rtcCommitScene(a.scene);
    if (!a.error.empty()) throw std::runtime_error(a.error);
}

TraceableScene::~TraceableScene() = default;

namespace {

// Written in place, field by field: a ray built apart and copied in whole would be read back
// in 16-byte pieces from its separate 4-byte stores, which the processor cannot forward.
// Whether Embree takes the ray: it refuses (an assertion, in Debian's build) origins and
// directions past 1.8e18 in any coordinate, and NaNs. Such a ray, from a beam whose footprint
// a grazing hit has blown up, is a miss.
bool embree_takes(const Ray& r) {
    constexpr double kLarge = 1e18;
    for (Vec3 v : {r.origin, r.direction})
        if (!(std::abs(v.x) <= kLarge && std::abs(v.y) <= kLarge && std::abs(v.z) <= kLarge))
            return false;
    return r.tmax >= 0;
}

void to_embree(const Ray& r, RTCRay& e) {
    e.org_x = float(r.origin.x);
    e.org_y = float(r.origin.y);
    e.org_z = float(r.origin.z);
    e.tnear = 0.0f;
    e.dir_x = float(r.direction.x);
    e.dir_y = float(r.direction.y);
    e.dir_z = float(r.direction.z);
    e.time = 0.0f;
    e.tfar = std::isfinite(r.tmax) ? float(r.tmax) : INFINITY;
    e.mask = 0xFFFFFFFFu;
    e.id = 0;
    e.flags = 0;
}

}  // namespace

Hit TraceableScene::intersect(const Ray& ray, RayQuery q) const {
    if (log_) log_->rays.push_back({ray, q, false});
    if (!embree_takes(ray)) return Hit{};
    QueryContext ctx;
    rtcInitIntersectContext(&ctx.embree);
    ctx.ray = &ray;
    ctx.query = q;
    RTCRayHit rh;
    to_embree(ray, rh.ray);
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(accel_->scene, &ctx.embree, &rh);

    Hit hit;
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return hit;
    int owner = accel_->geometry_owner[rh.hit.geomID];
    if (owner < 0) {
        int li = -1 - owner;
        const Emitter& l = luminaires_[size_t(li)];
        auto t = intersect_emitter(l, ray, 0.0, ray.tmax);
        hit.t = t ? *t : double(rh.ray.tfar);
        hit.p = ray.at(hit.t);
        hit.ng = hit.ns = emitter_normal(l, hit.p);
        hit.luminaire = li;
        return hit;
    }
    const Surface& s = surfaces_[size_t(owner)];
    double t = double(rh.ray.tfar);
    int prim = int(rh.hit.primID);
    if (s.kind == SurfaceKind::Polygon || s.kind == SurfaceKind::Mesh) {
        // Refine Embree's float t against the triangle's plane in double precision.
        Vec3 n = surface_normal(s, ray.origin, prim);
        Vec3 v0 = s.kind == SurfaceKind::Polygon
                      ? s.polygon[0]
                      : s.mesh_vertices[size_t(s.mesh_triangles[size_t(prim)][0])];
        double dn = dot(ray.direction, n);
        if (dn != 0) {
            double tp = dot(v0 - ray.origin, n) / dn;
            if (tp > 0 && std::abs(tp - t) <= 1e-3 * (t + offset_scale(ray.origin))) t = tp;
        }
    } else if (auto tt = intersect_analytic(s, ray, 0.0, ray.tmax)) {
        t = *tt;
    }
    hit.surface = owner;
    complete_hit(s, ray, t, prim, hit);
    return hit;
}

bool TraceableScene::occluded(const Ray& ray, RayQuery q) const {
    if (log_) log_->rays.push_back({ray, q, true});
    if (!embree_takes(ray)) return false;
    QueryContext ctx;
    rtcInitIntersectContext(&ctx.embree);
    ctx.ray = &ray;
    ctx.query = q;
    RTCRay r;
    to_embree(ray, r);
    rtcOccluded1(accel_->scene, &ctx.embree, &r);
    return r.tfar < 0;
}

size_t TraceableScene::cast_raw(const RayLog& log) const {
    size_t hits = 0;
    for (const RayLog::Entry& e : log.rays) {
        if (!embree_takes(e.ray)) continue;
        QueryContext ctx;
        rtcInitIntersectContext(&ctx.embree);
        ctx.ray = &e.ray;
        ctx.query = e.query;
        if (e.any_hit) {
            RTCRay r;
            to_embree(e.ray, r);
            rtcOccluded1(accel_->scene, &ctx.embree, &r);
            hits += r.tfar < 0;
        } else {
            RTCRayHit rh;
            to_embree(e.ray, rh.ray);
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
            rtcIntersect1(accel_->scene, &ctx.embree, &rh);
            hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
        }
    }
    return hits;
}

double TraceableScene::offset_scale(Vec3 p) const {
    // Float rounding in Embree is relative to the coordinates' magnitude; 2^-15 of it is far
    // above that error and far below any feature a scene file would model.
    return 0x1.0p-15 * std::max(max_abs_component(p), 1e-3 * extent()) + 1e-300;
}

Ray TraceableScene::spawn_ray(const Hit& h, Vec3 dir) const {
    Vec3 n = dot(dir, h.ng) >= 0 ? h.ng : -h.ng;
    Ray r;
    r.origin = h.p + n * offset_scale(h.p);
    r.direction = dir;
    r.tmax = INFINITY;
    return r;
}

Ray TraceableScene::spawn_segment(const Hit& h, Vec3 target) const {
    Vec3 d = target - h.p;
    Ray r = spawn_ray(h, normalize(d));
    double dist = length(target - r.origin);
    // Stop short of the target by more than the target's own rounding, so the surface the
    // segment aims at (a luminaire, a receiver) never counts as its own occluder.
    r.tmax = dist - std::max(2 * offset_scale(target), 1e-7 * dist);
    return r;
}

}  // namespace penumbra
