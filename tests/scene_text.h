// Scene files as text for the tests that go through the parser or the command line: a floor
// under one luminaire, with room for more shapes.
#pragma once

#include <string>

namespace penumbra::testing {

// `shapes`: JSON objects to add after the floor ("" for none).
inline std::string scene_text(const std::string& shapes,
                              const std::string& luminaire_center = "[0, 3, 0]", int width = 16,
                              int height = 12) {
    return R"({
  "camera": {"position": [0, 2.4, 5.2], "look_at": [0, 0.45, -0.3], "up": [0, 1, 0], "fov": 42,
             "width": )" +
           std::to_string(width) + R"(, "height": )" + std::to_string(height) + R"(},
  "materials": [{"name": "white", "type": "diffuse", "reflectance": [0.75, 0.75, 0.72]}],
  "luminaires": [{"type": "sphere", "center": )" +
           luminaire_center + R"(, "radius": 0.2, "power": [500, 480, 440]}],
  "shapes": [
    {"name": "floor", "type": "quad", "material": "white",
     "corners": [[-4, 0, -3], [-4, 0, 3], [4, 0, 3], [4, 0, -3]]})" +
           (shapes.empty() ? "" : ",\n    " + shapes) + R"(
  ]
})";
}

}  // namespace penumbra::testing
