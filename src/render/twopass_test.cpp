// Scene-level tests of the two-pass method against closed forms, exact quadrature and the
// reference path tracer (ALGORITHM.md 7).
#include <gtest/gtest.h>

#include "core/image_metrics.h"
#include "optics/luminaire.h"
#include "render/render.h"
#include "tests/test_scenes.h"
#include "tests/twopass_fixture.h"

namespace penumbra {
namespace {

using testing::TwoPass;

// Exact irradiance at floor point x (normal +y) from a spherical luminaire partly hidden by
// an opaque sphere: L times the integral of cos over the visible part of the luminaire's
// cone, by a fine polar grid over the cone.
double visible_irradiance(const SphereLuminaire& l, Vec3 occ_c, double occ_r, Vec3 x) {
    auto cone = sphere_cone(l, x);
    const int nr = 300, np = 300;
    double sum = 0;
    Frame f(cone->axis);
    for (int i = 0; i < nr; ++i)
        for (int j = 0; j < np; ++j) {
            // Uniform in solid angle: 1 - cos uniform in [0, 1 - cos_max].
            double omc = (i + 0.5) / nr * cone->one_minus_cos;
            double cos_t = 1 - omc, sin_t = std::sqrt(omc * (2 - omc));
            double phi = 2 * kPi * (j + 0.5) / np;
            Vec3 d = f.to_world({sin_t * std::cos(phi), sin_t * std::sin(phi), cos_t});
            double cos_r = d.y;
            if (cos_r <= 0) continue;
            Vec3 oc = x - occ_c;
            double b = dot(oc, d), c = dot(oc, oc) - occ_r * occ_r;
            bool blocked = b * b - c > 0 && -b - std::sqrt(b * b - c) > 0;
            if (!blocked) sum += cos_r;
        }
    return luminaire_radiance(l).x * sum * cone->solid_angle() / (nr * np);
}

Scene sphere_over_floor(double light_radius) {
    Scene s = testing::lit_floor(0.5, {0, 3, 0}, light_radius, Rgb(400.0), 64);
    s.shapes.push_back(Shape{SphereShape{{0, 1, 0}, 0.5}, 0, "ball"});
    return s;
}

TEST(TwoPass, UnoccludedPlaneIsTheClosedForm) {
    Scene s = testing::lit_floor(0.5, {0.3, 1.2, -0.2}, 0.3, Rgb(100.0), 32);
    RenderSettings lps;
    lps.bounces = 0;  // a lone plane has nothing to reflect onto, but keep it to direct light
    TwoPass tp(s, lps);
    const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
    for (double x : {-2.5, -1.0, 0.0, 0.4, 1.7})
        for (double z : {-2.0, 0.0, 2.5}) {
            double expected = unoccluded_irradiance(l, {x, 0, z}, {0, 1, 0}).x;
            EXPECT_NEAR(tp.floor_irradiance(x, z), expected, 1e-9 * expected);
        }
    // Nothing occludes: nothing is deposited as occluded.
    EXPECT_EQ(tp.occluded().total_power(), Rgb(0.0));
}

TEST(TwoPass, UmbraOfALargeOccluderIsDark) {
    Scene s = testing::lit_floor(0.5, {0, 3, 0}, 0.1, Rgb(400.0), 64);
    s.shapes.push_back(Shape{testing::floor_quad(1.0, 1.0), 0, "roof"});
    for (ShadowForm form : {ShadowForm::Negative, ShadowForm::Ratio}) {
        RenderSettings lps;
        lps.shadow_form = form;
        lps.light_rays = 1 << 18;
        lps.bounces = 0;  // direct light only: the umbra is what the shadow lines make
        TwoPass tp(s, lps);
        const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
        for (double x : {0.0, 0.3, -0.5})
            for (double z : {0.0, 0.4}) {
                double analytic = unoccluded_irradiance(l, {x, 0, z}, {0, 1, 0}).x;
                double e = tp.floor_irradiance(x, z);
                EXPECT_GE(e, 0);
                EXPECT_LT(e, 0.01 * analytic) << "form " << int(form) << " at " << x << "," << z;
            }
        // Well outside the shadow the floor is fully lit.
        double far = unoccluded_irradiance(l, {2.6, 0, 0}, {0, 1, 0}).x;
        EXPECT_NEAR(tp.floor_irradiance(2.6, 0), far, 1e-6 * far);
    }
}

// The penumbra profile along a line through the shadow of a sphere, against the exact
// visible fraction of the luminaire; the L1 error is measured relative to the unoccluded
// value over the profile.
double penumbra_l1(const TwoPass& tp, const Scene& s, double x0, double x1, int n) {
    const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
    double err = 0, ref = 0;
    for (int i = 0; i < n; ++i) {
        double x = x0 + (x1 - x0) * (i + 0.5) / n;
        double exact = visible_irradiance(l, {0, 1, 0}, 0.5, {x, 0, 0.05});
        err += std::abs(tp.floor_irradiance(x, 0.05) - exact);
        ref += unoccluded_irradiance(l, {x, 0, 0.05}, {0, 1, 0}).x;
    }
    return err / ref;
}

// The paper's form with uniform sampling, and the default (ratio form, adaptive).
TEST(TwoPass, PenumbraMatchesTheExactVisibleFraction) {
    for (double radius : {0.15, 0.4}) {
        Scene s = sphere_over_floor(radius);
        for (ShadowForm form : {ShadowForm::Negative, ShadowForm::Ratio})
            for (bool adaptive : {form == ShadowForm::Ratio}) {
                RenderSettings lps;
                lps.light_rays = 1 << 20;
                lps.bounces = 0;
                lps.shadow_form = form;
                lps.adaptive = adaptive;
                TwoPass tp(s, lps, MapSettings{});
                // From the umbra's centre out past the penumbra's outer edge.
                double l1 = penumbra_l1(tp, s, 0.0, 1.4, 70);
                std::printf("penumbra L1 (luminaire radius %.2f, %s form, %s): %.4f\n", radius,
                            form == ShadowForm::Ratio ? "ratio" : "negative",
                            adaptive ? "adaptive" : "uniform", l1);
                EXPECT_LT(l1, 0.05) << "luminaire radius " << radius;
                // Without the superquadric of confusion the shadow is hard and the error
                // large: the test can tell the two apart.
                lps.confusion = false;
                TwoPass hard(s, lps, MapSettings{});
                EXPECT_GT(penumbra_l1(hard, s, 0.0, 1.4, 70), 1.5 * l1)
                    << "luminaire radius " << radius;
            }
    }
}

TEST(TwoPass, BoxOnTheFloorShowsNoLeakAtTheContact) {
    Scene s = testing::lit_floor(0.5, {-2, 3, 0}, 0.3, Rgb(400.0), 64);
    s.shapes.push_back(Shape{testing::box_mesh({-0.5, 0, -0.5}, {0.5, 1, 0.5}), 0, "box"});
    RenderSettings lps;
    lps.light_rays = 1 << 20;
    lps.bounces = 0;
    TwoPass tp(s, lps);
    ASSERT_TRUE(tp.scene->surface(1).closed);
    const SphereLuminaire& l = std::get<SphereLuminaire>(s.luminaires[0]);
    // Shadow side, right against the box: the box hides the whole luminaire there, and the
    // confusion cone shrinks to nothing at the contact, so no light leaks in.
    for (double gap : {0.002, 0.005, 0.01, 0.03}) {
        double x = 0.5 + gap;
        double analytic = unoccluded_irradiance(l, {x, 0, 0}, {0, 1, 0}).x;
        EXPECT_LT(tp.floor_irradiance(x, 0), 0.02 * analytic) << "gap " << gap;
    }
    // Lit side: nothing hides the luminaire. Within about two pencil spacings (1.2 cm here)
    // of the base the negative deposits of lines landing under the box still reach out (a
    // dark rim adaptive refinement at the contact is meant to remove); beyond, none.
    for (double gap : {0.04, 0.1}) {
        double xl = -0.5 - gap;
        double lit = unoccluded_irradiance(l, {xl, 0, 0}, {0, 1, 0}).x;
        EXPECT_NEAR(tp.floor_irradiance(xl, 0), lit, 0.01 * lit) << "gap " << gap;
    }
}

// Direct light only (one scattering event) for both methods, so the comparison isolates the
// shadow reconstruction.
TEST(TwoPass, ShadowSceneMatchesThePathTracer) {
    Scene s = sphere_over_floor(0.3);
    s.camera.position = Vec3(0, 3.5, 3.5);
    s.camera.look_at = Vec3(0, 0, 0);
    s.camera.up = Vec3(0, 1, 0);
    s.camera.width = 64;
    s.camera.height = 48;
    RenderSettings rs;
    rs.max_depth = 1;
    rs.method = Method::Path;
    rs.spp = 1024;
    Image reference = render(s, rs).image;
    rs.method = Method::TwoPass;
    rs.spp = 16;
    rs.light_rays = 1 << 20;
    rs.bounces = 0;
    RenderResult tp = render(s, rs);
    ImageError e = compare_images(tp.image, reference);
    std::printf("two-pass vs path tracer: relMSE %.3g, means %.5g / %.5g\n", e.rel_mse, e.mean_a,
                e.mean_b);
    EXPECT_LT(e.rel_mse, 2e-3);
    EXPECT_NEAR(e.mean_a, e.mean_b, 0.01 * e.mean_b);
    // The eye pass casts no shadow rays: every shadow ray counted is a light-pass line
    // segment, and the eye pass's own tally is zero.
    bool found = false;
    for (const auto& [name, v] : tp.stats.figures)
        if (name == "eye_pass_shadow_rays") {
            found = true;
            EXPECT_EQ(v, 0);
        }
    EXPECT_TRUE(found);
    uint64_t lines = 0;
    for (const auto& row : tp.stats.surfaces) lines += row.shadow_rays;
    EXPECT_GT(lines, 0u);
    EXPECT_GE(tp.stats.rays.shadow, lines);  // segments that met a surface, and those that did not
}

}  // namespace
}  // namespace penumbra
