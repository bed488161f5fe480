// Limits on what the files at the edge may ask for, checked before the work they would cause.
// docs/scene-format.md ("Limits") is the user's reference; a limit's message names it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace penumbra {

// A scene file is read whole and kept as a tree with positions: about 150 bytes per JSON value,
// so the byte limit and the value limit together bound the parser's memory (to ~0.5 GB).
// Large meshes belong in OBJ or PLY files.
constexpr size_t kMaxSceneFileBytes = size_t(64) << 20;  // 64 MiB
constexpr size_t kMaxJsonValues = size_t(3) << 20;       // 3,145,728 values
// Arrays and objects inside each other; the deepest valid scene needs 4 (an inline mesh's
// triangle index list).
constexpr int kMaxJsonDepth = 64;

// Mesh files are read whole; the mesh they hold takes about 4x the file's size.
constexpr size_t kMaxMeshFileBytes = size_t(1) << 30;  // 1 GiB

// Coordinates, radii and lengths: Embree intersects in single precision, so positions beyond
// 1e6 lose their fractional digits and beyond ~1e18 fail Embree's own ray checks. Every
// coordinate (after a mesh's transform) has |x| <= kMaxCoordinate and every radius or size lies
// in [kMinSize, kMaxCoordinate].
constexpr double kMaxCoordinate = 1e6;
constexpr double kMinSize = 1e-6;
// A luminaire's power per channel, in watts: fixed-point maps hold +-8192 times the brightest
// luminaire's power per texel, and images are float, so any finite power up to this is exact.
constexpr double kMaxPower = 1e12;

// Reads the whole file at `path` into `bytes` if it is a regular file of at most `max_bytes`.
// On failure returns false with `error` saying why ("is 80.0 MiB; the limit is 64 MiB").
bool read_file_limited(const std::string& path, size_t max_bytes, std::string& bytes,
                       std::string& error);

// "12.5 MiB", "3.2 GiB": byte counts in messages.
std::string format_bytes(double bytes);

}  // namespace penumbra
