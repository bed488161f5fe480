#include "core/parallel.h"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

namespace penumbra {
namespace {

// Every item of a loop nested in another's body runs exactly once.
TEST(Parallel, NestedLoopsRunEveryItemOnce) {
    std::vector<std::atomic<int>> runs(64 * 100);
    parallel_for(64, 0, [&](size_t i) {
        parallel_for(100, 0, [&](size_t j) { runs[i * 100 + j].fetch_add(1); });
    });
    for (const auto& r : runs) ASSERT_EQ(r.load(), 1);
}

// with_threads bounds every loop inside it, nested ones included: one thread means the
// caller's own, and two means at most two.
TEST(Parallel, WithThreadsBoundsEveryLoopInside) {
    const std::thread::id caller = std::this_thread::get_id();
    with_threads(1, [&] {
        EXPECT_EQ(tbb::this_task_arena::max_concurrency(), 1);
        std::atomic<int> elsewhere{0};
        parallel_for(50, 0, [&](size_t) {
            parallel_for(50, 0, [&](size_t) {
                if (std::this_thread::get_id() != caller) elsewhere.fetch_add(1);
            });
        });
        EXPECT_EQ(elsewhere.load(), 0);
    });
    with_threads(2, [&] {
        EXPECT_EQ(tbb::this_task_arena::max_concurrency(), 2);
        std::mutex lock;
        std::set<std::thread::id> seen;
        parallel_for(200, 0, [&](size_t) {
            parallel_for(20, 0, [&](size_t) {
                std::lock_guard<std::mutex> g(lock);
                seen.insert(std::this_thread::get_id());
            });
        });
        EXPECT_LE(seen.size(), 2u);
    });
}

}  // namespace
}  // namespace penumbra
