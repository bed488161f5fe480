// Triangle-mesh files: Wavefront OBJ (v and f statements; texture, normal, grouping and
// material statements are skipped) and PLY (ascii, binary_little_endian and binary_big_endian),
// both our own strict readers. Both return the file's own coordinates; the
// scene parser applies the scene's transform and decides what to do with degenerate triangles.
#pragma once

#include <stdexcept>
#include <string>

#include "scene/scene.h"

namespace penumbra {

// A mesh file that cannot be opened or is malformed. The message starts with the file name and,
// for text formats where it is known, the line: "bunny.ply:14: expected 3 more values".
class MeshError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

// Polygons are fan-triangulated; every index is checked against the vertex count. `source` of
// the result is `path` as given.
MeshShape load_obj(const std::string& path);
MeshShape load_ply(const std::string& path);

// `name` is used in messages only. `bytes` is the whole file.
MeshShape parse_ply(const std::string& bytes, const std::string& name);
MeshShape parse_obj(const std::string& bytes, const std::string& name);

// Chooses the reader by the file extension (.obj or .ply, any case).
MeshShape load_mesh(const std::string& path);

}  // namespace penumbra
