// Counter-based random numbers: every stream is a pure function of (seed, key, index), so the
// result never depends on which thread draws it or in what order (determinism at any thread
// count).
#pragma once

#include <cstdint>

#include "core/math.h"

namespace penumbra {

inline uint64_t mix64(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

// SplitMix64 stream keyed by a seed and up to three integers (pixel, pass, luminaire, ...).
class Rng {
  public:
    explicit Rng(uint64_t seed, uint64_t a = 0, uint64_t b = 0, uint64_t c = 0) {
        state_ = mix64(seed ^ 0x9e3779b97f4a7c15ULL);
        state_ = mix64(state_ ^ (a + 0x632be59bd9b4e019ULL));
        state_ = mix64(state_ ^ (b + 0x8cb92ba72f3d8dd7ULL));
        state_ = mix64(state_ ^ (c + 0xd1b54a32d192ed03ULL));
    }
    uint64_t next_u64() {
        state_ += 0x9e3779b97f4a7c15ULL;
        return mix64(state_);
    }
    // Uniform in [0, 1): 53 random bits.
    double uniform() { return double(next_u64() >> 11) * 0x1.0p-53; }
    Vec2 uniform2() {
        double a = uniform();
        return {a, uniform()};
    }

  private:
    uint64_t state_;
};

}  // namespace penumbra
