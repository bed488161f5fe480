#include "core/parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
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
    int n = threads <= 0 ? tbb::this_task_arena::max_concurrency() : threads;
    if (n == 1) {
        for (size_t i = 0; i < count; ++i) body(i);
        return;
    }
    tbb::task_arena arena(n);
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 1),
                          [&](const tbb::blocked_range<size_t>& r) {
                              for (size_t i = r.begin(); i != r.end(); ++i) body(i);
                          });
    });
}

}  // namespace penumbra
