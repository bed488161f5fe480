// The one place threads come from (STYLE.md rule 5): a parallel loop over an index range.
// Callers must make their results independent of the schedule; the loop promises nothing
// about order.
#pragma once

#include <cstddef>
#include <functional>

namespace penumbra {

// Runs body(i) for i in [0, count) on up to `threads` threads (0 = all hardware threads).
void parallel_for(size_t count, int threads, const std::function<void(size_t)>& body);

int hardware_threads();

}  // namespace penumbra
