// The user-facing render options, each declared once (STYLE.md, "a setting declared in many
// places"): one row of PENUMBRA_RENDER_OPTIONS gives its name, type, default, command-line
// flag, range and help. From the rows come the RenderSettings members, the scene file's
// "render" keys (io/scene_parser), the command-line flags (app/) and the option table in
// docs/options.md (`penumbra options --markdown`; a test keeps the file in step).
//
// Internal tunings are not options: they are named constants or LightPassTuning members beside
// the reason for their value.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace penumbra {

enum class Method { Path, TwoPass, Bdpt };

// How the light pass keeps the obstructed part of the direct light (ALGORITHM.md 3.8).
enum class ShadowForm {
    Negative,  // the paper: E = E_analytic + map of negative deposits
    Ratio,     // E = E_analytic (1 - O / U): occluded over unoccluded line power
};

// Kernel of the light pass's splats: the elliptical pencil footprint, or the paper's circular
// speed trick (radius = the larger footprint axis).
enum class SplatKernel { Elliptical, Circular };

// Shape of the superquadric of confusion's kernel (ALGORITHM.md 3.6): the luminaire's true
// footprint (a uniform disc, an ellipse on a tilted receiver, convolved with the pencil's
// Gaussian), or the paper's Gaussian of the same variance.
enum class ConfusionKernel { Disc, Gaussian };

// The names of an enum's values, as the scene file and the flags spell them.
template <typename E>
struct EnumNames;
template <>
struct EnumNames<Method> {
    static constexpr std::array<std::pair<std::string_view, Method>, 3> values{
        {{"path", Method::Path}, {"twopass", Method::TwoPass}, {"bdpt", Method::Bdpt}}};
};
template <>
struct EnumNames<ShadowForm> {
    static constexpr std::array<std::pair<std::string_view, ShadowForm>, 2> values{
        {{"negative", ShadowForm::Negative}, {"ratio", ShadowForm::Ratio}}};
};
template <>
struct EnumNames<ConfusionKernel> {
    static constexpr std::array<std::pair<std::string_view, ConfusionKernel>, 2> values{
        {{"disc", ConfusionKernel::Disc}, {"gaussian", ConfusionKernel::Gaussian}}};
};
template <>
struct EnumNames<SplatKernel> {
    static constexpr std::array<std::pair<std::string_view, SplatKernel>, 2> values{
        {{"elliptical", SplatKernel::Elliptical}, {"circular", SplatKernel::Circular}}};
};

// The values a numeric option accepts: [lo, hi], or (lo, hi] when `open_below`.
struct OptionRange {
    double lo = -std::numeric_limits<double>::infinity();
    double hi = std::numeric_limits<double>::infinity();
    bool open_below = false;
};
inline constexpr OptionRange kAnyValue{};
inline constexpr OptionRange kPositive{0, std::numeric_limits<double>::infinity(), true};
inline constexpr OptionRange at_least(double lo) {
    return {lo, std::numeric_limits<double>::infinity(), false};
}
inline constexpr OptionRange between(double lo, double hi) { return {lo, hi, false}; }

// Bounds on options that size recursion or threads, so that no value a scene file or a flag
// can give crashes or hangs a render (each far above any useful value):
// - threads: TBB crashed creating an arena of 100,000 threads;
// - max_depth: the eye pass recurses once per specular bounce, so 10^9 between two perfect
//   mirrors overflowed the stack (the path tracer, iterative, only spent the time);
// - bounces: the light pass recurses once per diffuse bounce, so 10^9 in a white room
//   overflowed the stack;
// - max_refine: each level about doubles the light pass's time along shadow edges (8 levels
//   with --refine-texels 1e-300 took 120 s where 3 took 2 s), and 2^8 cells a side within an
//   initial cell is finer than any map can show;
// - aa_spp: samples added per refined pixel; 2^20 is far more than any outline needs.
constexpr int kMaxThreads = 1024;
constexpr int kMaxDepthLimit = 1024;
constexpr int kMaxBounces = 100;
constexpr int kMaxRefineLevels = 8;
constexpr int kMaxAaSpp = 1 << 20;

// One row per option: member (also the scene key), C++ type, default, flag, range, help.
// A bool option whose default is true gets a "--no-" flag that turns it off. An option whose
// default lies outside its range (spp) means "chosen by the method", as its help says.
// clang-format off
#define PENUMBRA_RENDER_OPTIONS(X)                                                                \
    X(method, Method, Method::TwoPass, "--method", kAnyValue,                                     \
      "Integrator: twopass (the two-pass method), path or bdpt (the references)")                \
    X(spp, int, 0, "--spp", at_least(1),                                                          \
      "Eye samples per pixel (default 4 for twopass, 64 for path and bdpt)")                      \
    X(time_limit, double, 0, "--time-limit", at_least(0),                                         \
      "Stop after this many seconds; with --spp, whichever comes first; 0 = none. Two-pass: "    \
      "rounds of 4x more pencils from 2^10, the eye pass once on the last round's maps "         \
      "(docs/scene-format.md, Stopping early)")                                                   \
    X(threads, int, 0, "--threads", between(0, kMaxThreads),                                      \
      "Threads, 0 = all cores; the image is identical for every count")                           \
    X(seed, uint64_t, 1, "--seed", at_least(0),                                                   \
      "Random seed; same scene, seed and options give the same image")                            \
    X(max_depth, int, 8, "--max-depth", between(1, kMaxDepthLimit),                               \
      "Scattering events per path (path, bdpt) or specular bounces per eye ray (twopass)")        \
    X(exposure, double, 0, "--exposure", kAnyValue,                                               \
      "PNG exposure in stops (the EXR is never scaled)")                                          \
    X(anti_aliasing, bool, true, "--no-anti-aliasing", kAnyValue,                                 \
      "Two-pass: adaptive anti-aliasing, --aa-spp more eye samples in pixels whose first "        \
      "samples disagree")                                                                         \
    X(aa_spp, int, 64, "--aa-spp", between(1, kMaxAaSpp),                                         \
      "Two-pass: eye samples added to a pixel whose samples, or whose neighbours' first "        \
      "samples, hit different surfaces or luminaires (outlines, luminaire edges, specular "      \
      "boundaries), or differ in radiance by more than --aa-contrast")                           \
    X(aa_contrast, double, 0.05, "--aa-contrast", kPositive,                                      \
      "Two-pass: contrast (max - min) / (max + min) of a pixel's sample radiances, in any "      \
      "channel, above which it gets --aa-spp more samples")                                      \
    X(light_rays, int64_t, 1 << 20, "--light-rays", at_least(1),                                  \
      "Two-pass: pencils per luminaire on the initial direction grid")                            \
    X(kernel, SplatKernel, SplatKernel::Elliptical, "--kernel", kAnyValue,                        \
      "Two-pass splat kernel: elliptical (the pencil footprint) or circular (the paper's)")       \
    X(shadow_form, ShadowForm, ShadowForm::Ratio, "--shadow-form", kAnyValue,                     \
      "Two-pass shadows: ratio, E (1 - O/U), or negative, the paper's negative deposits")         \
    X(confusion, bool, true, "--no-confusion", kAnyValue,                                         \
      "Two-pass: widen shadows and caustics by the luminaire's cone (off: point source)")         \
    X(confusion_kernel, ConfusionKernel, ConfusionKernel::Disc, "--confusion-kernel", kAnyValue,  \
      "Two-pass blur of penumbrae and area-source caustics: disc (the luminaire's footprint) "    \
      "or gaussian (the paper's, of equal variance)")                                             \
    X(caustic_pieces, bool, true, "--no-caustic-pieces", kAnyValue,                               \
      "Two-pass: an area luminaire's image through curved glass or mirrors goes through in four " \
      "pieces where the chain bends it (off: the whole disc, carried to first order)")            \
    X(caustic_cone, bool, true, "--no-caustic-cone", kAnyValue,                                   \
      "Two-pass: light reflected by a mirror, then by flat mirrors alone, is laid as the "         \
      "luminaire's exact cone from the first mirror (off: the first-order disc, or its pieces)")   \
    X(shadow_pieces, bool, true, "--no-shadow-pieces", kAnyValue,                                 \
      "Two-pass: a wide sphere luminaire's shadow lines go as four parallel lines from pieces of " \
      "it, each with its own chord through the occluder (off: one line from its centre)")        \
    X(disc_merge, bool, true, "--no-disc-merge", kAnyValue,                                       \
      "Two-pass: neighbouring pencils' confusion discs (caustics, and shadows' O) that are much "  \
      "wider than the pencils and lie close together on a flat receiver are laid as one disc "    \
      "(off: each pencil's own)")                                                                 \
    X(clip_walls, bool, true, "--no-clip-walls", kAnyValue,                                       \
      "Two-pass: kernels on quads and polygons stop at walls standing on them (a box, a ring) "  \
      "and fold back there, so contacts stay hard")                                               \
    X(caustics, bool, true, "--no-caustics", kAnyValue,                                           \
      "Two-pass: light through mirrors and glass in the light pass")                              \
    X(bounces, int, 31, "--bounces", between(0, kMaxBounces),                                     \
      "Two-pass: diffuse interreflection depth of the light pass (0 = none); 31 leaves a closed " \
      "room's light to rho^32, as the references' --max-depth 32")                                \
    X(adaptive, bool, true, "--no-adaptive", kAnyValue,                                           \
      "Two-pass: refine light-pass cells on illumination events")                                 \
    X(max_refine, int, 3, "--max-refine", between(0, kMaxRefineLevels),                           \
      "Two-pass: levels of refinement on events")                                                 \
    X(refine_texels, double, 1, "--refine-texels", kPositive,                                     \
      "Two-pass: refine until kernels are about this many map texels")                            \
    X(area_patches, int, 0, "--area-patches", between(0, 64),                                     \
      "Two-pass: a planar luminaire's pencils start from N x N patches of it (of each fan "      \
      "triangle of a polygon other than a quad; fewer where that makes over 1024); 0 = the "    \
      "default, 3")                                                                             \
    X(feeler, bool, true, "--no-feeler", kAnyValue,                                               \
      "Two-pass: skip directions a coarse feeler pass found empty")                               \
    X(feeler_block, int, 8, "--feeler-block", at_least(1),                                        \
      "Two-pass: the feeler pass casts one ray per block of this many cells squared")             \
    X(map_density, double, 0, "--map-density", at_least(0),                                      \
      "Illumination-map texels per unit length; 0 = from the view (a texel at most half a pixel)") \
    X(map_memory_mb, double, 2048, "--map-memory", at_least(1),                                   \
      "Cap on all illumination maps together (every map set included), MiB, within "            \
      "--memory-limit; too large a request is coarsened or refused")                              \
    X(memory_limit_mb, double, 8192, "--memory-limit", at_least(1),                               \
      "Cap on the estimated memory of the whole render (image, light-pass grid, meshes and "     \
      "illumination maps), MiB; the maps are coarsened to fit what the rest leaves them, and "    \
      "over it the render is refused before the maps are built")
// clang-format on

// Defaults for the command-line flags; a scene's "render" block may set any of them and the
// command line overrides it.
struct RenderSettings {
#define PENUMBRA_OPTION_MEMBER(name, type, init, flag, range, help) type name = init;
    PENUMBRA_RENDER_OPTIONS(PENUMBRA_OPTION_MEMBER)
#undef PENUMBRA_OPTION_MEMBER

    // Not options: set from the output flags that ask for them.
    bool keep_spots = false;  // return the spot diagram (--spot-diagram)
    bool keep_maps = false;   // return the maps' images (--maps-out)

    int effective_spp() const { return spp > 0 ? spp : (method == Method::TwoPass ? 4 : 64); }
};

// A parsed option value, before it is stored: scene files and flags both end up here.
using OptionValue = std::variant<bool, int64_t, uint64_t, double, std::string>;

enum class OptionType { Boolean, Integer, Unsigned, Number, Choice };

// What the rows say about one option, for the readers of scene files and flags.
struct OptionInfo {
    std::string_view key;   // scene file: render.<key>
    std::string_view flag;  // command line
    std::string_view help;
    OptionType type;
    OptionRange range;
    double storage_max;                     // the largest value the member's type holds
    std::vector<std::string_view> choices;  // OptionType::Choice: the accepted names
    void (*set)(RenderSettings&, const OptionValue&);
    OptionValue (*get)(const RenderSettings&);
};

// Every option, in the order of the rows.
const std::vector<OptionInfo>& render_options();

// "an integer >= 1", "a positive number", "one of: twopass, path", ...
std::string option_expectation(const OptionInfo& option);
// Empty when `value` is acceptable for `option`, else what was expected and what was found.
std::string check_option(const OptionInfo& option, const OptionValue& value);
// Reads a flag's text as the option's type and checks it: false, with `error` filled, if it
// is not acceptable.
bool parse_option_text(const OptionInfo& option, const std::string& text, OptionValue& value,
                       std::string& error);
// The value as the scene file and the docs spell it.
std::string option_text(const OptionValue& value);
// The option table of docs/options.md, as Markdown.
std::string options_markdown();

}  // namespace penumbra
