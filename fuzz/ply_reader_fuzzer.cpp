// libFuzzer harness: any bytes as a PLY file. A MeshError is the expected answer to bad input.
#include <cstdint>
#include <string>

#include "io/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::string bytes(reinterpret_cast<const char*>(data), size);
    try {
        penumbra::MeshShape mesh = penumbra::parse_ply(bytes, "fuzz.ply");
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
