// The spot diagram draws samples as the cells they stand for, refined ones over coarse ones,
// and crops to where something happens.
#include "lightpass/spot_diagram.h"

#include <gtest/gtest.h>

namespace penumbra {
namespace {

// Where a (u, v) point lands in a diagram showing u in [u0, u1] and v in [v0, v1].
Vec3 pixel_at(const Image& im, double u, double v, double u0, double u1, double v0, double v1) {
    int x = int((v - v0) / (v1 - v0) * im.width), y = int((u - u0) / (u1 - u0) * im.height);
    return im.at(x, y);
}

TEST(SpotDiagram, FillsCellsWithRefinedOnTopCroppedToEvents) {
    std::vector<SpotSample> s = {
        // A child of the shadow cell, listed first: it must still be drawn over its parent.
        {0.525f, 0.625f, 0.05f, 0.05f, SpotKind::EdgeAdded, 1},
        {0.5f, 0.2f, 0.1f, 0.1f, SpotKind::Lit, 0},
        {0.5f, 0.6f, 0.1f, 0.1f, SpotKind::Shadow, 0},
    };
    Image im = draw_spot_diagram(s, 200);
    // The crop spans the shadow cell and its child (u 0.4-0.6, v 0.5-0.7, each extent once
    // either side of the centre) plus 5%: the lit cell at v = 0.2 is left out.
    const double u0 = 0.39, u1 = 0.61, v0 = 0.49, v1 = 0.71;
    ASSERT_EQ(im.width, 200);
    ASSERT_NEAR(im.height, 100, 1);  // v spans twice the angle of u
    for (const Vec3& p : im.pixels) EXPECT_FALSE(p.x == p.y && p.y == p.z && p.x > 0.3);  // no grey
    Vec3 child = pixel_at(im, 0.525, 0.625, u0, u1, v0, v1);
    Vec3 parent = pixel_at(im, 0.475, 0.575, u0, u1, v0, v1);
    Vec3 outside = pixel_at(im, 0.42, 0.52, u0, u1, v0, v1);
    EXPECT_GT(child.x, 0.8);  // edge-added: red
    EXPECT_LT(child.z, 0.2);
    EXPECT_GT(parent.z, 0.8);  // shadow: blue
    EXPECT_LT(parent.x, 0.2);
    EXPECT_NEAR(outside.x, 0.12, 1e-9);  // background
    // Cells of three or more pixels are outlined darker.
    Vec3 corner = pixel_at(im, 0.45 + 1e-4, 0.55 + 1e-4, u0, u1, v0, v1);
    EXPECT_LT(corner.z, parent.z);
}

}  // namespace
}  // namespace penumbra
