#include "io/stats_io.h"

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace penumbra {

std::string stats_to_json(const RenderStats& s, double total_seconds, long peak_rss_bytes) {
    nlohmann::ordered_json j;
    j["method"] = s.method;
    j["complete"] = s.complete;
    j["warnings"] = s.warnings;
    j["samples_per_pixel"] = s.samples_per_pixel;
    auto& rays = j["rays"];
    rays["camera"] = s.rays.camera;
    rays["shadow"] = s.rays.shadow;
    rays["bounce"] = s.rays.bounce;
    rays["feeler"] = s.rays.feeler;
    rays["light"] = s.rays.light;
    rays["caustic"] = s.rays.caustic;
    rays["diffuse"] = s.rays.diffuse;
    rays["wall"] = s.rays.wall;
    rays["unoccluded"] = s.rays.unoccluded;
    rays["total"] = s.rays.total();
    auto& phases = j["seconds"];
    for (const auto& [name, sec] : s.phase_seconds) phases[name] = sec;
    phases["total"] = total_seconds;
    for (const auto& [name, v] : s.figures) j["figures"][name] = v;
    if (!s.surfaces.empty()) {
        auto& rows = j["surfaces"];
        rows = nlohmann::ordered_json::array();
        for (const auto& r : s.surfaces)
            rows.push_back({{"name", r.name},
                            {"pixels", r.pixels},
                            {"shadow_rays", r.shadow_rays},
                            {"map_texels", r.map_texels}});
    }
    j["peak_memory_bytes"] = peak_rss_bytes;
    return j.dump(2) + "\n";
}

void write_text_file(const std::string& path, const std::string& text) {
    std::string tmp = path + ".partial";
    {
        std::ofstream f(tmp, std::ios::binary);
        f << text;
        f.flush();
        if (!f) {
            std::error_code ec;
            std::filesystem::remove(tmp, ec);
            throw std::runtime_error("cannot write '" + path + "'");
        }
    }
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) {
        std::filesystem::remove(tmp, ec);
        throw std::runtime_error("cannot write '" + path + "': " + ec.message());
    }
}

}  // namespace penumbra
