#include "core/parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <thread>

namespace penumbra {

int hardware_threads() {
    unsigned n = std::thread::hardware_concurrency();
    return n == 0 ? 1 : int(n);
}

void parallel_for(size_t count, int threads, const std::function<void(size_t)>& body) {
    if (count == 0) return;
    const int current = tbb::this_task_arena::max_concurrency();
    int n = threads <= 0 ? current : threads;
    if (n == 1) {
        for (size_t i = 0; i < count; ++i) body(i);
        return;
    }
    auto loop = [&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 1),
                          [&](const tbb::blocked_range<size_t>& r) {
                              for (size_t i = r.begin(); i != r.end(); ++i) body(i);
                          });
    };
    // In the current arena when it has the threads asked for. A new arena inside a loop's body
    // would get only the threads that are free: a waiting caller (the main thread) cannot join
    // it, so a nested loop could run on one thread while the outer loop waits for it.
    if (n == current) {
        loop();
        return;
    }
    tbb::task_arena arena(n);
    arena.execute(loop);
}

void with_threads(int threads, const std::function<void()>& body) {
    if (threads <= 0 || threads == tbb::this_task_arena::max_concurrency()) {
        body();
        return;
    }
    tbb::task_arena arena(threads);
    arena.execute(body);
}

}  // namespace penumbra
