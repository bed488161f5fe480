// Image files: linear OpenEXR (float RGB) and tone-mapped sRGB PNG. Every writer writes to a
// temporary file beside the target and renames it into place, so a failed or interrupted
// write never leaves a half file under the requested name.
#pragma once

#include <stdexcept>
#include <string>

#include "core/image.h"

namespace penumbra {

struct ImageIoError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

void write_exr(const std::string& path, const Image& image);
Image read_exr(const std::string& path);

// Scales by 2^exposure, clamps to [0, 1] and encodes with the sRGB transfer curve.
// With `linear_is_display` the values are already display colours (false-colour images):
// they are clamped and written without the transfer curve.
void write_png(const std::string& path, const Image& image, double exposure = 0,
               bool linear_is_display = false);

}  // namespace penumbra
