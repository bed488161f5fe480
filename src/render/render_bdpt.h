// render() for --method bdpt: the bidirectional path tracer over the deterministic pass loop.
#pragma once

#include "geometry/traceable_scene.h"
#include "render/render.h"

namespace penumbra {

RenderResult render_bdpt(const Scene& scene, const TraceableScene& traceable,
                         const RenderSettings& settings, const ProgressFn& progress);

}  // namespace penumbra
