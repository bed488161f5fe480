#include "reference/bdpt.h"

#include <gtest/gtest.h>

#include "geometry/camera.h"
#include "optics/bsdf.h"
#include "optics/luminaire.h"
#include "render/render.h"
#include "tests/test_scenes.h"

namespace penumbra {
namespace {

Material glass(double ior = 1.5) {
    Material m;
    m.name = "glass";
    m.type = MaterialType::Dielectric;
    m.ior = ior;
    return m;
}

Image render_with(const Scene& s, Method method, int spp, int max_depth = 8, int threads = 2) {
    RenderSettings rs;
    rs.method = method;
    rs.spp = spp;
    rs.threads = threads;
    rs.max_depth = max_depth;
    return render(s, rs).image;
}

// Means of the red channel over square blocks of `block` pixels, skipping blocks the reference
// leaves dark (where a relative comparison means nothing).
struct BlockComparison {
    double worst = 0;     // largest relative difference of a block
    double mean_rel = 0;  // relative difference of the image means
    int blocks = 0;
};
BlockComparison compare_blocks(const Image& a, const Image& ref, int block) {
    BlockComparison out;
    double ma = 0, mr = 0;
    for (size_t i = 0; i < a.pixels.size(); ++i) ma += a.pixels[i].x, mr += ref.pixels[i].x;
    out.mean_rel = std::abs(ma - mr) / mr;
    double level = mr / double(a.pixels.size());
    for (int by = 0; by + block <= a.height; by += block)
        for (int bx = 0; bx + block <= a.width; bx += block) {
            double sa = 0, sr = 0;
            for (int y = by; y < by + block; ++y)
                for (int x = bx; x < bx + block; ++x) sa += a.at(x, y).x, sr += ref.at(x, y).x;
            if (sr < 0.05 * level * block * block) continue;
            out.worst = std::max(out.worst, std::abs(sa - sr) / sr);
            ++out.blocks;
        }
    return out;
}

// A floor under a luminaire with a diffuse ball casting a shadow and bouncing light.
Scene diffuse_scene(int size) {
    Scene s = testing::lit_floor(0.6, {0.8, 2.2, 0.3}, 0.25, Rgb(60.0), size);
    s.materials.push_back(testing::diffuse("ball", 0.7));
    s.shapes.push_back(Shape{SphereShape{{-0.2, 0.6, 0.1}, 0.6}, 1, "ball"});
    s.shapes.push_back(
        Shape{QuadShape{{Vec3(-3, 0, -1.5), Vec3(-3, 2, -1.5), Vec3(3, 2, -1.5), Vec3(3, 0, -1.5)}},
              0, "wall"});
    return s;
}

TEST(Bdpt, EqualsThePathTracerOnADiffuseScene) {
    Scene s = diffuse_scene(24);
    Image path = render_with(s, Method::Path, 1024);
    Image bd = render_with(s, Method::Bdpt, 256);
    BlockComparison c = compare_blocks(bd, path, 4);
    std::printf("diffuse scene: image means differ by %.4f, worst 4x4 block by %.4f (%d blocks)\n",
                c.mean_rel, c.worst, c.blocks);
    ASSERT_GT(c.blocks, 24);
    EXPECT_LT(c.mean_rel, 0.01);
    EXPECT_LT(c.worst, 0.05);
}

// The path tracer's white furnace (see path_tracer_test.cpp): L_wall = rho / pi * E_direct /
// (1 - rho (1 - (r / Rw)^2)). Light tracing reaches the pinhole inside the sphere too.
TEST(Bdpt, WhiteFurnaceMatchesGeometricSeries) {
    const double rho = 0.8, Rw = 2, r = 0.25, phi = 50;
    Scene s;
    s.camera.position = Vec3(0, 0, 1.0);
    s.camera.look_at = Vec3(0, 0, 2);
    s.camera.fov_degrees = 30;
    s.camera.width = s.camera.height = 16;
    s.materials.push_back(testing::diffuse("wall", rho));
    s.luminaires.push_back(SphereLuminaire{{0, 0, 0}, r, Rgb(phi)});
    s.shapes.push_back(Shape{SphereShape{{0, 0, 0}, Rw}, 0, "wall"});
    Image img = render_with(s, Method::Bdpt, 256, 200);
    double e_direct = phi / (4 * kPi * Rw * Rw);
    double expected = rho / kPi * e_direct / (1 - rho * (1 - (r / Rw) * (r / Rw)));
    double mean = 0;
    for (const Vec3& p : img.pixels) mean += p.x / double(img.pixels.size());
    std::printf("furnace: %.6f, expected %.6f\n", mean, expected);
    EXPECT_NEAR(mean, expected, 0.01 * expected);
    EXPECT_GT(mean, 1.5 * rho / kPi * e_direct);
}

TEST(Bdpt, ImagesIdenticalAcrossThreadCounts) {
    Scene s = testing::lit_floor(0.7, {0, 1, 0}, 0.3, Rgb(30.0), 40);
    s.materials.push_back(glass());
    s.shapes.push_back(Shape{SphereShape{{0.5, 0.4, 0.3}, 0.4}, 1, "ball"});
    Image one = render_with(s, Method::Bdpt, 3, 8, 1);
    Image two = render_with(s, Method::Bdpt, 3, 8, 2);
    Image seven = render_with(s, Method::Bdpt, 3, 8, 7);
    EXPECT_TRUE(one.pixels == two.pixels);
    EXPECT_TRUE(one.pixels == seven.pixels);
}

// Glass and mirror under a large luminaire, where the path tracer converges too.
TEST(Bdpt, AgreesWithThePathTracerOnGlassAndMirrorUnderALargeLuminaire) {
    Scene s = testing::lit_floor(0.6, {0.4, 2.0, -0.2}, 0.6, Rgb(80.0), 24);
    s.materials.push_back(glass());
    s.materials.push_back(testing::mirror("chrome"));
    s.shapes.push_back(Shape{SphereShape{{-0.4, 0.45, 0.2}, 0.45}, 1, "ball"});
    s.shapes.push_back(Shape{CylinderShape{{0.8, 0, 0.6}, {0.8, 0.5, 0.6}, 0.5, false}, 2, "ring"});
    Image path = render_with(s, Method::Path, 2048);
    Image bd = render_with(s, Method::Bdpt, 512);
    BlockComparison c = compare_blocks(bd, path, 6);
    std::printf("glass and mirror: image means differ by %.4f, worst block by %.4f (%d)\n",
                c.mean_rel, c.worst, c.blocks);
    ASSERT_GT(c.blocks, 12);
    EXPECT_LT(c.mean_rel, 0.01);
    EXPECT_LT(c.worst, 0.04);
}

// An estimate and its standard error, from independent passes over the image.
struct Estimate {
    double mean = 0, error = 0;
};

// The mean over the image of `set`'s strategies alone (splats included), `spp` passes.
Estimate strategy_mean(const Scene& s, BdptStrategies set, int spp) {
    TraceableScene ts(s);
    bdpt::Context ctx(ts, s.camera);
    BdptSettings bs;
    bs.strategies = set;
    std::vector<CameraSplat> splats;
    RayCounts counts;
    int n = s.camera.width * s.camera.height;
    double sum = 0, sum2 = 0;
    for (int p = 0; p < spp; ++p) {
        double pass = 0;
        for (int i = 0; i < n; ++i) {
            Rng rng(7, uint64_t(set), uint64_t(i), uint64_t(p));
            Vec2 j = rng.uniform2();
            splats.clear();
            pass += bdpt_sample(ctx, i % s.camera.width + j.x, i / s.camera.width + j.y, rng, bs,
                                counts, splats)
                        .x;
            for (const CameraSplat& c : splats) pass += c.value.x;
        }
        pass /= n;
        sum += pass;
        sum2 += pass * pass;
    }
    Estimate e;
    e.mean = sum / spp;
    e.error = std::sqrt(std::max(0.0, sum2 / spp - e.mean * e.mean) / (spp - 1));
    return e;
}

// The adjoint of refraction. A luminaire inside a glass ball lights the floor only through
// the glass. The camera's strategies carry radiance across the interface (scaled by eta^2 at
// each crossing); light tracing carries importance (not scaled). They must agree within their
// noise; with the scaling on both or neither, they would differ by n^2 = 2.25.
TEST(Bdpt, RefractionAdjointLightTracingAgreesWithCameraStrategies) {
    Scene s = testing::lit_floor(0.6, {0, 0.8, 0}, 0.25, Rgb(40.0), 16);
    s.materials.push_back(glass());
    s.shapes.push_back(Shape{SphereShape{{0, 0.8, 0}, 0.5}, 1, "ball"});
    // The floor beside the ball, not the ball (light tracing cannot see through glass).
    s.camera.position = Vec3(0, 0.6, 2.4);
    s.camera.look_at = Vec3(0, 0, 1.0);
    s.camera.up = Vec3(0, 1, 0);
    s.camera.fov_degrees = 20;
    Estimate camera = strategy_mean(s, BdptStrategies::CameraOnly, 400);
    Estimate light = strategy_mean(s, BdptStrategies::LightOnly, 400);
    Estimate all = strategy_mean(s, BdptStrategies::All, 200);
    std::printf(
        "luminaire in glass: camera strategies %.5f +- %.5f, light tracing %.5f +- %.5f, "
        "all %.5f +- %.5f\n",
        camera.mean, camera.error, light.mean, light.error, all.mean, all.error);
    double noise = std::hypot(camera.error, light.error);
    ASSERT_LT(noise, 0.03 * light.mean);  // fine enough to tell a factor 2.25 apart
    EXPECT_LT(std::abs(camera.mean - light.mean), 4 * noise);
    EXPECT_LT(std::abs(all.mean - light.mean), 4 * std::hypot(all.error, light.error));
}

// A glass ball with an aperture stop above it, lit by a small luminaire at 2 f from the ball's
// centre (f = n r / (2 (n - 1)), a ball lens's principal planes at its centre): the paraxial
// image is at 2 f below. Seen in the bdpt image, the floor's caustic gathers into the pixels at
// the axis when the floor is there, and spreads when it is 0.4 above or below.
struct FloorSpot {
    double central = 0, total = 0;
    double peak_dx = 0, peak_dy = 0;  // brightest pixel from the axis point, in pixels
};
FloorSpot ball_lens_spot(double floor_y) {
    const double r = 0.5, ior = 1.5, f = ior * r / (2 * (ior - 1)), a = 0.05;
    Scene s = testing::lit_floor(0.5, {0, 2 * f, 0}, 1e-3, Rgb(100.0), 32);
    s.shapes[0].geometry = testing::floor_quad(0.4, floor_y);
    s.materials.push_back(glass(ior));
    s.materials.push_back(testing::diffuse("black", 0));
    s.shapes.push_back(Shape{SphereShape{{0, 0, 0}, r}, 1, "ball"});
    double y = 1.2 * r, L = 3.0;
    auto quad = [&](double x0, double x1, double z0, double z1) {
        return QuadShape{{Vec3(x0, y, z0), Vec3(x0, y, z1), Vec3(x1, y, z1), Vec3(x1, y, z0)}};
    };
    for (QuadShape q :
         {quad(-L, -a, -L, L), quad(a, L, -L, L), quad(-a, a, a, L), quad(-a, a, -L, -a)})
        s.shapes.push_back(Shape{q, 2, "stop"});
    Vec3 axis_point(0, floor_y, 0);
    s.camera.position = axis_point + Vec3(0, 0.9, 1.5);
    s.camera.look_at = axis_point;
    s.camera.up = Vec3(0, 1, 0);
    s.camera.fov_degrees = 4;
    Image img = render_with(s, Method::Bdpt, 256, 4);
    PinholeCamera cam(s.camera);
    double ax, ay;
    cam.project(axis_point, ax, ay);
    FloorSpot spot;
    double best = -1;
    for (int py = 0; py < img.height; ++py)
        for (int px = 0; px < img.width; ++px) {
            double v = img.at(px, py).x;
            double dx = px + 0.5 - ax, dy = py + 0.5 - ay;
            spot.total += v;
            if (std::hypot(dx, dy) <= 1.5) spot.central += v;
            if (v > best) best = v, spot.peak_dx = dx, spot.peak_dy = dy;
        }
    return spot;
}

TEST(Bdpt, BallLensFocusIsWhereTheClosedFormPutsIt) {
    const double f = 1.5 * 0.5 / (2 * 0.5);
    FloorSpot focused = ball_lens_spot(-2 * f);
    FloorSpot above = ball_lens_spot(-2 * f + 0.4);
    FloorSpot below = ball_lens_spot(-2 * f - 0.4);
    std::printf(
        "ball lens: central fraction at the focus %.3f, 0.4 above %.3f, 0.4 below %.3f; "
        "peak %.1f, %.1f px from the axis\n",
        focused.central / focused.total, above.central / above.total, below.central / below.total,
        focused.peak_dx, focused.peak_dy);
    ASSERT_GT(focused.total, 0);
    EXPECT_LT(std::hypot(focused.peak_dx, focused.peak_dy), 1.5);
    EXPECT_GT(focused.central / focused.total, 0.5);
    EXPECT_LT(above.central / above.total, 0.5 * focused.central / focused.total);
    EXPECT_LT(below.central / below.total, 0.5 * focused.central / focused.total);
}

// The mirror ring's nephroid (caustics_test.cpp has the closed form): seen from above in a
// bdpt image, the light along the axis of symmetry falls off fastest at the cusp, at the
// paraxial focus 1 / (2 / R - 1 / s) from the far wall, s the source's distance from it.
TEST(Bdpt, MirrorRingNephroidCuspIsAtTheParaxialFocus) {
    const double R = 1, H = 0.6, light_x = 2.5, light_y = 1.5;
    Scene s = testing::lit_floor(0.5, {light_x, light_y, 0}, 0.01, Rgb(300.0), 16);
    s.materials.push_back(testing::mirror("chrome"));
    s.shapes.push_back(Shape{CylinderShape{{0, 0, 0}, {0, H, 0}, R, false}, 1, "ring"});
    // Image x is world x over [-1.05, 0.05]; a strip of rows about z = 0.
    const int width = 32, height = 4;
    s.camera.position = Vec3(-0.5, 4, 0);
    s.camera.look_at = Vec3(-0.5, 0, 0);
    s.camera.up = Vec3(0, 0, -1);
    s.camera.width = width;
    s.camera.height = height;
    double half_width = 0.55;
    s.camera.fov_degrees = 2 * std::atan(half_width / 4 * height / width) * 180 / kPi;
    Image img = render_with(s, Method::Bdpt, 4096, 2);
    std::vector<double> xs, es;
    for (int px = 0; px < width; ++px) {
        double e = 0;
        for (int py = 0; py < height; ++py) e += img.at(px, py).x;
        xs.push_back(-0.5 + (2 * (px + 0.5) / width - 1) * half_width);
        es.push_back(e);
    }
    double focus = 1 / (2 / R - 1 / (light_x + R));
    double cusp_x = -R + focus;
    size_t peak = size_t(std::max_element(es.begin(), es.end()) - es.begin());
    size_t edge = peak;
    for (size_t k = peak; k + 1 < es.size(); ++k)
        if (es[k] - es[k + 1] > es[edge] - es[edge + 1]) edge = k;
    double cusp_found = 0.5 * (xs[edge] + xs[edge + 1]);
    double pixel = 2 * half_width / width;
    std::printf("nephroid in bdpt: brightest at x = %.3f, cusp at %.3f, expected %.3f\n", xs[peak],
                cusp_found, cusp_x);
    EXPECT_GT(es[peak], 2 * es.back());
    EXPECT_NEAR(cusp_found, cusp_x, 2 * pixel);
}

// MIS: for a path of any length, the weights every strategy would give it sum to one. Paths
// come from camera random walks that ended on the luminaire through diffuse, mirror and glass
// vertices; each strategy's subpaths are rebuilt from the same points with extend() (the
// densities the walks record) and weighed by mis_weight (the densities connections recompute).
// A floor and a ceiling, a glass ball and a mirror wall, under `light`.
Scene mis_scene(const Luminaire& light) {
    Scene s = testing::lit_floor(0.6, {0.3, 1.6, 0.2}, 0.4, Rgb(50.0), 16);
    s.luminaires = {light};
    s.camera.position = Vec3(0, 1.5, 3);
    s.camera.look_at = Vec3(0, 0.5, 0);
    s.camera.up = Vec3(0, 1, 0);
    s.materials.push_back(glass());
    s.materials.push_back(testing::mirror("chrome"));
    s.shapes.push_back(Shape{SphereShape{{-0.5, 0.4, 0}, 0.4}, 1, "ball"});
    s.shapes.push_back(
        Shape{QuadShape{{Vec3(-3, 0, -1), Vec3(-3, 2, -1), Vec3(3, 2, -1), Vec3(3, 0, -1)}}, 2,
              "mirror"});
    s.shapes.push_back(Shape{testing::floor_quad(3, 2.5), 0, "ceiling"});
    return s;
}

void expect_mis_weights_sum_to_one(const Scene& s) {
    TraceableScene ts(s);
    bdpt::Context ctx(ts, s.camera);
    PinholeCamera cam(s.camera);
    int paths = 0, with_delta = 0, multi = 0;
    for (uint64_t seed = 0; seed < 4000 && paths < 200; ++seed) {
        Rng rng(3, seed);
        // A camera walk, recorded as points, until it meets the luminaire.
        std::vector<Hit> hits;
        Ray ray = cam.ray(rng.uniform() * 16, rng.uniform() * 16);
        bool lit = false;
        for (int depth = 0; depth < 6; ++depth) {
            Hit h = ts.intersect(ray);
            if (!h.hit_anything()) break;
            hits.push_back(h);
            if (h.hit_luminaire()) {
                lit = true;
                break;
            }
            const Material& m = ts.material_of(h.surface);
            Vec3 n = dot(h.ng, ray.direction) < 0 ? h.ng : -h.ng;
            Vec3 dir = m.type == MaterialType::Diffuse
                           ? sample_cosine_hemisphere(n, rng.uniform2())
                           : (m.type == MaterialType::Mirror ? reflect(ray.direction, n) : [&] {
                                 auto sp = split_dielectric(m, ray.direction, h.ng);
                                 return sp.transmitted && rng.uniform() < 0.5
                                            ? sp.transmitted->direction
                                            : sp.reflected.direction;
                             }());
            ray = ts.spawn_ray(h, dir);
        }
        if (!lit || hits.size() < 2) continue;
        // The full path x_0 (luminaire) .. x_k (camera).
        const int k = int(hits.size());
        auto vertex_at = [&](int i) {  // x_i for 0 <= i < k
            const Hit& h = hits[size_t(k - 1 - i)];
            return h.hit_luminaire() ? bdpt::light_vertex(ctx, h.luminaire, h.p, h.ng, Rgb(1.0))
                                     : bdpt::surface_vertex(ctx, h, Rgb(1.0));
        };
        double sum = 0;
        int nonzero = 0;
        bool any_delta = false;
        for (int sv = 0; sv <= k; ++sv) {
            int t = k + 1 - sv;
            std::vector<bdpt::Vertex> light, eye{bdpt::camera_vertex(ctx)};
            if (sv >= 1) light.push_back(vertex_at(0));
            for (int i = 1; i < sv; ++i) bdpt::extend(ctx, light, vertex_at(i));
            for (int i = k - 1; i >= sv; --i) bdpt::extend(ctx, eye, vertex_at(i));
            for (const auto& v : light) any_delta |= v.delta;
            for (const auto& v : eye) any_delta |= v.delta;
            double w = bdpt::mis_weight(ctx, light.data(), sv, eye.data(), t, BdptStrategies::All);
            // A strategy that would connect at a mirror or glass vertex cannot sample the path.
            if (sv >= 1 && (vertex_at(sv - 1).delta || (sv < k && vertex_at(sv).delta)))
                EXPECT_EQ(w, 0) << "seed " << seed << " s " << sv;
            sum += w;
            nonzero += w > 0;
        }
        EXPECT_NEAR(sum, 1, 1e-9) << "seed " << seed << " k " << k;
        ++paths;
        with_delta += any_delta;
        multi += nonzero >= 2;
    }
    std::printf("MIS: %d paths, %d through mirror or glass, %d with two strategies or more\n",
                paths, with_delta, multi);
    EXPECT_GE(paths, 100);
    EXPECT_GT(with_delta, 10);
    EXPECT_GT(multi, 50);
}

TEST(Bdpt, MisWeightsOfAllStrategiesSumToOne) {
    expect_mis_weights_sum_to_one(mis_scene(SphereLuminaire{{0.3, 1.6, 0.2}, 0.4, Rgb(50.0)}));
}

// The same under planar luminaires: a rectangle (spherical-rectangle connections), a
// two-sided disc (area-sampled connections, either face) and a triangle.
TEST(Bdpt, MisWeightsSumToOneUnderPlanarLuminaires) {
    const Luminaire lights[] = {
        QuadLuminaire{{Vec3(-0.2, 1.6, -0.2), Vec3(0.6, 1.6, -0.2), Vec3(0.6, 1.6, 0.5),
                       Vec3(-0.2, 1.6, 0.5)},
                      Rgb(50.0),
                      false},
        DiscLuminaire{{0.3, 1.6, 0.2}, normalize(Vec3(0.3, -1, 0)), 0.4, Rgb(50.0), true},
        PolygonLuminaire{
            {Vec3(-0.6, 1.6, -0.5), Vec3(0.3, 1.7, 0.9), Vec3(1.1, 1.6, -0.4)}, Rgb(50.0), false},
    };
    for (const Luminaire& l : lights) expect_mis_weights_sum_to_one(mis_scene(l));
}

// Bdpt and the path tracer agree under a ceiling panel and under a two-sided disc.
TEST(Bdpt, EqualsThePathTracerUnderPlanarLuminaires) {
    const Luminaire lights[] = {
        QuadLuminaire{
            {Vec3(0.3, 2.2, 0), Vec3(1.3, 2.2, 0), Vec3(1.3, 2.2, 0.6), Vec3(0.3, 2.2, 0.6)},
            Rgb(60.0),
            false},
        DiscLuminaire{{0.8, 2.0, 0.3}, normalize(Vec3(-0.4, -1, 0)), 0.35, Rgb(60.0), true},
    };
    for (const Luminaire& l : lights) {
        Scene s = diffuse_scene(24);
        s.luminaires = {l};
        Image path = render_with(s, Method::Path, 2048);
        Image bd = render_with(s, Method::Bdpt, 512);
        BlockComparison c = compare_blocks(bd, path, 4);
        std::printf(
            "planar luminaire: image means differ by %.4f, worst 4x4 block by %.4f (%d blocks)\n",
            c.mean_rel, c.worst, c.blocks);
        ASSERT_GT(c.blocks, 24);
        EXPECT_LT(c.mean_rel, 0.01);
        EXPECT_LT(c.worst, 0.05);
    }
}

}  // namespace
}  // namespace penumbra
