// The scene file: JSON in, a validated penumbra::Scene out. docs/scene-format.md is the user's
// reference for every key. All bad input stops here with a message of the form
//   FILE:LINE:COL: error: KEYPATH: what was expected, what was found
// e.g. "room.json:12:23: error: shapes[3].radius: expected a positive number, found -1".
#pragma once

#include <functional>
#include <stdexcept>
#include <string>

#include "scene/scene.h"

namespace penumbra {

class SceneError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

// Called when the whole scene has been read and checked except for the contents of its mesh
// files: those meshes have no vertices yet, only what count_mesh_file counted in them
// (MeshShape::counted_triangles). It may throw to refuse the scene before any mesh file is
// read (the command line checks the limits there).
using BeforeMeshFiles = std::function<void(const Scene&)>;

// Reads and validates the scene at `path`; mesh files are resolved relative to its folder.
Scene load_scene(const std::string& path, const BeforeMeshFiles& before_mesh_files = {});

// As load_scene, for text already in memory. `virtual_path` names the file in messages and its
// folder is the base for relative mesh paths.
Scene parse_scene_string(const std::string& text, const std::string& virtual_path,
                         const BeforeMeshFiles& before_mesh_files = {});

}  // namespace penumbra
