// Triangle-mesh files: Wavefront OBJ (v and f statements; texture, normal, grouping and
// material statements are skipped) and PLY (ascii, binary_little_endian and binary_big_endian),
// both our own strict readers. Both return the file's own coordinates; the
// scene parser applies the scene's transform and decides what to do with degenerate triangles.
#pragma once

#include <cstdint>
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

// What a mesh file holds, counted before it is read so that the limits can refuse it first:
// a PLY file's header (its face count, a lower bound on the triangles, checked against the
// bytes that follow as the reader checks it), or a scan of an OBJ file's v and f lines that
// keeps nothing (triangles as each face's fan, before degenerate ones are dropped). A PLY file
// costs its header; an OBJ file one pass at the speed of reading it.
struct MeshFileCounts {
    uint64_t vertices = 0;
    uint64_t triangles = 0;
};
MeshFileCounts count_mesh_file(const std::string& path);
// The same for a whole file in memory. When the reader accepts the bytes, count_obj gives its
// vertex and triangle counts exactly, count_ply its vertex count and at most its triangle
// count; count_ply throws only on what the reader refuses too (the fuzz harnesses check both).
MeshFileCounts count_obj(const std::string& bytes);
MeshFileCounts count_ply(const std::string& bytes, const std::string& name);

}  // namespace penumbra
