#include "render/render.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <string_view>

#include "core/interrupt.h"
#include "core/parallel.h"
#include "eyepass/eye_pass.h"
#include "geometry/camera.h"
#include "geometry/traceable_scene.h"
#include "lightpass/light_pass.h"
#include "lightpass/spot_diagram.h"
#include "maps/sided_maps.h"
#include "reference/path_tracer.h"
#include "render/anti_aliasing.h"
#include "render/enclosure.h"
#include "render/limits.h"
#include "render/render_bdpt.h"

namespace penumbra {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

PassSettings pass_settings(const Scene& scene, const RenderSettings& settings, uint64_t stream,
                           const char* phase, size_t surfaces, const Deadline& deadline) {
    PassSettings p;
    p.width = scene.camera.width;
    p.height = scene.camera.height;
    p.spp = settings.effective_spp();
    // What is left of the render's time budget (at least one pass is always made).
    p.time_limit = deadline.timed() ? std::max(deadline.remaining(), 1e-9) : 0;
    p.threads = settings.threads;
    p.seed = settings.seed;
    p.stream = stream;
    p.phase = phase;
    p.surfaces = surfaces;
    return p;
}

// Pixels whose centre sees each surface first: the "pixels a surface covers" of the paper's
// headline figure, filled in by the first pass.
struct Coverage {
    std::vector<int> first_surface;
    explicit Coverage(const Camera& c) : first_surface(size_t(c.width) * size_t(c.height), -1) {}
    void count_into(RenderStats& stats, const TraceableScene& scene,
                    const std::vector<uint64_t>& shadow_rays) const {
        std::vector<uint64_t> pixels(scene.surfaces().size(), 0);
        for (int s : first_surface)
            if (s >= 0) ++pixels[size_t(s)];
        for (size_t i = 0; i < pixels.size(); ++i)
            stats.surfaces.push_back({scene.surface(int(i)).name, pixels[i], shadow_rays[i], 0});
    }
};

// Marks a result cut short by a stop request.
void note_interrupted(RenderStats& stats, const PassResult& r, int spp) {
    if (!r.interrupted) return;
    stats.complete = false;
    stats.warnings.push_back(
        "interrupted: the image has " + std::to_string(r.passes) + " of " + std::to_string(spp) +
        " passes" + (r.passes > 1 ? " (tiles not reached in the last have one fewer)" : ""));
}

RenderResult render_path(const Scene& scene, const TraceableScene& traceable,
                         const RenderSettings& settings, const ProgressFn& progress,
                         const Deadline& deadline) {
    PinholeCamera camera(scene.camera);
    PathSettings ps;
    ps.max_depth = settings.max_depth;
    PassSettings pass = pass_settings(scene, settings, 0x7061746875ULL, "path tracing",
                                      traceable.surfaces().size(), deadline);
    Coverage coverage(scene.camera);
    auto t0 = std::chrono::steady_clock::now();
    PassResult r = render_passes(
        pass,
        [&](int x, int y, int p, Rng& rng, SampleCounts& counts) {
            Vec2 j = rng.uniform2();
            if (p == 0) {
                Hit h = traceable.intersect(camera.ray(x + 0.5, y + 0.5));
                coverage.first_surface[size_t(y) * size_t(pass.width) + size_t(x)] = h.surface;
            }
            return trace_path(traceable, camera.ray(x + j.x, y + j.y), rng, ps, counts.rays,
                              counts.per_surface.data());
        },
        progress);
    RenderResult out;
    out.image = std::move(r.image);
    out.stats.method = "path";
    out.stats.rays = r.rays;
    out.stats.samples_per_pixel = r.passes;
    note_interrupted(out.stats, r, pass.spp);
    out.stats.add_phase("path tracing", seconds_since(t0));
    out.stats.add_figure("shadow_rays_per_pixel",
                         double(r.rays.shadow) / (double(pass.width) * pass.height));
    coverage.count_into(out.stats, traceable, r.per_surface);
    return out;
}

// Stratified film positions: pass k of n takes cell k of a ceil(sqrt(n))^2 grid.
Vec2 stratified(int pass, int spp, Vec2 jitter) {
    int side = std::max(1, int(std::ceil(std::sqrt(double(spp)))));
    int cell = pass % (side * side);
    return {(cell % side + jitter.x) / side, (cell / side + jitter.y) / side};
}

// The two-pass figures, in the order the statistics have always listed them.
void add_twopass_figures(RenderStats& stats, const LightPassResult& lp, const MapSets& maps,
                         const PassResult& eye, int pixels) {
    lp.counts.for_each_figure([&](const char* name, double v) { stats.add_figure(name, v); });
    MapSetTotals t = maps.totals();
    const LightPassCounts& c = lp.counts;
    stats.add_figure("splats", double(c.shadow_splats + c.caustic_splats + c.diffuse_splats));
    stats.add_figure("dropped_splats", double(t.dropped_splats));
    stats.add_figure("texel_updates", double(t.texel_updates));
    stats.add_figure("maps", double(maps.sides().maps().info().size()));
    stats.add_figure("map_memory_bytes", double(t.memory_bytes));
    stats.add_figure("map_written_bytes", double(t.written_bytes));
    // Counted, not assumed: whatever the eye pass's samples tallied as shadow rays.
    stats.add_figure("eye_pass_shadow_rays", double(eye.rays.shadow));
    stats.add_figure("shadow_rays_per_pixel", double(lp.rays.shadow) / double(pixels));
}

// A light pass's maps, with the statistics of its layout and pass.
struct LitMaps {
    RenderStats stats;
    std::unique_ptr<MapSets> maps;
    LightPassResult lp;
};

// The two-pass method's first half: map layout, light pass and fold.
// `kept_if_cut`: whether a light pass cut short by the deadline still makes an image (false for
// the later rounds of a time budget, which are thrown away then).
LitMaps light_stage(const Scene& scene, const TraceableScene& traceable,
                    const RenderSettings& settings, const ProgressFn& progress,
                    const Deadline& deadline, bool kept_if_cut = true) {
    LitMaps out;
    out.stats.method = "twopass";

    auto t0 = std::chrono::steady_clock::now();
    MapSettings ms;
    ms.map_density = settings.map_density;
    MapBudget budget = map_budget(scene, settings);
    ms.memory_cap_bytes = size_t(budget.map_cap_bytes);
    ms.total_limit_bytes = budget.total_limit_bytes;
    ms.other_bytes = budget.other_bytes;
    double total_power = 0;
    for (const auto& l : traceable.luminaires()) total_power += max_component(l.power);
    ms.reference_power = std::max(total_power, 1e-30);
    out.maps =
        std::make_unique<MapSets>(traceable, scene.camera, ms,
                                  MapSetOptions{settings.shadow_form, false, settings.keep_maps});
    out.stats.add_phase("map layout", seconds_since(t0));
    for (const MapInfo& info : out.maps->sides().maps().info())
        if (info.overlapping > 0)
            out.stats.warnings.push_back(
                "map '" + info.name + "': " + std::to_string(info.overlapping) + " of its " +
                std::to_string(info.texels) +
                " texels are covered twice by a mesh chart that overlaps itself in projection; "
                "the overlapping parts share their illumination there (shadows and light from "
                "one show on the other)");

    LightPassTuning tuning;
    tuning.finish_cut_short = kept_if_cut;
    out.lp = run_light_pass(traceable, *out.maps, settings, tuning, progress, deadline);
    const LightPassResult& lp = out.lp;
    out.stats.add_phase("light pass", lp.seconds - lp.fold_seconds);
    out.stats.add_phase("map fold", lp.fold_seconds);
    if (!lp.complete()) {
        out.stats.complete = false;
        out.stats.warnings.push_back(
            std::string(stop_requested() ? "interrupted" : "time limit reached") +
            " in the light pass: " + std::to_string(lp.rows_total - lp.rows_skipped) + " of " +
            std::to_string(lp.rows_total) +
            " rows of directions were sampled; the directions not sampled cast no shadows and "
            "carry no caustics or interreflection, so the image shows too much direct light "
            "there");
    }
    return out;
}

// The second half: the eye pass and its anti-aliasing over the maps of `lit`.
RenderResult eye_stage(const Scene& scene, const TraceableScene& traceable,
                       const RenderSettings& settings, LitMaps lit, const ProgressFn& progress,
                       const Deadline& deadline) {
    RenderResult out;
    out.stats = std::move(lit.stats);
    const MapSets& maps = *lit.maps;
    const LightPassResult& lp = lit.lp;
    PinholeCamera camera(scene.camera);
    EyePass eye(traceable, maps, settings.max_depth, lp.wall_tiles.get(), camera.pixel_angle());
    PassSettings pass = pass_settings(scene, settings, 0x657965ULL, "eye pass",
                                      traceable.surfaces().size(), deadline);
    Coverage coverage(scene.camera);
    PixelAgreement agreement(pass.width, pass.height);
    auto t1 = std::chrono::steady_clock::now();
    PassResult r = render_passes(
        pass,
        [&](int x, int y, int p, Rng& rng, SampleCounts& counts) {
            Vec2 f = stratified(p, pass.spp, rng.uniform2());
            EyeSample e = eye.sample(camera.ray(x + f.x, y + f.y), counts.rays);
            agreement.add(x, y, e.radiance, e.path);
            // The pixel's surface for the statistics: what its first sample saw first (a ray
            // of its own at the pixel's centre cost a fifth more camera rays).
            if (p == 0)
                coverage.first_surface[size_t(y) * size_t(pass.width) + size_t(x)] =
                    e.first_surface;
            return e.radiance;
        },
        progress);
    out.stats.add_phase("eye pass", seconds_since(t1));

    // Adaptive anti-aliasing, once every pixel has all its first samples (a pass cut short by
    // a stop request leaves some with one fewer, and the image as it is).
    RefineResult aa;
    std::vector<uint32_t> refine;
    if (settings.anti_aliasing && !r.interrupted && !deadline.expired()) {
        auto t2 = std::chrono::steady_clock::now();
        refine = agreement.disagreeing(settings.aa_contrast);
        RefineSettings rs;
        rs.width = pass.width;
        rs.samples = settings.aa_spp;
        rs.threads = settings.threads;
        rs.seed = settings.seed;
        rs.stream = pass.stream;
        aa = refine_pixels(
            r.image, r.passes, refine, rs,
            [&](int x, int y, Vec2 f, RayCounts& rays) {
                return eye.sample(camera.ray(x + f.x, y + f.y), rays).radiance;
            },
            deadline, progress);
        out.stats.add_phase("anti-aliasing", seconds_since(t2));
        r.rays += aa.rays;
        if (aa.cut_short)
            out.stats.warnings.push_back(
                "time limit reached in anti-aliasing: " + std::to_string(aa.pixels) + " of " +
                std::to_string(refine.size()) + " pixels were given more samples");
    }

    out.image = std::move(r.image);
    out.stats.samples_per_pixel = r.passes;
    note_interrupted(out.stats, r, pass.spp);
    out.stats.rays = lp.rays;
    out.stats.rays += r.rays;
    add_twopass_figures(out.stats, lp, maps, r, pass.width * pass.height);
    double pixels = double(pass.width) * pass.height;
    out.stats.add_figure("aa_pixels_flagged", double(refine.size()));
    out.stats.add_figure("aa_pixels_refined", double(aa.pixels));
    out.stats.add_figure("aa_samples_added", double(aa.samples));
    out.stats.add_figure("aa_max_samples_per_pixel",
                         r.passes + (aa.pixels > 0 ? settings.aa_spp : 0));
    out.stats.add_figure("eye_samples_per_pixel_mean",
                         (double(r.passes) * pixels + double(aa.samples)) / pixels);
    coverage.count_into(out.stats, traceable, lp.shadow_rays_by_surface);
    const SidedMaps& sides = maps.sides();
    for (const MapInfo& info : sides.maps().info()) {
        int s = sides.surface_of(info.surface);
        out.stats.surfaces[size_t(s)].map_texels += info.texels;
    }
    for (size_t i = 0; i < lp.spots.size() && settings.keep_spots; ++i)
        out.spot_diagrams.push_back(
            {"luminaire" + std::to_string(i), "", draw_spot_diagram(lp.spots[i], 1024)});
    if (settings.keep_maps) {
        EyePass::PartImages parts = eye.map_images();
        auto keep = [&](std::vector<MapImage>& images, const char* part) {
            for (MapImage& m : images) out.maps.push_back({m.name, part, std::move(m.irradiance)});
        };
        keep(parts.total, "irradiance");
        keep(parts.visible, "visible");
        keep(parts.caustic, "caustics");
        keep(parts.interreflection, "interreflection");
    }
    return out;
}

RenderResult render_twopass(const Scene& scene, const TraceableScene& traceable,
                            const RenderSettings& settings, const ProgressFn& progress,
                            const Deadline& deadline) {
    return eye_stage(scene, traceable, settings,
                     light_stage(scene, traceable, settings, progress, deadline), progress,
                     deadline);
}

double phase_seconds(const RenderStats& s, std::string_view name) {
    for (const auto& [n, v] : s.phase_seconds)
        if (n == name) return v;
    return 0;
}

double figure_of(const RenderStats& s, std::string_view name) {
    for (const auto& [n, v] : s.figures)
        if (n == name) return v;
    return 0;
}

// A round that did all it was asked for: the whole light pass, every eye pass, every pixel
// anti-aliasing asked for.
bool round_complete(const RenderResult& r, const RenderSettings& s) {
    return r.stats.complete && r.stats.samples_per_pixel == s.effective_spp() &&
           figure_of(r.stats, "aa_pixels_refined") == figure_of(r.stats, "aa_pixels_flagged");
}

// The two-pass method under a time budget: rounds of kRoundGrowth times the pencils of the
// one before (from kFirstRoundPencils, or --light-rays if fewer), so the pencil kernels narrow
// with the spacing of their grid.
// - Round 1 is a whole render; its image is the fallback.
// - Later rounds run the light stage alone (layout, light pass, fold). When the next round is
//   predicted not to fit, the eye stage runs once, on the last round's maps: the prediction
//   counts the eye stage's time measured in round 1.
// - A round's light stage stops early enough to leave the eye stage its time. If it is cut
//   short, the round before is the image: its maps are kept until the next round completes
//   when both fit in --map-memory, else they are freed first and round 1's image is kept.
// With the same rounds the image is that of the render without a time limit at --light-rays
// kFirstRoundPencils x kRoundGrowth^(rounds - 1); how many rounds fit depends on the machine.
// - 2^10 pencils: the demo's first round at 96 x 72 took 1.5 s on 2 threads (2^14: 4.9 s),
//   so a budget of 2 s can still get a complete image.
// - Growth 4: the light pass grows much slower than its pencils (0.9, 2.1, 4.2, 5.8 s for
//   2^10, 2^12, 2^14, 2^16 on the demo), so with growth 2 the rounds before the last cost
//   more than the last.
constexpr int64_t kFirstRoundPencils = 1 << 10;
constexpr double kRoundGrowth = 4;
// A round's light pass (with its fold) against its pencils, as a power law t ~ pencils^p
// fitted to the last two rounds, p in [0.5, 1]; after one round p = 0.6. The light pass
// grows slower than its pencils, as refinement and the kernels' texels depend on the
// receivers more than on the grid (the demo: p = 0.61 from 2^10 to 2^12 pencils, 0.50 from
// 2^12 to 2^14, 0.23 from 2^14 to 2^16). A prediction too low costs a round cut short, not
// the image.
constexpr double kFirstGrowthExponent = 0.6;

double predicted_light_seconds(double pencils, double last_pencils, double last,
                               double before_pencils, double before) {
    double p = kFirstGrowthExponent;
    if (before_pencils > 0 && before > 0 && last > 0 && last_pencils > before_pencils)
        p = std::clamp(std::log(last / before) / std::log(last_pencils / before_pencils), 0.5, 1.0);
    return last * std::pow(pencils / last_pencils, p);
}

// A predicted round is started only if it fits this many times over, and the eye stage gets
// this many times its round-1 time.
constexpr double kPredictionMargin = 1.2;

RenderResult render_twopass_rounds(const Scene& scene, const TraceableScene& traceable,
                                   const RenderSettings& settings, const ProgressFn& progress,
                                   const Deadline& deadline) {
    auto labelled = [&](int k) -> ProgressFn {
        if (!progress) return {};
        return [&progress, k](const char* phase, double f) {
            progress(("round " + std::to_string(k) + ": " + phase).c_str(), f);
        };
    };
    auto light_of = [](const RenderStats& s) {
        return phase_seconds(s, "light pass") + phase_seconds(s, "map fold");
    };
    RenderSettings round = settings;
    round.light_rays = std::min(settings.light_rays, kFirstRoundPencils);
    auto t = std::chrono::steady_clock::now();
    RenderResult first = render_twopass(scene, traceable, round, labelled(1), deadline);
    double first_seconds = seconds_since(t);
    uint64_t all_rays = first.stats.rays.total();
    double eye_seconds =
        phase_seconds(first.stats, "eye pass") + phase_seconds(first.stats, "anti-aliasing");
    double layout = phase_seconds(first.stats, "map layout"), light = light_of(first.stats);
    double before_pencils = 0, before_light = 0, lit_seconds = 0, earlier = 0, discarded = 0;
    int rounds = 1;
    LitMaps lit;  // the last later round's maps, when one completed
    RenderSettings lit_settings = round;
    bool have_lit = false;
    bool first_complete = round_complete(first, round);
    while (first_complete && !deadline.expired()) {
        RenderSettings next = round;
        next.light_rays = int64_t(double(round.light_rays) * kRoundGrowth);
        double predicted =
            layout + eye_seconds +
            predicted_light_seconds(double(next.light_rays), double(round.light_rays), light,
                                    before_pencils, before_light);
        if (kPredictionMargin * predicted > deadline.remaining()) break;
        try {
            check_limits(scene, next);
        } catch (const LimitError&) {
            break;  // the next grid would not fit in --memory-limit
        }
        // The last round's maps stay until the next is complete when both fit in
        // --map-memory and in what --memory-limit leaves the maps beside the next round's grid
        // (a layout's size follows the view, not the pencils); else they go first.
        const MapBudget budget = map_budget(scene, next);
        const double map_cap = std::min(
            budget.map_cap_bytes, std::max(0.0, budget.total_limit_bytes - budget.other_bytes));
        if (have_lit && 2.0 * double(lit.maps->totals().memory_bytes) > map_cap) {
            lit = LitMaps{};
            earlier += lit_seconds;
            have_lit = false;
        }
        // The light stage stops in time to leave the eye stage its time.
        Deadline light_deadline =
            Deadline::after(std::max(1e-9, deadline.remaining() - kPredictionMargin * eye_seconds));
        auto t2 = std::chrono::steady_clock::now();
        LitMaps candidate =
            light_stage(scene, traceable, next, labelled(rounds + 1), light_deadline, false);
        double seconds = seconds_since(t2);
        all_rays += candidate.lp.rays.total();
        if (!candidate.lp.complete()) {
            discarded = seconds;
            break;
        }
        if (have_lit) earlier += lit_seconds;
        lit = std::move(candidate);
        have_lit = true;
        lit_seconds = seconds;
        lit_settings = next;
        before_pencils = double(round.light_rays);
        before_light = light;
        layout = phase_seconds(lit.stats, "map layout");
        light = light_of(lit.stats);
        round = next;
        ++rounds;
    }
    RenderResult kept;
    int kept_round = 1;
    int64_t kept_pencils = std::min(settings.light_rays, kFirstRoundPencils);
    if (have_lit) {
        uint64_t lit_rays = lit.lp.rays.total();
        kept =
            eye_stage(scene, traceable, lit_settings, std::move(lit), labelled(rounds), deadline);
        all_rays += kept.stats.rays.total() - lit_rays;
        earlier += first_seconds;
        kept_round = rounds;
        kept_pencils = lit_settings.light_rays;
    } else {
        kept = std::move(first);  // no later round, or the last one was cut short
    }
    // The kept round's own phases, and what the other rounds cost.
    auto& phases = kept.stats.phase_seconds;
    phases.insert(phases.begin(), {"earlier rounds", earlier});
    if (discarded > 0) phases.emplace_back("round cut short", discarded);
    kept.stats.add_figure("rounds", kept_round);
    kept.stats.add_figure("round_light_rays", double(kept_pencils));
    kept.stats.add_figure("rays_all_rounds", double(all_rays));
    return kept;
}

RenderResult render_all(const Scene& scene, const RenderSettings& settings,
                        const ProgressFn& progress) {
    auto t0 = std::chrono::steady_clock::now();
    // The time limit covers the whole render, the light pass included.
    Deadline deadline = Deadline::after(settings.time_limit);
    std::vector<std::string> warnings = check_limits(scene, settings);
    auto traceable = std::make_unique<TraceableScene>(scene);
    // Luminaires shut in by opaque geometry light nothing the camera sees.
    std::optional<Scene> pruned;
    auto enclosed = enclosed_luminaires(*traceable, scene.camera, settings.threads);
    if (!enclosed.empty()) {
        pruned = scene;
        for (const EnclosedLuminaire& e : enclosed) warnings.push_back(enclosure_warning(e));
        for (auto it = enclosed.rbegin(); it != enclosed.rend(); ++it)
            pruned->luminaires.erase(pruned->luminaires.begin() + it->luminaire);
        traceable.reset();
        traceable = std::make_unique<TraceableScene>(*pruned);
    }
    const Scene& used = pruned ? *pruned : scene;
    mark_sealed_luminaires(*traceable);
    double build = seconds_since(t0);
    RenderResult out =
        settings.method == Method::Path
            ? render_path(used, *traceable, settings, progress, deadline)
        : settings.method == Method::Bdpt ? render_bdpt(used, *traceable, settings, progress)
        : deadline.timed() ? render_twopass_rounds(used, *traceable, settings, progress, deadline)
                           : render_twopass(used, *traceable, settings, progress, deadline);
    out.stats.phase_seconds.insert(out.stats.phase_seconds.begin(), {"scene build", build});
    // Reading the mesh files came before the render (the scene arrives loaded): reported
    // first, and not in the render's own total.
    double load = 0;
    for (const Shape& shape : scene.shapes)
        if (const auto* m = std::get_if<MeshShape>(&shape.geometry)) load += m->load_seconds;
    if (load > 0)
        out.stats.phase_seconds.insert(out.stats.phase_seconds.begin(), {"mesh load", load});
    out.stats.warnings.insert(out.stats.warnings.begin(), warnings.begin(), warnings.end());
    return out;
}

}  // namespace

RenderResult render(const Scene& scene, const RenderSettings& settings,
                    const ProgressFn& progress) {
    // --threads bounds every stage, the scene and map builds included.
    RenderResult out;
    with_threads(settings.threads, [&] { out = render_all(scene, settings, progress); });
    return out;
}

}  // namespace penumbra
