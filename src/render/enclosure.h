// Luminaires shut in by opaque geometry that the camera is outside of: no light they emit can
// reach anything the camera sees, so both methods leave them out (with a warning), instead of
// the light pass spending its time inside the enclosure and its shadow deposits failing to
// cancel the analytic direct term outside.
//
// Why the two-pass cannot get such a scene right by itself: every shadow line from an enclosed
// luminaire is stopped by a wall close to it, where the luminaire subtends a wide cone, so the
// confusion disc behind the wall (ALGORITHM.md 3.6) is metres wide on the floor outside, and its
// width changes by metres across it. A per-line disc of varying radius does not reproduce a
// uniform field: the occluded map O over the unoccluded map U is not 1 across the umbra (under
// a box of six quads, O / U measured 1.24 near the box and 0.77 towards the floor's edge, a
// visible fraction of up to 0.23 where the exact one is 0). Without the confusion disc the
// same light pass gives 0 exactly. Ordinary occluders, farther from the luminaire and with
// light around them, see little of this; an enclosure is its extreme.
#pragma once

#include <string>
#include <vector>

#include "geometry/traceable_scene.h"
#include "scene/scene.h"

namespace penumbra {

struct EnclosedLuminaire {
    int luminaire = 0;  // index into the scene's luminaires
    // A closed shape's name, or the names of the open surfaces found all round the luminaire.
    std::vector<std::string> enclosure;
    bool closed_shape = false;  // shut in one closed shape (else by open surfaces together)
};

// A luminaire counts as enclosed when either
// - a closed shape holds it: every surface of the shape is closed, its material is not a
//   dielectric, the luminaire's whole sphere is inside it (the centre by the parity of
//   crossings along rays, and clear of the surface by more than the radius), and the camera
//   is outside it; or
// - opaque surfaces seal it in together (six quads as a box): random walks from its centre,
//   2^14 of them, 12 bounces each on the side they arrive on, always meet an opaque surface
//   (none escapes, none meets glass), none of the points they reach sees the camera, and every
//   surface they meet is clear of the luminaire's sphere. This is a flood fill of the space
//   around the luminaire: an opening that a walk of the fill finds, however it is shaped,
//   makes the luminaire count as not enclosed; one too small for any walk to find (below about
//   1e-4 of the walls' area) would be missed.
// `threads` as RenderSettings::threads; the answer does not depend on it.
std::vector<EnclosedLuminaire> enclosed_luminaires(const TraceableScene& scene,
                                                   const Camera& camera, int threads = 0);

// Luminaires sealed in mirrors or glass (Emitter::sealed): indices of those whose whole sphere
// lies inside a closed shape made only of mirror and dielectric surfaces (by the parity of
// crossings, and clear of every surface of the shape by more than its radius), where the box
// bounding that shape meets the box of no other shape's surface. Every line from such a
// luminaire to a diffuse surface then crosses the shape, so its direct light is zero there
// exactly; what gets out is refracted or reflected, and the light pass carries it as caustics.
// Without this, its shadow lines would have to cancel the analytic term over the whole scene,
// which they do only roughly where the shape is near the luminaire (as above: on
// plate5-crystal, a luminaire inside a glass icosahedron, the visible fraction read 0.019 to
// 0.027 on average over the room's six surfaces, and up to 0.37-0.92 in places, where the exact
// one is 0; 256 x 256, 2^20 light rays). A shape another surface may reach into is not trusted
// to seal.
std::vector<int> sealed_luminaires(const TraceableScene& scene);
// Sets Emitter::sealed on those (render() does, before either pass).
void mark_sealed_luminaires(TraceableScene& scene);

// "luminaires[2] is enclosed by 'box' (closed and opaque, ...": the render's warning.
std::string enclosure_warning(const EnclosedLuminaire& e);

}  // namespace penumbra
