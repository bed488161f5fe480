// The penumbra command line: `render` a scene file to images, `compare` two EXR images.
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <new>
#include <string>

#include "app/average_command.h"
#include "app/progress_bar.h"
#include "core/image_metrics.h"
#include "core/interrupt.h"
#include "io/image_io.h"
#include "io/scene_parser.h"
#include "io/stats_io.h"
#include "render/limits.h"
#include "render/render.h"

namespace fs = std::filesystem;
using namespace penumbra;

namespace {

// The render command's own arguments: the files it reads and writes. The render options
// (scene/options.h) are registered from their table, each flag's text kept in `option_text`.
struct RenderArgs {
    std::string scene, out, png, stats, maps_out, spot_diagram;
    bool quiet = false;
    std::vector<std::string> option_text;
    std::vector<CLI::Option*> option_flags;
};

// Signals (SIGINT, SIGTERM): the first asks the render to stop and write what it has; a second
// exits at once, unless outputs are being written (their temporary files are renamed or
// removed first), in which case the process exits as soon as they are.
std::atomic<int> g_signal{0};
std::atomic<bool> g_writing{false};
std::atomic<int> g_abort_after_write{0};

void write_stderr(const char* text) {
    ssize_t ignored = ::write(STDERR_FILENO, text, std::strlen(text));
    (void)ignored;
}

extern "C" void on_signal(int sig) {
    if (g_signal.exchange(sig) == 0) {
        request_stop();
        write_stderr(
            "\npenumbra: interrupted: finishing the current pass unit and writing the image so "
            "far (signal again to abort)\n");
        return;
    }
    if (g_writing.load()) {
        g_abort_after_write.store(sig);
        return;
    }
    write_stderr("\npenumbra: aborted\n");
    _exit(128 + sig);
}

void install_signal_handlers() {
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
}

// Outputs are written inside this guard; a second signal during it takes effect after it.
struct WritingGuard {
    WritingGuard() { g_writing.store(true); }
    ~WritingGuard() {
        g_writing.store(false);
        if (int sig = g_abort_after_write.load()) {
            write_stderr("penumbra: aborted\n");
            _exit(128 + sig);
        }
    }
};

// One flag per render option, with the option's own check: a bool that defaults to true is a
// "--no-" switch, every other option takes a value.
void add_option_flags(CLI::App& cmd, RenderArgs& args) {
    const auto& options = render_options();
    args.option_text.resize(options.size());
    RenderSettings defaults;
    for (size_t i = 0; i < options.size(); ++i) {
        const OptionInfo& o = options[i];
        std::string flag(o.flag), help(o.help);
        if (o.type == OptionType::Boolean) {
            bool on = std::get<bool>(o.get(defaults));
            args.option_flags.push_back(cmd.add_flag(flag)->description(
                help + (on ? " (on by default; the flag turns it off)" : " (off by default)")));
            continue;
        }
        OptionValue d = o.get(defaults);
        if (check_option(o, d).empty()) help += " (default " + option_text(d) + ")";
        CLI::Validator check(
            [&o](std::string& text) -> std::string {
                OptionValue value;
                std::string error;
                return parse_option_text(o, text, value, error) ? std::string() : error;
            },
            std::string(o.type == OptionType::Choice ? "NAME" : "VALUE"));
        args.option_flags.push_back(cmd.add_option(flag, args.option_text[i], help)->check(check));
    }
}

// The scene's render block, then every option given on the command line.
RenderSettings settings_from(const Scene& scene, const RenderArgs& args) {
    RenderSettings s = scene.render;
    const auto& options = render_options();
    for (size_t i = 0; i < options.size(); ++i) {
        const OptionInfo& o = options[i];
        if (args.option_flags[i]->count() == 0) continue;
        OptionValue value;
        std::string error;
        if (o.type == OptionType::Boolean) {
            value = !std::get<bool>(o.get(RenderSettings{}));
        } else if (!parse_option_text(o, args.option_text[i], value, error)) {
            throw std::runtime_error(std::string(o.flag) + ": " + error);
        }
        o.set(s, value);
    }
    s.keep_spots = !args.spot_diagram.empty();
    s.keep_maps = !args.maps_out.empty();
    return s;
}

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

// A map part's PNG preview: the visible fraction as it is (black = umbra, white = lit);
// irradiance, caustics and interreflection scaled so the brightest texel is white.
Image map_preview(const NamedImage& m) {
    double peak = 0;
    if (m.part != "visible")
        for (const Vec3& p : m.image.pixels) peak = std::max(peak, max_component(p));
    double scale = m.part == "visible" ? 1.0 : peak > 0 ? 1 / peak : 0.0;
    Image out(m.image.width, m.image.height);
    for (size_t i = 0; i < m.image.pixels.size(); ++i) out.pixels[i] = m.image.pixels[i] * scale;
    return out;
}

void print_summary(const RenderStats& s, double seconds, const std::string& out) {
    std::fprintf(stderr, "penumbra: %s, %d spp, %.2f s -> %s\n", s.method.c_str(),
                 s.samples_per_pixel, seconds, out.c_str());
    std::fprintf(stderr,
                 "  rays: camera %llu, shadow %llu, bounce %llu, feeler %llu, light %llu, "
                 "caustic %llu, diffuse %llu, wall %llu, unoccluded %llu\n",
                 (unsigned long long)s.rays.camera, (unsigned long long)s.rays.shadow,
                 (unsigned long long)s.rays.bounce, (unsigned long long)s.rays.feeler,
                 (unsigned long long)s.rays.light, (unsigned long long)s.rays.caustic,
                 (unsigned long long)s.rays.diffuse, (unsigned long long)s.rays.wall,
                 (unsigned long long)s.rays.unoccluded);
    for (const auto& [name, sec] : s.phase_seconds)
        std::fprintf(stderr, "  %-16s %8.3f s\n", name.c_str(), sec);
    for (const auto& [name, v] : s.figures) std::fprintf(stderr, "  %s: %g\n", name.c_str(), v);
}

int run_render(const RenderArgs& a) {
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
    if (!a.maps_out.empty()) {
        std::error_code ec;
        fs::create_directories(a.maps_out, ec);
        if (ec || !fs::is_directory(a.maps_out))
            throw std::runtime_error("--maps-out '" + a.maps_out + "': cannot create the folder (" +
                                     ec.message() + ")");
    }

    // The limits are checked once before any mesh file is read, from what the files announce
    // (a PLY header, an OBJ file's lines), and again on what they hold.
    Scene scene = load_scene(
        a.scene, [&](const Scene& counted) { check_limits(counted, settings_from(counted, a)); });
    RenderSettings s = settings_from(scene, a);

    // Refused before any work, and warned about before it starts.
    for (const std::string& w : check_limits(scene, s))
        std::fprintf(stderr, "penumbra: warning: %s\n", w.c_str());

    ProgressBar bar(!a.quiet);
    auto t0 = std::chrono::steady_clock::now();
    RenderResult r = render(scene, s, [&](const char* phase, double f) { bar.update(phase, f); });
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    bar.finish();
    size_t already_warned = check_limits(scene, s).size();
    for (size_t i = already_warned; i < r.stats.warnings.size(); ++i)
        std::fprintf(stderr, "penumbra: warning: %s\n", r.stats.warnings[i].c_str());
    if (!r.stats.complete)
        std::fprintf(stderr, "penumbra: the image is INCOMPLETE (see the warnings above)%s\n",
                     a.stats.empty() ? "" : "; the stats say \"complete\": false");

    WritingGuard writing;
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
        std::string base = (fs::path(a.maps_out) / (file_name_for(m.name) + "." + m.part)).string();
        write_exr(base + ".exr", m.image);
        write_png(base + ".png", map_preview(m), 0, true);
    }
    if (!a.quiet) print_summary(r.stats, seconds, a.out);
    // An interrupted render wrote its image, but says so in its status too.
    if (int sig = g_signal.load()) return 128 + sig;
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
    if (c.json) {
        // JSON has no infinities: a PSNR of identical images, or a relMSE against a black
        // reference, is null.
        auto number = [](double v, const char* format) {
            char text[32] = "null";
            if (std::isfinite(v)) std::snprintf(text, sizeof text, format, v);
            return std::string(text);
        };
        std::printf(
            "{\"rmse\": %s, \"mae\": %s, \"relmse\": %s, \"psnr\": %s, \"max_error\": %s, "
            "\"mean_a\": %s, \"mean_b\": %s, \"pixels\": %ld}\n",
            number(e.rmse, "%.9g").c_str(), number(e.mae, "%.9g").c_str(),
            number(e.rel_mse, "%.9g").c_str(), number(e.psnr, "%.6g").c_str(),
            number(e.max_error, "%.9g").c_str(), number(e.mean_a, "%.9g").c_str(),
            number(e.mean_b, "%.9g").c_str(), e.pixels);
    } else
        std::printf(
            "RMSE %.6g  MAE %.6g  relMSE %.6g  PSNR %.3f dB  max error %.6g  (%ld pixels; "
            "mean %.6g vs %.6g)\n",
            e.rmse, e.mae, e.rel_mse, e.psnr, e.max_error, e.pixels, e.mean_a, e.mean_b);
    if (!c.diff.empty()) write_png(c.diff, difference_image(a, b, c.diff_scale), 0, true);
    return 0;
}

int run_options(bool markdown) {
    if (markdown) {
        std::fputs(options_markdown().c_str(), stdout);
        return 0;
    }
    RenderSettings defaults;
    for (const OptionInfo& o : render_options()) {
        OptionValue d = o.get(defaults);
        std::string shown = check_option(o, d).empty() ? " (default " + option_text(d) + ")" : "";
        std::printf("%-16s %-16s %s\n    %s%s\n", std::string(o.key).c_str(),
                    std::string(o.flag).c_str(), option_expectation(o).c_str(),
                    std::string(o.help).c_str(), shown.c_str());
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    install_signal_handlers();  // first, so that no early signal meets the default action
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
    render_cmd->add_option("--stats", ra.stats, "Write statistics as JSON");
    render_cmd->add_flag("--quiet", ra.quiet, "No progress bar and no summary");
    render_cmd->add_option("--spot-diagram", ra.spot_diagram,
                           "Two-pass: draw the light-pass samples in direction space to a PNG");
    add_option_flags(*render_cmd, ra);
    render_cmd->add_option("--maps-out", ra.maps_out,
                           "Two-pass: write every illumination map and its parts (irradiance, "
                           "visible fraction, caustics, interreflection) as EXR and PNG to DIR, "
                           "created if needed");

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

    bool markdown = false;
    CLI::App* options_cmd = app.add_subcommand(
        "options", "List the render options: scene keys, flags, ranges and defaults");
    options_cmd->add_flag("--markdown", markdown, "As the Markdown table of docs/options.md");

    AverageCommand average(app);
    CLI11_PARSE(app, argc, argv);
    try {
        if (render_cmd->parsed()) return run_render(ra);
        if (options_cmd->parsed()) return run_options(markdown);
        if (compare_cmd->parsed()) return run_compare(ca);
        if (average.parsed()) return average.run();
    } catch (const std::bad_alloc&) {
        // The limits are checked before the work, so this is a last resort, not the answer.
        std::fprintf(stderr,
                     "penumbra: out of memory: this machine could not provide what the render "
                     "needs, though its estimate was within --memory-limit (default 8192 MiB); "
                     "set --memory-limit to what the machine has free, so that such a render is "
                     "refused up front with its estimate\n");
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "penumbra: %s\n", e.what());
        return 1;
    }
    return 0;
}
