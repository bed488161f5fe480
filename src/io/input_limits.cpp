#include "io/input_limits.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace penumbra {

std::string format_bytes(double bytes) {
    const char* units[] = {"bytes", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
    int u = 0;
    while (bytes >= 1024 && u < 6) {
        bytes /= 1024;
        ++u;
    }
    char buffer[48];
    if (u == 0)
        std::snprintf(buffer, sizeof buffer, "%.0f bytes", bytes);
    else
        std::snprintf(buffer, sizeof buffer, "%.1f %s", bytes, units[u]);
    return buffer;
}

bool read_file_limited(const std::string& path, size_t max_bytes, std::string& bytes,
                       std::string& error) {
    std::error_code ec;
    auto status = std::filesystem::status(path, ec);
    if (ec || !std::filesystem::exists(status)) {
        error = "cannot open file (" + std::string(std::strerror(ENOENT)) + ")";
        return false;
    }
    if (!std::filesystem::is_regular_file(status)) {
        error = "not a regular file";
        return false;
    }
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        error = "cannot open file (" + std::string(std::strerror(errno)) + ")";
        return false;
    }
    // Read at most one byte past the limit, so a file that grows while we read stays bounded.
    bytes.clear();
    char buffer[1 << 16];
    while (in) {
        in.read(buffer, sizeof buffer);
        bytes.append(buffer, static_cast<size_t>(in.gcount()));
        if (bytes.size() > max_bytes) {
            auto size = std::filesystem::file_size(path, ec);
            error = "the file is " + format_bytes(ec ? double(bytes.size()) : double(size)) +
                    "; the limit is " + format_bytes(double(max_bytes));
            bytes.clear();
            bytes.shrink_to_fit();
            return false;
        }
    }
    if (in.bad()) {
        error = "read error";
        return false;
    }
    return true;
}

}  // namespace penumbra
