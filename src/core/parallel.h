// The one place threads come from (STYLE.md rule 5): a parallel loop over an index range.
// Callers must make their results independent of the schedule; the loop promises nothing
// about order.
#pragma once

#include <cstddef>
#include <functional>

namespace penumbra {

// Runs body(i) for i in [0, count) on up to `threads` threads (0 = every thread of the
// current arena: see with_threads). Loops nest: a loop inside another's body shares its
// threads, so a worker that finishes its own items helps with the inner loop's.
void parallel_for(size_t count, int threads, const std::function<void(size_t)>& body);

// Runs body with every parallel_for(.., 0, ..) inside it limited to `threads` threads
// (0 = all hardware threads): the whole of a render, so that --threads bounds every stage.
void with_threads(int threads, const std::function<void()>& body);

int hardware_threads();

}  // namespace penumbra
