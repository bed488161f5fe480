#include "io/image_io.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <png.h>

#include <cstdio>
#include <filesystem>
#include <vector>

namespace penumbra {

namespace {

std::string temporary_beside(const std::string& path) { return path + ".partial"; }

void commit(const std::string& tmp, const std::string& path) {
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) {
        std::filesystem::remove(tmp, ec);
        throw ImageIoError("cannot write '" + path + "': " + ec.message());
    }
}

double srgb_encode(double v) {
    v = std::clamp(v, 0.0, 1.0);
    return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055;
}

}  // namespace

void write_exr(const std::string& path, const Image& image) {
    const int w = image.width, h = image.height;
    std::vector<float> channel[3];
    for (auto& c : channel) c.resize(size_t(w) * size_t(h));
    for (size_t i = 0; i < image.pixels.size(); ++i)
        for (int c = 0; c < 3; ++c) channel[c][i] = float(image.pixels[i][c]);
    std::string tmp = temporary_beside(path);
    try {
        Imf::Header header(w, h);
        const char* names[] = {"R", "G", "B"};
        for (const char* n : names) header.channels().insert(n, Imf::Channel(Imf::FLOAT));
        Imf::OutputFile file(tmp.c_str(), header);
        Imf::FrameBuffer fb;
        for (int c = 0; c < 3; ++c)
            fb.insert(names[c], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(channel[c].data()),
                                           sizeof(float), sizeof(float) * size_t(w)));
        file.setFrameBuffer(fb);
        file.writePixels(h);
    } catch (const std::exception& e) {
        std::error_code ec;
        std::filesystem::remove(tmp, ec);
        throw ImageIoError("cannot write '" + path + "': " + e.what());
    }
    commit(tmp, path);
}

Image read_exr(const std::string& path) {
    try {
        Imf::InputFile file(path.c_str());
        Imath::Box2i dw = file.header().dataWindow();
        int w = dw.max.x - dw.min.x + 1, h = dw.max.y - dw.min.y + 1;
        std::vector<float> channel[3];
        Imf::FrameBuffer fb;
        const char* names[] = {"R", "G", "B"};
        bool luminance_only =
            !file.header().channels().findChannel("R") && file.header().channels().findChannel("Y");
        for (int c = 0; c < 3; ++c) {
            channel[c].resize(size_t(w) * size_t(h));
            char* base = reinterpret_cast<char*>(channel[c].data()) -
                         (ptrdiff_t(dw.min.x) + ptrdiff_t(dw.min.y) * w) * ptrdiff_t(sizeof(float));
            fb.insert(
                luminance_only ? "Y" : names[c],
                Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * size_t(w), 1, 1, 0.0));
            if (luminance_only) break;
        }
        file.setFrameBuffer(fb);
        file.readPixels(dw.min.y, dw.max.y);
        Image img(w, h);
        for (size_t i = 0; i < img.pixels.size(); ++i)
            for (int c = 0; c < 3; ++c) img.pixels[i][c] = channel[luminance_only ? 0 : c][i];
        return img;
    } catch (const std::exception& e) {
        throw ImageIoError("cannot read '" + path + "': " + e.what());
    }
}

void write_png(const std::string& path, const Image& image, double exposure,
               bool linear_is_display) {
    std::vector<unsigned char> bytes(image.pixels.size() * 3);
    double scale = std::pow(2.0, exposure);
    for (size_t i = 0; i < image.pixels.size(); ++i)
        for (int c = 0; c < 3; ++c) {
            double v = image.pixels[i][c] * scale;
            double e = linear_is_display ? std::clamp(v, 0.0, 1.0) : srgb_encode(v);
            bytes[3 * i + size_t(c)] = static_cast<unsigned char>(std::lround(e * 255));
        }
    png_image png{};
    png.version = PNG_IMAGE_VERSION;
    png.width = png_uint_32(image.width);
    png.height = png_uint_32(image.height);
    png.format = PNG_FORMAT_RGB;
    std::string tmp = temporary_beside(path);
    if (!png_image_write_to_file(&png, tmp.c_str(), 0, bytes.data(), 0, nullptr)) {
        std::string why = png.message;
        png_image_free(&png);
        std::error_code ec;
        std::filesystem::remove(tmp, ec);
        throw ImageIoError("cannot write '" + path + "': " + why);
    }
    png_image_free(&png);
    commit(tmp, path);
}

}  // namespace penumbra
