// libFuzzer harness: any bytes as a scene file. A SceneError is the expected answer to bad
// input; any other exception, a crash, a sanitizer report, a hang or unbounded memory is a bug.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "io/scene_parser.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::string text(reinterpret_cast<const char*>(data), size);
    try {
        // Mesh files resolve against a folder that does not exist, so only inline meshes load.
        penumbra::parse_scene_string(text, "no-such-folder/fuzz.json");
    } catch (const penumbra::SceneError&) {
    }
    return 0;
}
