// Full transport of the two-pass method against the reference path tracer: diffuse
// interreflection in a closed room, and the demo scene's caustics.
#include <gtest/gtest.h>

#include "core/image_metrics.h"
#include "geometry/camera.h"
#include "geometry/traceable_scene.h"
#include "io/image_io.h"
#include "io/scene_parser.h"
#include "render/render.h"
#include "tests/room.h"
#include "tests/test_scenes.h"

namespace penumbra {
namespace {

TEST(FullTransport, ClosedRoomInterreflectionMatchesThePathTracer) {
    testing::RoomComparison c = testing::compare_room_with_the_path_tracer(
        testing::closed_room(40, SphereLuminaire{{0.3, 1.6, -0.3}, 0.15, Rgb(60.0)}));
    testing::expect_room_matches("closed room", c, 5e-3);
}

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

// The demo scene at 96 x 72 by the two-pass method with its defaults, against a path-traced
// reference of 32768 samples per pixel committed beside the tests (its own noise: relMSE
// about 1.3e-3 in the caustic windows, from 2048 spp measuring 2.2e-2 against it). If the
// demo scene changes, render it again:
//   penumbra render demo-96x72.json -o demo-96x72-path-32768spp.exr --method path \
//     --spp 32768 --seed 77
// with demo-96x72.json the demo with camera width 96 and height 72.
TEST(FullTransport, DemoCausticsMatchThePathTracedReference) {
    const std::string root = PENUMBRA_SOURCE_DIR;
    Scene s = load_scene(root + "/scenes/demo.json");
    s.camera.width = 96;
    s.camera.height = 72;
    Image reference = read_exr(root + "/tests/data/reference-images/demo-96x72-path-32768spp.exr");
    RenderSettings rs = s.render;
    // With the eye pass's anti-aliasing (the default). The ring's right end, pixels (84, 46)
    // and (85, 45), shows the floor at the band's foot in the band's mirror, magnified; kernels
    // that reached across the foot lit it (0.27 and 0.16 against the path tracer's 0.020 and
    // 0.005). With walls (splat.h) the ring window reads 0.0092 and the whole image 0.0016;
    // with --no-clip-walls, 0.0196 and 0.0024.
    RenderResult tp = render(s, rs);
    const PixelWindow glass{38, 45, 58, 60}, band{62, 40, 90, 58};
    ImageError whole = compare_images(tp.image, reference);
    ImageError eg = compare_images(tp.image, reference, glass);
    ImageError eb = compare_images(tp.image, reference, band);
    rs.caustics = false;
    Image without = render(s, rs).image;
    ImageError ng = compare_images(without, reference, glass);
    ImageError nb = compare_images(without, reference, band);
    std::printf(
        "demo: relMSE whole %.3g, glass-ball caustic %.3g (without caustics %.3g), ring "
        "caustic %.3g (without %.3g)\n",
        whole.rel_mse, eg.rel_mse, ng.rel_mse, eb.rel_mse, nb.rel_mse);
    EXPECT_LT(whole.rel_mse, 2e-3);
    EXPECT_LT(eg.rel_mse, 8e-3);
    EXPECT_LT(eb.rel_mse, 1.2e-2);
    EXPECT_GT(ng.rel_mse, 2 * eg.rel_mse);
    EXPECT_GT(nb.rel_mse, 2 * eb.rel_mse);
}

}  // namespace
}  // namespace penumbra
