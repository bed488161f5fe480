// CI smoke of the evaluation suite (bench/report.py is the full version): every scene of
// scenes/ that reproduces a plate of the paper is shrunk to a thumbnail, rendered by the
// two-pass method and by the reference path tracer, and the two-pass relMSE against the path
// tracer must stay below a stated per-scene bound.
//
// Two modes, chosen by kFullTransport:
// - direct (false): direct light only. The two-pass light pass runs without caustics and
//   without interreflection (RenderSettings::caustics = false, bounces = 0), and both methods
//   stop at max_depth = 1, so the first diffuse hit seen from the camera (or through one
//   mirror / glass event) gets direct light only; the path tracer's shadow rays stop at glass
//   just as the two-pass shadow lines do. This isolates the shadow reconstruction.
// - full (true): both methods with their full transport (two-pass defaults, path tracer
//   max_depth kFullDepth) and the `full_bound` column.
//
// Bounds are real: BoundsWouldCatchABrokenTwoPass checks that a black image and a two-pass
// render with its shadows broken (point-source shadows, a light pass of 64 pencils) exceed
// them on the scenes where shadows are soft.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "core/image_metrics.h"
#include "io/scene_parser.h"
#include "render/render.h"

namespace penumbra {
namespace {

// Flip to compare full transport (caustics and interreflection) instead of direct light.
constexpr bool kFullTransport = false;
constexpr int kFullDepth = 8;
constexpr int kThumbWidth = 64;

struct SmokeScene {
    const char* file;        // under scenes/
    double direct_bound;     // relMSE bound, direct light only (kFullTransport = false)
    double full_bound;       // relMSE bound, full transport (kFullTransport = true)
    int reference_spp;       // path tracer samples per pixel at thumbnail size
    int full_reference_spp;  // the same, full transport (caustics need many more)
    int64_t light_rays;      // two-pass pencils per luminaire (0 = the default)
};

// Direct-light bounds are 2-3x the relMSE measured when they were set (printed by the
// test; reference noise at 256 spp is part of it), and below what a broken shadow pass
// gives (BoundsWouldCatchABrokenTwoPass). Measured at 34acd02, direct mode:
//   r005 7.5e-4, r025 1.7e-3, r050 4.6e-3, r100 1.2e-2, band 6.7e-3, crystal 3.0e-3,
//   touching 5.7e-4, room 4.3e-4.
// The full-transport bounds are first guesses: measure them when flipping kFullTransport.
const SmokeScene kScenes[] = {
    {"plate1b-r005.json", 2e-3, 2e-2, 256, 1024, 0},
    {"plate1b-r025.json", 4e-3, 2e-2, 256, 1024, 0},
    {"plate1b-r050.json", 1e-2, 2e-2, 256, 1024, 0},
    {"plate1b-r100.json", 2.5e-2, 4e-2, 256, 1024, 0},
    {"plate4-band.json", 1.5e-2, 5e-2, 256, 4096, 0},
    {"plate5-crystal.json", 8e-3, 2e-1, 256, 4096, 2048},
    {"touching.json", 1.5e-3, 2e-2, 256, 1024, 0},
    {"room-spheres.json", 1.5e-3, 5e-2, 256, 2048, 0},
    {"room-panel.json", 3e-3, 5e-2, 256, 2048, 0},  // measured 1.33e-3 when added
};

Scene thumbnail(const char* file) {
    Scene s = load_scene(std::string(PENUMBRA_SOURCE_DIR) + "/scenes/" + file);
    double aspect = double(s.camera.height) / s.camera.width;
    s.camera.width = kThumbWidth;
    s.camera.height = std::max(1, int(std::lround(kThumbWidth * aspect)));
    return s;
}

RenderSettings base_settings(const SmokeScene& sc) {
    RenderSettings rs;
    rs.threads = 0;
    rs.max_depth = kFullTransport ? kFullDepth : 1;
    if (!kFullTransport) {
        rs.caustics = false;
        rs.bounces = 0;
    }
    rs.light_rays = sc.light_rays > 0 ? sc.light_rays : rs.light_rays;
    return rs;
}

Image reference(const Scene& s, const SmokeScene& sc) {
    RenderSettings rs = base_settings(sc);
    rs.method = Method::Path;
    rs.spp = kFullTransport ? sc.full_reference_spp : sc.reference_spp;
    rs.seed = 12345;
    return render(s, rs).image;
}

Image twopass(const Scene& s, const SmokeScene& sc, bool confusion = true, int64_t light_rays = 0) {
    RenderSettings rs = base_settings(sc);
    rs.method = Method::TwoPass;
    rs.spp = 16;
    rs.confusion = confusion;
    if (light_rays > 0) rs.light_rays = light_rays;
    return render(s, rs).image;
}

double bound(const SmokeScene& sc) { return kFullTransport ? sc.full_bound : sc.direct_bound; }

void PrintTo(const SmokeScene& sc, std::ostream* os) { *os << sc.file; }

class EvalSmoke : public ::testing::TestWithParam<SmokeScene> {};

TEST_P(EvalSmoke, TwoPassMatchesThePathTracer) {
    const SmokeScene& sc = GetParam();
    Scene s = thumbnail(sc.file);
    Image ref = reference(s, sc);
    ImageError e = compare_images(twopass(s, sc), ref);
    std::printf("eval smoke %-20s %s: relMSE %.3g (bound %.3g), mean %.4g vs %.4g\n", sc.file,
                kFullTransport ? "full" : "direct", e.rel_mse, bound(sc), e.mean_a, e.mean_b);
    RecordProperty("relmse", std::to_string(e.rel_mse));
    EXPECT_LT(e.rel_mse, bound(sc)) << sc.file;
    EXPECT_NEAR(e.mean_a, e.mean_b, 0.05 * e.mean_b + 1e-4) << sc.file;
}

// The bounds must tell a working two-pass method from a broken one. A black image fails on
// every scene; hard (point-source) shadows or a light pass of a handful of pencils fail
// where shadows are a visible part of the picture.
TEST(EvalSmokeBounds, BoundsWouldCatchABrokenTwoPass) {
    struct Case {
        const char* file;
        bool wide_penumbra;  // hard shadows are visibly wrong at thumbnail size
    };
    for (Case c : {Case{"plate1b-r050.json", true}, Case{"plate1b-r100.json", true},
                   Case{"touching.json", false}}) {
        const SmokeScene* sc = nullptr;
        for (const SmokeScene& s : kScenes)
            if (std::string(s.file) == c.file) sc = &s;
        ASSERT_NE(sc, nullptr);
        Scene s = thumbnail(c.file);
        Image ref = reference(s, *sc);
        Image black(ref.width, ref.height);
        double e_black = compare_images(black, ref).rel_mse;
        double e_few = compare_images(twopass(s, *sc, true, 64), ref).rel_mse;
        double e_hard = compare_images(twopass(s, *sc, false), ref).rel_mse;
        std::printf(
            "eval smoke %-20s broken: black %.3g, 64 pencils %.3g, hard shadows %.3g "
            "(bound %.3g)\n",
            c.file, e_black, e_few, e_hard, bound(*sc));
        EXPECT_GT(e_black, bound(*sc)) << c.file;
        EXPECT_GT(e_few, bound(*sc)) << c.file;
        if (c.wide_penumbra) EXPECT_GT(e_hard, bound(*sc)) << c.file;
    }
}

INSTANTIATE_TEST_SUITE_P(Scenes, EvalSmoke, ::testing::ValuesIn(kScenes),
                         [](const ::testing::TestParamInfo<SmokeScene>& info) {
                             std::string n = info.param.file;
                             n = n.substr(0, n.find('.'));
                             for (char& c : n)
                                 if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                             return n;
                         });

}  // namespace
}  // namespace penumbra
