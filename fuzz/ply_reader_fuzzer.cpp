// libFuzzer harness: any bytes as a PLY file. A MeshError is the expected answer to bad input.
// The header count (count_ply) runs on the same bytes and must agree with the reader.
#include <cstdint>
#include <optional>
#include <string>

#include "io/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::string bytes(reinterpret_cast<const char*>(data), size);
    // The count the limits use before a file is read refuses only what the reader refuses, and
    // when both accept the file it has the reader's vertices and at most its triangles.
    std::optional<penumbra::MeshFileCounts> counts;
    try {
        counts = penumbra::count_ply(bytes, "fuzz.ply");
    } catch (const penumbra::MeshError&) {
    }
    try {
        penumbra::MeshShape mesh = penumbra::parse_ply(bytes, "fuzz.ply");
        if (!counts || counts->vertices != mesh.vertices.size() ||
            counts->triangles > mesh.triangles.size())
            __builtin_trap();
        // What the reader returns must be usable as it stands: indices in range, finite.
        for (const auto& t : mesh.triangles)
            for (int i : t)
                if (i < 0 || static_cast<size_t>(i) >= mesh.vertices.size()) __builtin_trap();
        for (const auto& v : mesh.vertices)
            if (!penumbra::is_finite(v)) __builtin_trap();
    } catch (const penumbra::MeshError&) {
    }
    return 0;
}
