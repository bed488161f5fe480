// The two-pass method under --time-limit: rounds of more pencils, the last complete one kept.
#include <gtest/gtest.h>

#include <cmath>
#include <mutex>
#include <set>
#include <string>

#include "render/render.h"
#include "tests/test_scenes.h"

namespace penumbra {
namespace {

double figure(const RenderStats& s, const std::string& name) {
    for (const auto& [n, v] : s.figures)
        if (n == name) return v;
    return -1;
}

Scene ball_over_floor() {
    Scene s = testing::lit_floor(0.5, {0, 3, 0}, 0.4, Rgb(400.0), 24);
    s.shapes.push_back(Shape{SphereShape{{0.4, 1, 0}, 0.5}, 0, "ball"});
    return s;
}

TEST(TimeBudget, RoundsOfMorePencilsFillTheBudgetAndKeepTheLastCompleteRound) {
    Scene scene = ball_over_floor();
    RenderSettings s;
    s.threads = 2;
    s.bounces = 1;
    // 3 s, not 1.5: beside the suite's other tests on two slow cores, 1.5 s once held only the
    // first round (a run alone takes 1.4 s in all). What is asserted does not depend on it.
    s.time_limit = 3;
    // Anti-aliasing, run last against the deadline, may be cut short on a loaded machine (a
    // warning, not an incomplete render): the kept image would then not be the untimed one.
    // So may the eye pass's passes after its first, which it always completes: one sample a
    // pixel keeps the comparison to the maps, which are what this test is about (it failed
    // once in a dozen runs beside a busy render with the default 4).
    s.anti_aliasing = false;
    s.spp = 1;
    std::mutex m;
    std::set<std::string> phases;
    RenderResult timed = render(scene, s, [&](const char* phase, double) {
        std::lock_guard<std::mutex> lock(m);
        phases.insert(phase);
    });
    ASSERT_TRUE(timed.stats.complete);
    int rounds = int(figure(timed.stats, "rounds"));
    double pencils = figure(timed.stats, "round_light_rays");
    // A small scene's rounds are quick: several fit in 3 s, each with 4x the pencils.
    EXPECT_GE(rounds, 2);
    EXPECT_EQ(pencils, 1024.0 * std::pow(4.0, rounds - 1));
    EXPECT_TRUE(phases.count("round 1: light pass"));
    EXPECT_TRUE(phases.count("round " + std::to_string(rounds) + ": eye pass"));

    // The kept round is the render without a time limit at its pencils: same image.
    RenderSettings untimed = s;
    untimed.time_limit = 0;
    untimed.light_rays = int64_t(pencils);
    RenderResult same = render(scene, untimed);
    EXPECT_EQ(same.image.pixels, timed.image.pixels);
    // And without a time limit there are no rounds.
    EXPECT_EQ(figure(same.stats, "rounds"), -1);
}

}  // namespace
}  // namespace penumbra
