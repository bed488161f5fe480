// The penumbra command line: `render` a scene file to images, `compare` two EXR images.
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "app/average_command.h"
#include "app/progress_bar.h"
#include "core/image_metrics.h"
#include "io/image_io.h"
#include "io/scene_parser.h"
#include "io/stats_io.h"
#include "render/render.h"

namespace fs = std::filesystem;
using namespace penumbra;

namespace {

struct RenderArgs {
    std::string scene, out, png, stats, method;
    int spp = 0, threads = 0, max_depth = 0;
    double time_limit = 0, exposure = 0;
    uint64_t seed = 0;
    bool quiet = false;
    int64_t light_rays = 0;
    std::string kernel, shadow_form, maps_out;
    bool no_confusion = false, no_caustics = false;
    int bounces = 0, max_refine = 0;
    double refine_texels = 1;
    bool no_adaptive = false, no_feeler = false;
    std::string spot_diagram;
    double map_density = 0, map_memory = 0;
};

long peak_rss_bytes() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return long(u.ru_maxrss) * 1024;
}

bool has_extension(const std::string& path, const char* ext) {
    return fs::path(path).extension() == ext;
}

// Fails before any work is done if an output could not be written.
void check_output_path(const std::string& path, const char* what) {
    if (path.empty()) return;
    fs::path dir = fs::path(path).parent_path();
    if (dir.empty()) dir = ".";
    if (!fs::is_directory(dir))
        throw std::runtime_error(std::string(what) + " '" + path + "': folder '" + dir.string() +
                                 "' does not exist");
}

// A surface name made safe as a file name.
std::string file_name_for(const std::string& name) {
    std::string out;
    for (char c : name)
        out += std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' ? c : '_';
    return out;
}

// Irradiance map preview: signed values about mid-grey (shadow deposits are negative), scaled
// by the largest magnitude.
Image normalised_preview(const Image& map) {
    double peak = 0;
    for (const Vec3& p : map.pixels) peak = std::max(peak, max_abs_component(p));
    Image out(map.width, map.height);
    for (size_t i = 0; i < map.pixels.size(); ++i)
        out.pixels[i] = peak > 0 ? Vec3(0.5) + map.pixels[i] * (0.5 / peak) : Vec3(0.5);
    return out;
}

void print_summary(const RenderStats& s, double seconds, const std::string& out) {
    std::fprintf(stderr, "penumbra: %s, %d spp, %.2f s -> %s\n", s.method.c_str(),
                 s.samples_per_pixel, seconds, out.c_str());
    std::fprintf(stderr,
                 "  rays: camera %llu, shadow %llu, bounce %llu, feeler %llu, light %llu, "
                 "caustic %llu, diffuse %llu\n",
                 (unsigned long long)s.rays.camera, (unsigned long long)s.rays.shadow,
                 (unsigned long long)s.rays.bounce, (unsigned long long)s.rays.feeler,
                 (unsigned long long)s.rays.light, (unsigned long long)s.rays.caustic,
                 (unsigned long long)s.rays.diffuse);
    for (const auto& [name, sec] : s.phase_seconds)
        std::fprintf(stderr, "  %-16s %8.3f s\n", name.c_str(), sec);
    for (const auto& [name, v] : s.figures) std::fprintf(stderr, "  %s: %g\n", name.c_str(), v);
}

int run_render(const RenderArgs& a, const CLI::App& cmd) {
    if (!has_extension(a.out, ".exr"))
        throw std::runtime_error("-o '" + a.out + "': the output must be an .exr file");
    if (!a.png.empty() && !has_extension(a.png, ".png"))
        throw std::runtime_error("--png '" + a.png + "': expected a .png file name");
    check_output_path(a.out, "-o");
    check_output_path(a.png, "--png");
    check_output_path(a.stats, "--stats");
    check_output_path(a.spot_diagram, "--spot-diagram");
    if (!a.spot_diagram.empty() && !has_extension(a.spot_diagram, ".png"))
        throw std::runtime_error("--spot-diagram '" + a.spot_diagram + "': expected a .png file");
    if (!a.maps_out.empty() && !fs::is_directory(a.maps_out))
        throw std::runtime_error("--maps-out '" + a.maps_out + "': no such folder");

    Scene scene = load_scene(a.scene);
    RenderSettings s = scene.render;
    auto given = [&](const char* name) { return cmd.get_option(name)->count() > 0; };
    if (given("--method")) s.method = a.method == "path" ? Method::Path : Method::TwoPass;
    if (given("--spp")) s.spp = a.spp;
    if (given("--time-limit")) s.time_limit = a.time_limit;
    if (given("--threads")) s.threads = a.threads;
    if (given("--seed")) s.seed = a.seed;
    if (given("--max-depth")) s.max_depth = a.max_depth;
    if (given("--exposure")) s.exposure = a.exposure;
    if (given("--light-rays")) s.light_rays = a.light_rays;
    if (given("--kernel"))
        s.kernel = a.kernel == "circular" ? SplatShape::Circular : SplatShape::Elliptical;
    if (given("--shadow-form"))
        s.shadow_form = a.shadow_form == "ratio" ? ShadowForm::Ratio : ShadowForm::Negative;
    if (a.no_confusion) s.confusion = false;
    if (a.no_caustics) s.caustics = false;
    if (given("--bounces")) s.bounces = a.bounces;
    if (a.no_adaptive) s.adaptive = false;
    if (given("--max-refine")) s.max_refine = a.max_refine;
    if (given("--refine-texels")) s.refine_texels = a.refine_texels;
    if (a.no_feeler) s.feeler = false;
    s.keep_spots = !a.spot_diagram.empty();
    if (given("--map-density")) s.map_density = a.map_density;
    if (given("--map-memory")) s.map_memory_mb = a.map_memory;
    s.keep_maps = !a.maps_out.empty();

    ProgressBar bar(!a.quiet);
    auto t0 = std::chrono::steady_clock::now();
    RenderResult r = render(scene, s, [&](const char* phase, double f) { bar.update(phase, f); });
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    bar.finish();

    write_exr(a.out, r.image);
    if (!a.png.empty()) write_png(a.png, r.image, s.exposure);
    if (!a.stats.empty())
        write_text_file(a.stats, stats_to_json(r.stats, seconds, peak_rss_bytes()));
    for (size_t i = 0; i < r.spot_diagrams.size(); ++i) {
        // The first luminaire's diagram under the given name, any others numbered beside it.
        std::string path = a.spot_diagram;
        if (i > 0)
            path =
                (fs::path(path).replace_extension("").string() + "-" + std::to_string(i) + ".png");
        write_png(path, r.spot_diagrams[i].image, 0, true);
    }
    for (const NamedImage& m : r.maps) {
        std::string base = (fs::path(a.maps_out) / file_name_for(m.name)).string();
        write_exr(base + ".exr", m.image);
        write_png(base + ".png", normalised_preview(m.image), 0, true);
    }
    if (!a.quiet) print_summary(r.stats, seconds, a.out);
    return 0;
}

struct CompareArgs {
    std::string a, b, diff;
    std::vector<int> window;
    double diff_scale = 0;
    bool json = false;
};

int run_compare(const CompareArgs& c) {
    Image a = read_exr(c.a), b = read_exr(c.b);
    if (a.width != b.width || a.height != b.height)
        throw std::runtime_error("images differ in size: " + std::to_string(a.width) + "x" +
                                 std::to_string(a.height) + " against " + std::to_string(b.width) +
                                 "x" + std::to_string(b.height));
    std::optional<PixelWindow> w;
    if (!c.window.empty()) {
        w = PixelWindow{c.window[0], c.window[1], c.window[2], c.window[3]};
        if (w->x0 < 0 || w->y0 < 0 || w->x1 > a.width || w->y1 > a.height || w->x0 >= w->x1 ||
            w->y0 >= w->y1)
            throw std::runtime_error(
                "--window must be x0,y0,x1,y1 with 0 <= x0 < x1 <= width and "
                "0 <= y0 < y1 <= height");
    }
    if (!c.diff.empty()) check_output_path(c.diff, "--diff");
    ImageError e = compare_images(a, b, w);
    if (c.json)
        std::printf(
            "{\"rmse\": %.9g, \"relmse\": %.9g, \"psnr\": %.6g, \"max_error\": %.9g, "
            "\"mean_a\": %.9g, \"mean_b\": %.9g, \"pixels\": %ld}\n",
            e.rmse, e.rel_mse, e.psnr, e.max_error, e.mean_a, e.mean_b, e.pixels);
    else
        std::printf(
            "RMSE %.6g  relMSE %.6g  PSNR %.3f dB  max error %.6g  (%ld pixels; mean "
            "%.6g vs %.6g)\n",
            e.rmse, e.rel_mse, e.psnr, e.max_error, e.pixels, e.mean_a, e.mean_b);
    if (!c.diff.empty()) write_png(c.diff, difference_image(a, b, c.diff_scale), 0, true);
    return 0;
}

// CLI11's own range checks print the whole range of a double; these say what is wanted.
CLI::Validator number_check(bool strict) {
    return CLI::Validator(
        [strict](std::string& text) -> std::string {
            char* end = nullptr;
            double v = std::strtod(text.c_str(), &end);
            bool number = end != text.c_str() && *end == '\0';
            if (number && (strict ? v > 0 : v >= 0)) return {};
            return std::string("expected a number ") + (strict ? "> 0" : ">= 0") + ", found '" +
                   text + "'";
        },
        strict ? "POSITIVE" : "NONNEGATIVE");
}

}  // namespace

int main(int argc, char** argv) {
    const CLI::Validator positive = number_check(true), non_negative = number_check(false);
    CLI::App app{
        "penumbra: soft shadows and caustics from area luminaires, by light-pass "
        "illumination maps and an eye pass without shadow rays"};
    app.require_subcommand(1);

    RenderArgs ra;
    CLI::App* render_cmd = app.add_subcommand("render", "Render a scene file to an EXR image");
    render_cmd->add_option("scene", ra.scene, "Scene file (JSON, see docs/scene-format.md)")
        ->required()
        ->check(CLI::ExistingFile);
    render_cmd->add_option("-o,--output", ra.out, "Output image (linear OpenEXR)")->required();
    render_cmd->add_option("--png", ra.png, "Also write a tone-mapped sRGB PNG");
    render_cmd->add_option("--method", ra.method, "Integrator: twopass or path (reference)")
        ->check(CLI::IsMember({"path", "twopass"}));
    render_cmd->add_option("--spp", ra.spp, "Samples per pixel")->check(positive);
    render_cmd
        ->add_option("--time-limit", ra.time_limit,
                     "Stop after this many seconds (whole passes); with --spp, whichever "
                     "comes first")
        ->check(non_negative);
    render_cmd->add_option("--threads", ra.threads, "Threads (0 = all cores)")->check(non_negative);
    render_cmd->add_option("--seed", ra.seed, "Random seed");
    render_cmd->add_option("--max-depth", ra.max_depth, "Maximum scattering events per path")
        ->check(positive);
    render_cmd->add_option("--exposure", ra.exposure, "PNG exposure in stops");
    render_cmd->add_option("--stats", ra.stats, "Write statistics as JSON");
    render_cmd->add_flag("--quiet", ra.quiet, "No progress bar and no summary");
    render_cmd->add_option("--light-rays", ra.light_rays, "Two-pass: pencils per luminaire")
        ->check(positive);
    render_cmd->add_option("--kernel", ra.kernel, "Two-pass splat kernel: elliptical or circular")
        ->check(CLI::IsMember({"elliptical", "circular"}));
    render_cmd
        ->add_option("--shadow-form", ra.shadow_form,
                     "Two-pass shadows: negative (the paper) or ratio (E (1 - O/U))")
        ->check(CLI::IsMember({"negative", "ratio"}));
    render_cmd->add_flag("--no-confusion", ra.no_confusion,
                         "Two-pass: point-source shadows (no superquadric of confusion)");
    render_cmd->add_flag("--no-caustics", ra.no_caustics,
                         "Two-pass: no light through mirrors and glass in the light pass");
    render_cmd
        ->add_option("--bounces", ra.bounces,
                     "Two-pass: diffuse interreflection depth of the light pass (0 = none)")
        ->check(non_negative);
    render_cmd->add_flag("--no-adaptive", ra.no_adaptive,
                         "Two-pass: no refinement of light-pass cells on illumination events");
    render_cmd
        ->add_option("--max-refine", ra.max_refine,
                     "Two-pass: levels of refinement on events (default 3)")
        ->check(non_negative);
    render_cmd
        ->add_option("--refine-texels", ra.refine_texels,
                     "Two-pass: refine until kernels are about this many map texels (default 1)")
        ->check(positive);
    render_cmd->add_flag("--no-feeler", ra.no_feeler,
                         "Two-pass: sample every direction, without the feeler pass");
    render_cmd->add_option("--spot-diagram", ra.spot_diagram,
                           "Two-pass: draw the light-pass samples in direction space to a PNG");
    render_cmd
        ->add_option("--map-density", ra.map_density,
                     "Illumination map texels per unit length (default: from the view)")
        ->check(non_negative);
    render_cmd
        ->add_option("--map-memory", ra.map_memory,
                     "Cap on all illumination maps, MiB (default 2048)")
        ->check(positive);
    render_cmd->add_option("--maps-out", ra.maps_out,
                           "Write every illumination map as EXR (irradiance) and PNG to DIR");

    CompareArgs ca;
    CLI::App* compare_cmd =
        app.add_subcommand("compare", "Compare image A against reference B (EXR files)");
    compare_cmd->add_option("a", ca.a, "Image to judge")->required()->check(CLI::ExistingFile);
    compare_cmd->add_option("b", ca.b, "Reference image")->required()->check(CLI::ExistingFile);
    compare_cmd->add_option("--window", ca.window, "Pixel window x0,y0,x1,y1 (half-open)")
        ->expected(4)
        ->delimiter(',');
    compare_cmd->add_option("--diff", ca.diff, "Write a false-colour difference PNG");
    compare_cmd->add_option("--diff-scale", ca.diff_scale,
                            "Difference shown as full red (default: the largest)");
    compare_cmd->add_flag("--json", ca.json, "Print the figures as JSON");

    AverageCommand average(app);
    CLI11_PARSE(app, argc, argv);
    try {
        if (render_cmd->parsed()) return run_render(ra, *render_cmd);
        if (compare_cmd->parsed()) return run_compare(ca);
        if (average.parsed()) return average.run();
    } catch (const std::exception& e) {
        std::fprintf(stderr, "penumbra: %s\n", e.what());
        return 1;
    }
    return 0;
}
