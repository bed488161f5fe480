// render(): a validated scene in, images and statistics out; no files (STYLE.md rule 3).
#pragma once

#include <string>
#include <vector>

#include "core/image.h"
#include "core/stats.h"
#include "render/progressive.h"
#include "scene/scene.h"

namespace penumbra {

struct NamedImage {
    std::string name;
    std::string part;  // maps: irradiance, visible, caustics or interreflection
    Image image;
};

struct RenderResult {
    Image image;
    RenderStats stats;
    std::vector<NamedImage>
        maps;  // illumination maps and their parts, when asked for (two-pass only)
    std::vector<NamedImage> spot_diagrams;  // one per luminaire, when asked for
};

RenderResult render(const Scene& scene, const RenderSettings& settings,
                    const ProgressFn& progress = {});

}  // namespace penumbra
