// The statistics JSON written by `penumbra render --stats`.
#pragma once

#include <string>

#include "core/stats.h"

namespace penumbra {

std::string stats_to_json(const RenderStats& stats, double total_seconds, long peak_rss_bytes);
// Writes text to `path` through a temporary file (never a half file).
void write_text_file(const std::string& path, const std::string& text);

}  // namespace penumbra
