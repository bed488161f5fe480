#include "lightpass/light_pass.h"

#include <atomic>
#include <chrono>
#include <mutex>

#include "core/parallel.h"
#include "core/rng.h"
#include "lightpass/differentials.h"
#include "lightpass/pencil.h"
#include "optics/bsdf.h"

namespace penumbra {

namespace {

struct Grid {
    int nu = 1, nv = 1;
    int64_t cells() const { return int64_t(nu) * nv; }
};

// Equal-solid-angle cells: v spans phi's 2 pi and u spans z's 2, so twice as many columns as
// rows keeps cells roughly square at the equator.
Grid grid_for(int64_t pencils) {
    Grid g;
    g.nu = std::max(1, int(std::lround(std::sqrt(double(pencils) / 2))));
    g.nv = 2 * g.nu;
    return g;
}

// What one row of cells counted; rows are summed in order afterwards.
struct Tally {
    RayCounts rays;
    std::vector<uint64_t> by_surface;
    uint64_t shadow_splats = 0, caustic_splats = 0, diffuse_splats = 0;
    uint64_t edge_events = 0, convergence_events = 0;
    Rgb caustic_power{0.0}, diffuse_power{0.0};
};

// A pencil in flight after its first hit: the axial ray, its paraxial differentials, and
// (for light from the luminaire through specular surfaces) the confusion pair.
struct Beam {
    Ray ray;
    RayDifferentials pencil;     // light pencils: full cell extent; diffuse rays: 1 sigma
    RayDifferentials confusion;  // 1 sigma of the luminaire's disc, from the first specular hit
    bool has_confusion = false;
    bool from_diffuse = false;   // shot by interreflection (footprint already 1 sigma)
    Rgb power{0.0};
    int specular = 0;  // specular events so far
    int bounce = 0;    // diffuse reflections so far
};

// Two unit vectors across direction d.
std::array<Vec3, 2> across(Vec3 d) {
    Frame f(d);
    return {f.s, f.t};
}

// Area of the wavefront's cross-section (offsets projected across the ray) after travelling t.
double cross_section(const RayDifferentials& r, Vec3 d, double t) {
    Vec3 a = r.dp[0] + r.dd[0] * t, b = r.dp[1] + r.dd[1] * t;
    a = a - d * dot(a, d);
    b = b - d * dot(b, d);
    return length(cross(a, b));
}

class Worker {
public:
    Worker(const TraceableScene& scene, const SidedMaps& sides, const LightPassTargets& targets,
           const LightPassSettings& settings, size_t light_index, Grid grid, double diffuse_rays)
        : scene_(scene),
          sides_(sides),
          settings_(settings),
          light_(scene.luminaires()[light_index]),
          light_index_(light_index),
          grid_(grid),
          cell_power_(light_.power / double(grid.cells())),
          diffuse_rays_(std::max(1.0, diffuse_rays)) {
        bool ratio = settings.form == ShadowForm::Ratio;
        occluded_ = targets.occluded[ratio ? light_index : 0];
        unoccluded_ = ratio ? targets.unoccluded[light_index] : nullptr;
        indirect_ = targets.indirect ? targets.indirect : occluded_;
    }

    void trace_cell(int i, int j, Tally& tally) const {
        Rng rng(settings_.seed, 0x6c69676874ULL + light_index_,
                uint64_t(i) * uint64_t(grid_.nv) + uint64_t(j));
        Vec2 jitter = settings_.jitter ? rng.uniform2() : Vec2(0.5, 0.5);
        double cu = 1.0 / grid_.nu, cv = 1.0 / grid_.nv;
        Pencil pencil = make_pencil((i + jitter.x) * cu, (j + jitter.y) * cv, cu, cv);

        Ray ray{light_.center, pencil.axis, INFINITY};
        Hit hit = scene_.intersect(ray, kQuery);
        ++tally.rays.light;
        if (!hit.hit_surface()) return;
        shadow_line(pencil, hit, tally);

        const Material& m = scene_.material_of(hit.surface);
        if (m.type == MaterialType::Diffuse) {
            // The direct light here is the eye pass's analytic term; what it reflects is not.
            if (settings_.bounces > 0) {
                Side side = arrival_side(pencil.axis, hit.ng);
                Vec3 n = side == kFront ? hit.ng : -hit.ng;
                double k = settings_.footprint_sigma;
                FootprintPair origin{footprint_on_plane(pencil.axis, pencil.du * k, hit.t, n),
                                     footprint_on_plane(pencil.axis, pencil.dv * k, hit.t, n)};
                shoot_diffuse(hit, n, origin, cell_power_, m.reflectance, 1, i, j, rng, tally);
            }
            return;
        }
        if (!settings_.caustics) return;
        Beam beam;
        beam.ray = ray;
        beam.power = cell_power_;
        beam.pencil.dd = {pencil.du, pencil.dv};
        beam.pencil = transfer(beam.pencil, ray.direction, hit.t, hit.ng);
        check_paraxials(pencil, hit, tally);
        if (settings_.confusion) {
            // Seen from the first specular hit the luminaire spans asin(R / distance): rays
            // from all of it meet here and leave in a cone (ALGORITHM.md 3.6).
            double d = length(hit.p - light_.center);
            double sin_b = std::min(1.0, light_.radius / d);
            double sigma = 0.5 * sin_b / std::sqrt(std::max(1e-300, 1 - sin_b * sin_b));
            auto e = across(ray.direction);
            beam.confusion.dd = {e[0] * sigma, e[1] * sigma};
            beam.has_confusion = true;
        }
        scatter_specular(beam, hit, rng, tally);
    }

private:
    static constexpr RayQuery kQuery{true};

    // The line continues through the first surface; each further crossing on a side with a
    // map receives the cell's power negated.
    void shadow_line(const Pencil& pencil, Hit hit, Tally& tally) const {
        Vec3 apex = hit.p;  // the last crossing before the receiver (ALGORITHM.md 3.8)
        if (unoccluded_) shadow_deposit(*unoccluded_, hit, pencil, apex, false, tally);
        Ray ray;
        for (int crossing = 1; crossing < settings_.max_crossings; ++crossing) {
            ray = scene_.spawn_ray(hit, pencil.axis);
            hit = scene_.intersect(ray, kQuery);
            ++tally.rays.shadow;
            if (!hit.hit_surface()) return;
            ++tally.by_surface[size_t(hit.surface)];
            if (shadow_deposit(*occluded_, hit, pencil, apex, true, tally) && unoccluded_)
                shadow_deposit(*unoccluded_, hit, pencil, apex, false, tally);
            apex = hit.p;
        }
    }

    bool shadow_deposit(IlluminationMaps& maps, const Hit& hit, const Pencil& pencil, Vec3 apex,
                        bool occluded_line, Tally& tally) const {
        Side side = arrival_side(pencil.axis, hit.ng);
        int map = sides_.map_index(hit.surface, side);
        if (map < 0) return false;
        Vec3 n = side == kFront ? hit.ng : -hit.ng;
        double t = length(hit.p - light_.center);
        double k = settings_.footprint_sigma;
        FootprintPair fp{footprint_on_plane(pencil.axis, pencil.du * k, t, n),
                         footprint_on_plane(pencil.axis, pencil.dv * k, t, n)};
        if (occluded_line && settings_.confusion) {
            double to_apex = length(apex - light_.center);
            double sin_beta = std::min(1.0, light_.radius / std::max(to_apex, light_.radius));
            FootprintPair conf =
                confusion_footprint(pencil.axis, n, length(hit.p - apex), sin_beta);
            if (conf.area() > fp.area()) fp = conf;
        }
        bool negate = occluded_line && settings_.form == ShadowForm::Negative;
        splat(maps, map, hit, negate ? -cell_power_ : cell_power_, fp);
        ++tally.shadow_splats;
        return true;
    }

    void splat(IlluminationMaps& maps, int map, const Hit& hit, Rgb power,
               const FootprintPair& fp) const {
        Splat s;
        s.surface = map;
        s.prim = hit.prim;
        s.p = hit.p;
        s.power = power;
        s.a = fp.a;
        s.b = fp.b;
        maps.splat(s, settings_.kernel);
    }

    // The exact paraxial rays from the centre: if either meets a different surface than the
    // axial ray (or nothing), the pencil straddles an edge: an illumination event.
    void check_paraxials(const Pencil& pencil, const Hit& axial, Tally& tally) const {
        for (Vec3 e : {pencil.du, pencil.dv}) {
            Hit h = scene_.intersect(Ray{light_.center, normalize(pencil.axis + e), INFINITY}, kQuery);
            ++tally.rays.light;
            if (h.surface != axial.surface) {
                ++tally.edge_events;
                return;
            }
        }
    }

    // Follows a beam that has just hit a specular surface.
    void scatter_specular(const Beam& beam, const Hit& hit, Rng& rng, Tally& tally) const {
        if (beam.specular >= settings_.max_specular) return;
        const Surface& surf = scene_.surface(hit.surface);
        const Material& m = scene_.material_of(hit.surface);
        Vec3 d = beam.ray.direction;
        double sign = dot(hit.ng, d) < 0 ? 1.0 : -1.0;
        Vec3 n = hit.ng * sign;
        auto branch = [&](Vec3 dir, Rgb weight, bool refracted, double eta) {
            Beam child = beam;
            child.power = beam.power * weight;
            if (max_component(child.power) < settings_.min_weight * max_component(cell_power_))
                return;
            child.specular = beam.specular + 1;
            if (refracted) {
                child.pencil = refract_differentials(beam.pencil, d, n, eta, dir, surf, sign);
                child.confusion = refract_differentials(beam.confusion, d, n, eta, dir, surf, sign);
            } else {
                child.pencil = reflect_differentials(beam.pencil, d, n, surf, sign);
                child.confusion = reflect_differentials(beam.confusion, d, n, surf, sign);
            }
            child.ray = scene_.spawn_ray(hit, dir);
            advance(child, rng, tally);
        };
        if (m.type == MaterialType::Mirror) {
            branch(reflect(d, n), m.reflectance, false, 1);
        } else if (m.type == MaterialType::Dielectric) {
            DielectricSplit split = split_dielectric(m, d, hit.ng);
            double eta = sign > 0 ? 1.0 / m.ior : m.ior;
            branch(split.reflected.direction, split.reflected.weight, false, 1);
            if (split.transmitted)
                branch(split.transmitted->direction, split.transmitted->weight, true, eta);
        }
    }

    // Traces a beam's next segment and acts on what it meets.
    void advance(Beam& beam, Rng& rng, Tally& tally) const {
        Hit hit = scene_.intersect(beam.ray, kQuery);
        ++(beam.from_diffuse ? tally.rays.diffuse : tally.rays.caustic);
        if (!hit.hit_surface()) return;
        Vec3 d = beam.ray.direction;
        double before = cross_section(beam.pencil, d, 0);
        double after = cross_section(beam.pencil, d, hit.t);
        beam.pencil = transfer(beam.pencil, d, hit.t, hit.ng);
        if (beam.has_confusion) beam.confusion = transfer(beam.confusion, d, hit.t, hit.ng);
        const Material& m = scene_.material_of(hit.surface);
        if (m.type != MaterialType::Diffuse) {
            scatter_specular(beam, hit, rng, tally);
            return;
        }
        if (!beam.from_diffuse && after < 0.999 * before) ++tally.convergence_events;
        Side side = arrival_side(d, hit.ng);
        int map = sides_.map_index(hit.surface, side);
        Vec3 nn = side == kFront ? hit.ng : -hit.ng;
        FootprintPair fp;
        if (beam.from_diffuse) {
            // The spread of the emitting patch and the ray's cone, convolved.
            fp = combine_footprints({beam.pencil.dp[0], beam.pencil.dp[1]},
                                    {beam.confusion.dp[0], beam.confusion.dp[1]}, nn);
        } else {
            double k = settings_.footprint_sigma;
            fp = {beam.pencil.dp[0] * k, beam.pencil.dp[1] * k};
            if (beam.has_confusion) {
                FootprintPair conf{beam.confusion.dp[0], beam.confusion.dp[1]};
                if (conf.area() > fp.area()) fp = conf;
            }
        }
        if (map >= 0) {
            splat(*indirect_, map, hit, beam.power, fp);
            if (beam.from_diffuse) {
                ++tally.diffuse_splats;
                tally.diffuse_power += beam.power;
            } else {
                ++tally.caustic_splats;
                tally.caustic_power += beam.power;
            }
        }
        if (beam.bounce < settings_.bounces)
            shoot_diffuse(hit, nn, fp, beam.power, m.reflectance, beam.bounce + 1, -1, -1, rng,
                          tally);
    }

    // Interreflection: a cosine-distributed ray carrying the reflected power. Its kernel
    // convolves two spreads, both widened to hold `diffuse_overlap` neighbours (density
    // estimation): the patch it leaves (the footprint `origin` of the light that arrived),
    // which bounds kernels near corners and contacts, and the solid angle it stands for,
    // pi / (N cos theta) for N rays of this luminaire's diffuse shooting, which sets them far
    // away.
    void shoot_diffuse(const Hit& hit, Vec3 n, const FootprintPair& origin, Rgb incoming,
                       Rgb rho, int bounce, int i, int j, Rng& rng, Tally& tally) const {
        Rgb power = incoming * rho;
        if (max_component(power) <= 0) return;
        if (bounce > 1) {
            // Russian roulette on the reflectance: survivors carry power / q.
            double q = std::min(1.0, max_component(rho));
            if (rng.uniform() >= q) return;
            power = power / q;
        }
        Vec2 u = rng.uniform2();
        if (i >= 0) {
            // First bounce: stratify over 8 x 8 blocks of neighbouring cells, each cell a
            // stratum of the hemisphere (scrambled per block so strata do not line up).
            uint64_t block = mix64(uint64_t(i / 8) * 0x9e3779b97f4a7c15ULL + uint64_t(j / 8));
            int stratum = int((uint64_t((i % 8) * 8 + (j % 8)) + block) % 64);
            u = Vec2((stratum % 8 + u.x) / 8, (stratum / 8 + u.y) / 8);
        }
        Vec3 dir = sample_cosine_hemisphere(n, u);
        double cos = std::max(dot(dir, n), 0.05);
        double omega = kPi / (diffuse_rays_ * cos);
        double widen = std::sqrt(settings_.diffuse_overlap / (2 * kPi));
        double sigma = widen * std::sqrt(omega);
        auto e = across(dir);
        Beam beam;
        beam.ray = scene_.spawn_ray(hit, dir);
        // The origin's spread is carried with no direction offset: it is moved along the ray
        // and laid on the receiver's plane like any paraxial offset.
        beam.pencil.dp = {origin.a * widen, origin.b * widen};
        beam.confusion.dd = {e[0] * sigma, e[1] * sigma};
        beam.has_confusion = true;
        beam.from_diffuse = true;
        beam.power = power;
        beam.bounce = bounce;
        advance(beam, rng, tally);
    }

    const TraceableScene& scene_;
    const SidedMaps& sides_;
    const LightPassSettings& settings_;
    const SphereLuminaire& light_;
    size_t light_index_;
    Grid grid_;
    Rgb cell_power_;
    double diffuse_rays_;
    IlluminationMaps* occluded_ = nullptr;
    IlluminationMaps* unoccluded_ = nullptr;
    IlluminationMaps* indirect_ = nullptr;
};

}  // namespace

LightPassResult run_light_pass(const TraceableScene& scene, const SidedMaps& sides,
                               const LightPassTargets& targets, const LightPassSettings& settings,
                               const ProgressFn& progress) {
    auto t0 = std::chrono::steady_clock::now();
    LightPassResult out;
    out.shadow_rays_by_surface.assign(scene.surfaces().size(), 0);
    Grid grid = grid_for(settings.light_rays);
    const auto& lights = scene.luminaires();
    const int64_t rows_total = int64_t(grid.nu) * int64_t(lights.size());
    std::atomic<int64_t> rows_done{0};
    std::mutex progress_mutex;

    for (size_t li = 0; li < lights.size(); ++li) {
        // A coarse look at what the luminaire sees, to size the interreflection kernels.
        Grid coarse{32, 64};
        int diffuse_hits = 0;
        for (int i = 0; i < coarse.nu; ++i)
            for (int j = 0; j < coarse.nv; ++j) {
                Vec3 d = sphere_direction((i + 0.5) / coarse.nu, (j + 0.5) / coarse.nv);
                Hit h = scene.intersect(Ray{lights[li].center, d, INFINITY}, RayQuery{true});
                ++out.rays.feeler;
                if (h.hit_surface() && scene.material_of(h.surface).type == MaterialType::Diffuse)
                    ++diffuse_hits;
            }
        double diffuse_rays = double(grid.cells()) * diffuse_hits / double(coarse.cells());
        Worker worker(scene, sides, targets, settings, li, grid, diffuse_rays);

        std::vector<Tally> rows(size_t(grid.nu));
        parallel_for(size_t(grid.nu), settings.threads, [&](size_t i) {
            Tally& t = rows[i];
            t.by_surface.assign(scene.surfaces().size(), 0);
            for (int j = 0; j < grid.nv; ++j) worker.trace_cell(int(i), j, t);
            int64_t done = ++rows_done;
            if (progress && (done % 16 == 0 || done == rows_total)) {
                std::lock_guard<std::mutex> lock(progress_mutex);
                progress("light pass", double(done) / double(rows_total));
            }
        });
        for (const Tally& t : rows) {
            out.rays += t.rays;
            out.shadow_splats += t.shadow_splats;
            out.caustic_splats += t.caustic_splats;
            out.diffuse_splats += t.diffuse_splats;
            out.edge_events += t.edge_events;
            out.convergence_events += t.convergence_events;
            out.caustic_power += t.caustic_power;
            out.diffuse_power += t.diffuse_power;
            for (size_t s = 0; s < t.by_surface.size(); ++s)
                out.shadow_rays_by_surface[s] += t.by_surface[s];
        }
        out.cells += grid.cells();
    }
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

}  // namespace penumbra
