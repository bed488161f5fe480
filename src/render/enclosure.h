// Luminaires shut inside a closed opaque surface that the camera is outside of: no light they
// emit can reach anything the camera sees, so both methods leave them out (with a warning),
// instead of the light pass spending its time inside the enclosure and its shadow deposits
// failing to cancel the analytic direct term outside (issue: a luminaire in a closed occluder).
#pragma once

#include <string>
#include <vector>

#include "geometry/traceable_scene.h"
#include "scene/scene.h"

namespace penumbra {

struct EnclosedLuminaire {
    int luminaire = 0;      // index into the scene's luminaires
    std::string enclosure;  // the shape's name
};

// A luminaire counts as enclosed by a shape when every surface of the shape is closed, its
// material is not a dielectric, the luminaire's whole sphere is inside it (the centre by the
// parity of crossings along rays, and clear of the surface by more than the radius), and the
// camera is outside it.
std::vector<EnclosedLuminaire> enclosed_luminaires(const TraceableScene& scene,
                                                   const Camera& camera);

}  // namespace penumbra
