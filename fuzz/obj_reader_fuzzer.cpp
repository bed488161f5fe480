// libFuzzer harness: any bytes as an OBJ file. A MeshError is the expected answer to bad input.
// The counting scan (count_obj) runs on the same bytes and must agree with the reader.
#include <cstdint>
#include <string>

#include "io/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::string bytes(reinterpret_cast<const char*>(data), size);
    // The count the limits use before a file is read never throws, and is exact when the
    // reader accepts the file.
    penumbra::MeshFileCounts counts = penumbra::count_obj(bytes);
    try {
        penumbra::MeshShape mesh = penumbra::parse_obj(bytes, "fuzz.obj");
        if (counts.vertices != mesh.vertices.size() || counts.triangles != mesh.triangles.size())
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
