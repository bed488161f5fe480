#include "reference/bdpt.h"

#include <algorithm>

#include "geometry/shapes.h"
#include "optics/bsdf.h"
#include "optics/light_sampling.h"
#include "optics/luminaire.h"

namespace penumbra {

namespace bdpt {

Context::Context(const TraceableScene& s, const Camera& cam) : scene(s), camera(cam) {
    double tan_half = std::tan(0.5 * cam.fov_degrees * kPi / 180);
    film_area = 4 * tan_half * tan_half * double(cam.width) / double(cam.height);
    double total = 0;
    for (const Emitter& l : s.luminaires()) {
        total += max_component(l.power);
        cdf_.push_back(total);
        radiance_.push_back(luminaire_radiance(l));
    }
    for (size_t i = 0; i < cdf_.size(); ++i) {
        probability_.push_back((cdf_[i] - (i ? cdf_[i - 1] : 0)) / total);
        cdf_[i] /= total;
    }
}

double Context::camera_pdf(Vec3 w) const {
    double cos = dot(w, camera.forward());
    if (cos <= 0) return 0;
    double px, py;
    if (!camera.project(camera.origin() + w, px, py)) return 0;
    if (px < 0 || py < 0 || px >= camera.width() || py >= camera.height()) return 0;
    return 1 / (film_area * cos * cos * cos);
}

int Context::choose_luminaire(double u) const {
    auto it = std::upper_bound(cdf_.begin(), cdf_.end(), u);
    return int(std::min<ptrdiff_t>(it - cdf_.begin(), ptrdiff_t(cdf_.size()) - 1));
}

Vertex camera_vertex(const Context& c) {
    Vertex v;
    v.kind = VertexKind::Camera;
    v.hit.p = c.camera.origin();
    v.hit.ng = c.camera.forward();
    v.pdf_fwd = 1;
    return v;
}

Vertex light_vertex(const Context& c, int l, Vec3 p, Vec3 n, Rgb beta) {
    Vertex v;
    v.kind = VertexKind::Light;
    v.hit.p = p;
    v.hit.ng = v.hit.ns = n;
    v.hit.luminaire = l;
    v.luminaire = l;
    v.beta = beta;
    v.pdf_fwd = c.luminaire_probability(l) * emission_pdf_area(c.scene.luminaires()[size_t(l)]);
    return v;
}

Vertex surface_vertex(const Context& c, const Hit& hit, Rgb beta) {
    Vertex v;
    v.kind = VertexKind::Surface;
    v.hit = hit;
    v.material = &c.scene.material_of(hit.surface);
    v.delta = v.material->type != MaterialType::Diffuse;
    v.beta = beta;
    return v;
}

namespace {

// Solid-angle density with which vertex v, reached from `from` (nothing at an endpoint),
// samples direction w. Never asked of a delta vertex.
double pdf_direction(const Context& c, const Vertex& v, const Vertex* from, Vec3 w) {
    switch (v.kind) {
        case VertexKind::Camera:
            return c.camera_pdf(w);
        case VertexKind::Light:
            return emission_pdf_direction(c.scene.luminaires()[size_t(v.luminaire)], v.hit.ng, w);
        case VertexKind::Surface: {
            // Two-sided Lambertian: reflection to the side the path arrived on.
            Vec3 n = dot(v.hit.ng, from->p() - v.p()) >= 0 ? v.hit.ng : -v.hit.ng;
            return std::max(0.0, dot(n, w)) * kInvPi;
        }
    }
    return 0;
}

// A solid-angle density at v towards u, as an area density at u.
double to_area(double pdf_dir, const Vertex& v, const Vertex& u) {
    Vec3 d = u.p() - v.p();
    double d2 = length_squared(d);
    double cos_u = u.kind == VertexKind::Camera ? 1 : std::abs(dot(u.hit.ng, d)) / std::sqrt(d2);
    return pdf_dir * cos_u / d2;
}

double area_pdf(const Context& c, const Vertex& v, const Vertex* from, const Vertex& u) {
    return to_area(pdf_direction(c, v, from, normalize(u.p() - v.p())), v, u);
}

// The diffuse BSDF value at v for light between `from` and direction w (0 across the surface).
Rgb eval_bsdf(const Vertex& v, const Vertex& from, Vec3 w) {
    double a = dot(v.hit.ng, from.p() - v.p()), b = dot(v.hit.ng, w);
    if (a * b <= 0) return Rgb(0.0);
    return v.material->reflectance * kInvPi;
}

}  // namespace

void extend(const Context& c, std::vector<Vertex>& path, Vertex v) {
    const Vertex& at = path.back();
    const Vertex* before = path.size() >= 2 ? &path[path.size() - 2] : nullptr;
    if (at.delta) {
        // A delta BSDF picks its one direction with probability 1 per unit solid angle
        // (Veach 10.3.5): the delta itself cancels between strategies, the geometry does not.
        v.pdf_fwd = to_area(1, at, v);
        if (before && before->kind != VertexKind::Camera)
            path[path.size() - 2].pdf_rev = to_area(1, at, *before);
    } else {
        v.pdf_fwd = area_pdf(c, at, before, v);
        if (before && before->kind != VertexKind::Camera)
            path[path.size() - 2].pdf_rev = area_pdf(c, at, &v, *before);
    }
    // A luminaire ends a camera subpath; the density of its emission towards `at` is known.
    if (v.kind == VertexKind::Light) path.back().pdf_rev = area_pdf(c, v, nullptr, path.back());
    path.push_back(v);
}

double mis_weight(const Context& c, const Vertex* light, int s, const Vertex* eye, int t,
                  BdptStrategies set) {
    const int k = s + t - 1;  // vertices x_0 (luminaire) .. x_k (camera)
    thread_local std::vector<double> pl, pe;
    thread_local std::vector<char> delta;
    pl.assign(size_t(k + 1), 0);
    pe.assign(size_t(k + 1), 0);
    delta.assign(size_t(k + 1), 0);
    auto x = [&](int i) -> const Vertex& { return i < s ? light[i] : eye[k - i]; };
    for (int i = 0; i <= k; ++i) {
        pl[size_t(i)] = i < s ? x(i).pdf_fwd : x(i).pdf_rev;
        pe[size_t(i)] = i < s ? x(i).pdf_rev : x(i).pdf_fwd;
        delta[size_t(i)] = x(i).delta;
    }
    if (s >= 1) {  // the connection x_{s-1} -- x_s changes four densities
        const Vertex& a = x(s - 1);
        const Vertex& b = x(s);
        const Vertex* a_from = s >= 2 ? &x(s - 2) : nullptr;
        const Vertex* b_from = s + 1 <= k ? &x(s + 1) : nullptr;
        pe[size_t(s - 1)] = area_pdf(c, b, b_from, a);
        if (s >= 2) pe[size_t(s - 2)] = area_pdf(c, a, &b, x(s - 2));
        pl[size_t(s)] = area_pdf(c, a, a_from, b);
        if (b_from && s + 1 < k) pl[size_t(s + 1)] = area_pdf(c, b, &a, *b_from);
    }
    pe[size_t(k)] = 1;  // the pinhole
    const Vertex& x0 = x(0);
    const Emitter& lum = c.scene.luminaires()[size_t(x0.luminaire)];
    double origin = c.luminaire_probability(x0.luminaire) * emission_pdf_area(lum);
    double connect = c.luminaire_probability(x0.luminaire) *
                     connection_pdf_area(lum, x(1).p(), x0.p(), x0.hit.ng);

    auto in_set = [&](int j) {
        switch (set) {
            case BdptStrategies::All:
                return true;
            case BdptStrategies::CameraOnly:
                return j <= 1 && j < k;
            case BdptStrategies::LightOnly:
                return j == k;
        }
        return false;
    };
    auto feasible = [&](int j) {
        if (!in_set(j)) return false;
        if (j == 0) return pe[0] > 0;
        if (delta[size_t(j - 1)] || delta[size_t(j)]) return false;
        return j != 1 || connect > 0;
    };
    // Density of strategy j: x_0 .. x_{j-1} from the light, x_j .. x_k from the camera.
    thread_local std::vector<double> p;
    p.assign(size_t(k + 1), 0);
    double largest = 0;
    for (int j = 0; j <= k; ++j) {
        if (!feasible(j)) continue;
        double v = j == 0 ? pe[0] : (j == 1 ? connect : origin);
        for (int i = 1; i < j; ++i) v *= pl[size_t(i)];
        for (int i = std::max(j, 1); i <= k; ++i) v *= pe[size_t(i)];
        p[size_t(j)] = v;
        largest = std::max(largest, v);
    }
    if (!feasible(s) || !(largest > 0) || !std::isfinite(largest)) return 0;
    double sum = 0;
    for (double v : p) sum += (v / largest) * (v / largest);
    double mine = p[size_t(s)] / largest;
    return mine * mine / sum;
}

}  // namespace bdpt

namespace {

using bdpt::Context;
using bdpt::Vertex;
using bdpt::VertexKind;

// Extends `path` by a random walk from `ray` until it leaves the scene, is absorbed, is
// rouletted or holds `max_vertices`. Camera subpaths (radiance) keep the luminaire they hit as
// their last vertex; light subpaths (importance) stop there.
void random_walk(const Context& c, std::vector<Vertex>& path, Ray ray, Rgb beta, bool radiance,
                 size_t max_vertices, Rng& rng, const BdptSettings& s, RayCounts& counts) {
    const double beta0 = max_component(beta);
    for (int events = 0;; ++events) {
        Hit hit = c.scene.intersect(ray);
        if (!radiance)
            ++counts.light;
        else
            ++(events == 0 ? counts.camera : counts.bounce);
        if (!hit.hit_anything()) return;
        if (hit.hit_luminaire()) {
            // The face the walk arrived at; a one-sided emitter's back is black and absorbs,
            // and no other strategy makes a light vertex there.
            const Emitter& e = c.scene.luminaires()[size_t(hit.luminaire)];
            Vec3 face = e.planar() && dot(hit.ng, ray.direction) > 0 ? -hit.ng : hit.ng;
            if (radiance && e.emits_toward(face))
                bdpt::extend(c, path, bdpt::light_vertex(c, hit.luminaire, hit.p, face, beta));
            return;
        }
        bdpt::extend(c, path, bdpt::surface_vertex(c, hit, beta));
        if (path.size() >= max_vertices) return;
        const Material& m = *path.back().material;
        Vec3 dir;
        switch (m.type) {
            case MaterialType::Diffuse: {
                Vec3 n = dot(hit.ng, ray.direction) < 0 ? hit.ng : -hit.ng;
                dir = sample_cosine_hemisphere(n, rng.uniform2());
                if (dot(dir, n) <= 0) return;
                beta *= m.reflectance;  // f cos / pdf = (rho / pi) cos / (cos / pi)
                break;
            }
            case MaterialType::Mirror:
            case MaterialType::Dielectric: {
                double u = m.type == MaterialType::Dielectric ? rng.uniform() : 0.0;
                SpecularBranch b = sample_specular(m, ray.direction, hit.ng, u);
                dir = b.direction;
                beta *= b.weight;
                // Radiance is not invariant across refraction: L / n^2 is.
                if (b.transmitted && radiance)
                    beta *= refraction_radiance_scale(m, ray.direction, hit.ng);
                break;
            }
        }
        if (events + 1 >= s.roulette_depth) {
            double q = std::min(0.95, max_component(beta) / beta0);
            if (rng.uniform() >= q) return;
            beta = beta / q;
        }
        ray = c.scene.spawn_ray(hit, dir);
    }
}

// Ray from `from` (a surface or the camera) towards the luminaire point `to`, stopping just
// before the luminaire (the path tracer's rule for its shadow rays).
Ray ray_to_luminaire(const Context& c, const Vertex& from, const Vertex& to) {
    Vec3 dir = normalize(to.p() - from.p());
    Ray r = from.kind == VertexKind::Camera ? Ray{from.p(), dir, INFINITY}
                                            : c.scene.spawn_ray(from.hit, dir);
    const Emitter& l = c.scene.luminaires()[size_t(to.luminaire)];
    auto t = intersect_emitter(l, r, 0.0, INFINITY);
    r.tmax = (t ? *t : length(to.p() - r.origin)) * (1 - 1e-7);
    return r;
}

// The unweighted, unoccluded contribution of joining light-side vertex a (reached from
// a_from; nothing for a luminaire point) to camera-side vertex b (reached from b_from). For b
// the camera it is what the pixel at film position (px, py) receives.
Rgb connect(const Context& c, const Vertex& a, const Vertex* a_from, const Vertex& b,
            const Vertex* b_from, double& px, double& py) {
    Vec3 d = b.p() - a.p();
    double d2 = length_squared(d);
    Vec3 w = d / std::sqrt(d2);
    Rgb fa = a.kind == VertexKind::Light ? Rgb(dot(a.hit.ng, w) > 0 ? 1.0 : 0.0)
                                         : bdpt::eval_bsdf(a, *a_from, w);
    double cos_a = std::abs(dot(a.hit.ng, w));
    if (b.kind == VertexKind::Camera) {
        double cos_cam = -dot(w, c.camera.forward());
        if (cos_cam <= 0 || !c.camera.project(a.p(), px, py)) return Rgb(0.0);
        if (px < 0 || py < 0 || px >= c.camera.width() || py >= c.camera.height()) return Rgb(0.0);
        // Importance of a pinhole whose film is sampled uniformly: 1 / (A cos^3) per unit
        // solid angle, times the solid angle cos_a / d^2 the vertex's area subtends.
        return a.beta * fa * (cos_a / (d2 * c.film_area * cos_cam * cos_cam * cos_cam));
    }
    Rgb fb = bdpt::eval_bsdf(b, *b_from, -w);
    double g = cos_a * std::abs(dot(b.hit.ng, w)) / d2;
    return a.beta * fa * fb * b.beta * g;
}

bool allowed(BdptStrategies set, int s, int t) {
    switch (set) {
        case BdptStrategies::All:
            return true;
        case BdptStrategies::CameraOnly:
            return t >= 2 && s <= 1;
        case BdptStrategies::LightOnly:
            return t == 1;
    }
    return false;
}

}  // namespace

Rgb bdpt_sample(const Context& c, double px, double py, Rng& rng, const BdptSettings& st,
                RayCounts& counts, std::vector<CameraSplat>& splats) {
    thread_local std::vector<Vertex> eye, light;
    eye.clear();
    light.clear();
    eye.push_back(bdpt::camera_vertex(c));
    random_walk(c, eye, c.camera.ray(px, py), Rgb(1.0), true, size_t(st.max_depth) + 2, rng, st,
                counts);
    const auto& luminaires = c.scene.luminaires();
    if (luminaires.empty()) return Rgb(0.0);
    {
        int l = c.choose_luminaire(rng.uniform());
        Vec2 u_point = rng.uniform2(), u_dir = rng.uniform2();
        EmissionSample e = sample_emission(luminaires[size_t(l)], u_point, u_dir);
        double p0 = c.luminaire_probability(l) * e.pdf_area;
        Rgb le = c.radiance(l) / p0;
        light.push_back(bdpt::light_vertex(c, l, e.point, e.normal, le));
        // Cosine-weighted emission: Le cos / pdf_direction (Le pi from one face).
        double cos_over_pdf = dot(e.normal, e.direction) / e.pdf_direction;
        random_walk(c, light, c.scene.spawn_ray(light[0].hit, e.direction), le * cos_over_pdf,
                    false, size_t(st.max_depth) + 1, rng, st, counts);
    }

    Rgb own(0.0);
    const int nt = int(eye.size()), ns = int(light.size());
    for (int t = 1; t <= nt; ++t) {
        const Vertex& b = eye[size_t(t - 1)];
        const Vertex* b_from = t >= 2 ? &eye[size_t(t - 2)] : nullptr;
        if (b.kind == VertexKind::Light) {  // s = 0: the camera subpath found a luminaire
            if (allowed(st.strategies, 0, t))
                own += b.beta * c.radiance(b.luminaire) *
                       bdpt::mis_weight(c, nullptr, 0, eye.data(), t, st.strategies);
            continue;
        }
        if (b.delta) continue;
        for (int s = 1; s <= ns && s + t - 2 <= st.max_depth; ++s) {
            if (!allowed(st.strategies, s, t)) continue;
            Vertex sampled;
            const Vertex* a;
            const Vertex* a_from = nullptr;
            if (s == 1) {  // a fresh point on a luminaire, seen from b
                int l = c.choose_luminaire(rng.uniform());
                Vec2 u = rng.uniform2();
                auto cs = sample_connection(luminaires[size_t(l)], b.p(), u);
                if (!cs) continue;
                double pa = c.luminaire_probability(l) * cs->pdf_area;
                if (!(pa > 0)) continue;
                sampled = bdpt::light_vertex(c, l, cs->point, cs->normal, c.radiance(l) / pa);
                a = &sampled;
            } else {
                a = &light[size_t(s - 1)];
                if (a->delta) continue;
                a_from = &light[size_t(s - 2)];
            }
            double fx = 0, fy = 0;
            Rgb v = connect(c, *a, a_from, b, b_from, fx, fy);
            if (!(max_component(v) > 0)) continue;
            Ray r = a->kind == VertexKind::Light ? ray_to_luminaire(c, b, *a)
                                                 : c.scene.spawn_segment(a->hit, b.p());
            ++counts.shadow;
            if (c.scene.occluded(r)) continue;
            v *= bdpt::mis_weight(c, s == 1 ? &sampled : light.data(), s, eye.data(), t,
                                  st.strategies);
            if (t == 1)
                splats.push_back({int(fx), int(fy), v});
            else
                own += v;
        }
    }
    return own;
}

}  // namespace penumbra
