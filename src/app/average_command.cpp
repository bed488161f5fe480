#include "app/average_command.h"

#include <filesystem>
#include <stdexcept>

#include "io/image_io.h"

namespace penumbra {

AverageCommand::AverageCommand(CLI::App& app) {
    cmd_ = app.add_subcommand("average", "Average EXR images of one size, equally weighted");
    cmd_->add_option("images", inputs_, "Images to average (EXR)")
        ->required()
        ->check(CLI::ExistingFile);
    cmd_->add_option("-o,--output", out_, "The mean (linear OpenEXR)")->required();
    cmd_->add_option("--png", png_, "Also write a tone-mapped sRGB PNG");
    cmd_->add_option("--exposure", exposure_, "PNG exposure in stops");
}

int AverageCommand::run() const {
    if (std::filesystem::path(out_).extension() != ".exr")
        throw std::runtime_error("-o '" + out_ + "': the output must be an .exr file");
    Image sum;
    for (const std::string& path : inputs_) {
        Image im = read_exr(path);
        if (sum.pixels.empty()) {
            sum = Image(im.width, im.height);
        } else if (im.width != sum.width || im.height != sum.height) {
            throw std::runtime_error("'" + path + "' is " + std::to_string(im.width) + "x" +
                                     std::to_string(im.height) + ", the first image " +
                                     std::to_string(sum.width) + "x" + std::to_string(sum.height));
        }
        for (size_t i = 0; i < sum.pixels.size(); ++i) sum.pixels[i] += im.pixels[i];
    }
    double w = 1.0 / double(inputs_.size());
    for (Vec3& p : sum.pixels) p = p * w;
    write_exr(out_, sum);
    if (!png_.empty()) write_png(png_, sum, exposure_);
    return 0;
}

}  // namespace penumbra
