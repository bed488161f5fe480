// How long work reports its progress: a phase name and the fraction done, called from any
// thread (callers serialise). The command line draws it; the core only calls it.
#pragma once

#include <functional>

namespace penumbra {

using ProgressFn = std::function<void(const char* phase, double fraction)>;

}  // namespace penumbra
