// The spot diagram (ALGORITHM.md 4, the paper's Fig. 4): the light pass's samples drawn in
// the luminaire's direction parameters (u down, v across), coloured by what they became. It
// is the first thing to look at when a shadow or a caustic is wrong.
#pragma once

#include <cstdint>
#include <vector>

#include "core/image.h"

namespace penumbra {

enum class SpotKind : uint8_t {
    Lit,         // met a surface; nothing to deposit beyond the analytic term
    Shadow,      // its line deposited negative power
    Caustic,     // its pencil went through mirrors or glass to a diffuse surface
    EdgeAdded,   // a child cell, added because its parent straddled an edge
    FocusAdded,  // a child cell, added because its parent's wavefront converged
};

struct SpotSample {
    float u, v;    // cell centre
    float cu, cv;  // cell extent
    SpotKind kind;
    uint8_t depth;  // refinement depth (0 = the initial grid)
};

// Draws the samples of one luminaire: background dark grey, skipped (feeler) regions black.
// With `crop` the view is cropped, with a margin, to the samples that deposited shadows or
// caustics or were added by refinement (or, if there are none, to all that met geometry).
Image draw_spot_diagram(const std::vector<SpotSample>& samples, int width, bool crop = true);

}  // namespace penumbra
