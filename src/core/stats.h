// Statistics are a feature (STYLE.md rule 12): counted in the code, reported at the end.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace penumbra {

// Rays cast, by what they are for. Integers, so sums are exact in any order.
struct RayCounts {
    uint64_t camera = 0;      // eye rays from the camera (and their specular continuations)
    uint64_t shadow = 0;      // visibility rays: next-event estimation, or the light pass's
                              // negative-power continuation lines
    uint64_t bounce = 0;      // path-tracer continuation rays after a scattering event
    uint64_t feeler = 0;      // light pass: coarse rays that look for geometry
    uint64_t light = 0;       // light pass: axial and paraxial rays from luminaires
    uint64_t caustic = 0;     // light pass: rays continued through mirrors and glass
    uint64_t diffuse = 0;     // light pass: interreflection rays shot from diffuse hits
    uint64_t wall = 0;        // short rays along a receiver that look for walls on it (light
                              // pass; eye pass, at lookups seen through mirrors and glass)
    uint64_t unoccluded = 0;  // light pass, ratio form: the shadow lines cast again for U's
                              // deposits (light_pass.cpp, the second sweep)

    RayCounts& operator+=(const RayCounts& o) {
        camera += o.camera;
        shadow += o.shadow;
        bounce += o.bounce;
        feeler += o.feeler;
        light += o.light;
        caustic += o.caustic;
        diffuse += o.diffuse;
        wall += o.wall;
        unoccluded += o.unoccluded;
        return *this;
    }
    uint64_t total() const {
        return camera + shadow + bounce + feeler + light + caustic + diffuse + wall + unoccluded;
    }
};

struct RenderStats {
    std::string method;
    // False when a time limit cut the light pass short or a stop request (a signal) ended the
    // render early: the image is what was done so far. `warnings` says what happened.
    bool complete = true;
    std::vector<std::string> warnings;
    RayCounts rays;
    int samples_per_pixel = 0;
    // Wall-clock seconds per phase, in the order they ran.
    std::vector<std::pair<std::string, double>> phase_seconds;
    // Method-specific figures (splats, map memory, shadow rays per surface, ...), in order.
    std::vector<std::pair<std::string, double>> figures;
    // Per-surface rows for the paper's headline figure: shadow rays landing on a surface
    // against the pixels it covers.
    struct SurfaceRow {
        std::string name;
        uint64_t pixels = 0;
        uint64_t shadow_rays = 0;
        uint64_t map_texels = 0;
    };
    std::vector<SurfaceRow> surfaces;

    void add_phase(std::string name, double seconds) {
        phase_seconds.emplace_back(std::move(name), seconds);
    }
    void add_figure(std::string name, double value) {
        figures.emplace_back(std::move(name), value);
    }
};

}  // namespace penumbra
