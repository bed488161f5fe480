#include "render/limits.h"

#include <algorithm>
#include <cstdio>
#include <type_traits>
#include <variant>

#include "lightpass/light_pass.h"
#include "maps/illumination_map.h"
#include "maps/map_sets.h"

namespace penumbra {

namespace {

constexpr double kMiB = 1024.0 * 1024.0;

std::string bytes_text(double bytes) {
    char buf[64];
    if (bytes >= 1e4 * 1024 * kMiB)
        std::snprintf(buf, sizeof buf, "%.3g GiB", bytes / (1024 * kMiB));
    else if (bytes >= 1024 * kMiB)
        std::snprintf(buf, sizeof buf, "%.1f GiB", bytes / (1024 * kMiB));
    else
        std::snprintf(buf, sizeof buf, "%.1f MiB", bytes / kMiB);
    return buf;
}

std::string number_text(double x) {
    char buf[64];
    std::snprintf(buf, sizeof buf, x < 1e15 ? "%.0f" : "%.3g", x);
    return buf;
}

const char* kMemoryFlag = "--memory-limit, render.memory_limit_mb";

}  // namespace

int map_sets_for(const Scene& scene, const RenderSettings& settings) {
    return MapSets::set_count(scene.luminaires.size(),
                              MapSetOptions{settings.shadow_form, false, settings.keep_maps});
}

ResourceEstimate estimate_resources(const Scene& scene, const RenderSettings& settings) {
    ResourceEstimate e;
    double pixels = double(scene.camera.width) * double(scene.camera.height);
    e.image_bytes = pixels * kImageBytesPerPixel;
    double triangles = 0, map_triangles = 0;
    for (const Shape& shape : scene.shapes) {
        if (const auto* mesh = std::get_if<MeshShape>(&shape.geometry)) {
            double n = std::max(double(mesh->triangles.size()), double(mesh->counted_triangles));
            triangles += n;
            if (scene.materials[size_t(shape.material)].type == MaterialType::Diffuse)
                map_triangles += n;
            if (mesh->counted_triangles > 0) e.counted = true;
            if (n > e.largest_mesh_triangles) {
                e.largest_mesh_triangles = n;
                e.largest_mesh =
                    "'" + shape.name + "'" +
                    (mesh->source.empty() || mesh->source == "inline" ? ""
                                                                      : " (" + mesh->source + ")");
            }
        }
    }
    e.scene_bytes = triangles * kSceneBytesPerTriangle;
    if (settings.method == Method::TwoPass) {
        // The largest grid of one source: a one-sided planar luminaire traced from a single
        // patch has a sphere grid of twice light_rays cells, its back half skipped
        // (light_pass.cpp, source_grids).
        bool one_patch_one_side =
            settings.area_patches == 1 &&
            std::any_of(scene.luminaires.begin(), scene.luminaires.end(), [](const Luminaire& l) {
                return std::visit(
                    [](const auto& v) {
                        if constexpr (std::is_same_v<std::decay_t<decltype(v)>, SphereLuminaire>)
                            return false;
                        else
                            return !v.two_sided;
                    },
                    l);
            });
        e.grid_bytes = light_pass_grid_bytes(settings.light_rays * (one_patch_one_side ? 2 : 1),
                                             settings.keep_spots);
        e.pencils = double(scene.luminaires.size()) * double(settings.light_rays);
        e.map_sets = map_sets_for(scene, settings);
        e.min_map_bytes = min_mesh_map_bytes(size_t(map_triangles), e.map_sets);
    }
    return e;
}

std::vector<std::string> check_limits(const Scene& scene, const RenderSettings& settings) {
    std::vector<std::string> warnings;
    if (scene.luminaires.size() > size_t(kMaxLuminaires)) {
        throw LimitError("the scene has " + std::to_string(scene.luminaires.size()) +
                         " luminaires; the limit is " + std::to_string(kMaxLuminaires) +
                         " (each costs a light pass and, in the ratio form, two map sets)");
    }
    ResourceEstimate e = estimate_resources(scene, settings);
    double limit = std::max(1.0, settings.memory_limit_mb) * kMiB;
    const Camera& c = scene.camera;
    if (e.image_bytes > limit) {
        throw LimitError("camera.width x camera.height = " + std::to_string(c.width) + " x " +
                         std::to_string(c.height) + " = " +
                         number_text(double(c.width) * double(c.height)) + " pixels need about " +
                         bytes_text(e.image_bytes) + " (" + number_text(kImageBytesPerPixel) +
                         " bytes a pixel), over the memory limit of " + bytes_text(limit) + " (" +
                         kMemoryFlag + "); lower camera.width or camera.height");
    }
    if (e.grid_bytes > limit) {
        throw LimitError("--light-rays " + std::to_string(settings.light_rays) +
                         " (render.light_rays): the light pass's direction grid of " +
                         number_text(double(light_pass_cells(settings.light_rays))) +
                         " cells needs about " + bytes_text(e.grid_bytes) +
                         ", over the memory limit of " + bytes_text(limit) + " (" + kMemoryFlag +
                         "); lower --light-rays");
    }
    // Which meshes, and (before their files are read) where the counts come from.
    std::string meshes =
        e.largest_mesh.empty()
            ? ""
            : " (the largest: " + e.largest_mesh + ", " + number_text(e.largest_mesh_triangles) +
                  " triangles" + (e.counted ? ", counted in the file before reading it" : "") + ")";
    if (e.scene_bytes > limit) {
        throw LimitError("the meshes' " + number_text(e.scene_bytes / kSceneBytesPerTriangle) +
                         " triangles" + meshes + " need about " + bytes_text(e.scene_bytes) +
                         " to trace (" + number_text(kSceneBytesPerTriangle) +
                         " bytes a triangle), over the memory limit of " + bytes_text(limit) +
                         " (" + kMemoryFlag + ")");
    }
    if (e.total_bytes() > limit) {
        throw LimitError("the image (" + bytes_text(e.image_bytes) + "), the light pass's grid (" +
                         bytes_text(e.grid_bytes) + ") and the meshes (" +
                         bytes_text(e.scene_bytes) + ") need about " + bytes_text(e.total_bytes()) +
                         ", over the memory limit of " + bytes_text(limit) + " (" + kMemoryFlag +
                         ")");
    }
    // The cap is on the total: the maps' least (their meshes' charts' tables) must fit beside
    // the rest. Their full size is checked once they are planned (map_budget).
    if (settings.method == Method::TwoPass && e.total_bytes() + e.min_map_bytes > limit) {
        throw LimitError("illumination maps of the diffuse meshes" + meshes + " need at least " +
                         bytes_text(e.min_map_bytes) + "; with the image, the light pass's grid " +
                         "and the meshes (" + bytes_text(e.total_bytes()) + ") that is " +
                         bytes_text(e.total_bytes() + e.min_map_bytes) +
                         ", over the memory limit of " + bytes_text(limit) + " (" + kMemoryFlag +
                         ")");
    }
    double map_cap = std::min(settings.map_memory_mb, 1e9) * kMiB;
    if (settings.method == Method::TwoPass && e.min_map_bytes > map_cap) {
        throw LimitError("illumination maps of the diffuse meshes" + meshes + " need at least " +
                         bytes_text(e.min_map_bytes) + " (" + std::to_string(e.map_sets) +
                         " map set" + (e.map_sets == 1 ? "" : "s") +
                         ", the charts' tables of 8 bytes a triangle alone), over the cap of " +
                         bytes_text(map_cap) +
                         " (--map-memory, render.map_memory_mb); raise it, or use fewer "
                         "triangles");
    }
    if (e.pencils > kLongLightPassPencils) {
        warnings.push_back("the light pass will trace about " + number_text(e.pencils) +
                           " pencils (" + std::to_string(scene.luminaires.size()) +
                           " luminaires x --light-rays " + std::to_string(settings.light_rays) +
                           "); expect it to take long (lower --light-rays, or set --time-limit)");
    }
    return warnings;
}

MapBudget map_budget(const Scene& scene, const RenderSettings& settings) {
    MapBudget b;
    b.map_cap_bytes = std::min(settings.map_memory_mb, 1e9) * kMiB;
    b.total_limit_bytes = std::max(1.0, settings.memory_limit_mb) * kMiB;
    b.other_bytes = estimate_resources(scene, settings).total_bytes();
    return b;
}

}  // namespace penumbra
