// `penumbra average A.exr B.exr ... -o MEAN.exr`: the per-pixel mean of equally weighted EXR
// images, e.g. the two independent halves of a converged reference (bench/references.sh).
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace penumbra {

class AverageCommand {
  public:
    // Registers the subcommand on `app`.
    explicit AverageCommand(CLI::App& app);
    bool parsed() const { return cmd_->parsed(); }
    // Reads the inputs, writes the mean; throws on unreadable or mismatched images.
    int run() const;

  private:
    CLI::App* cmd_;
    std::vector<std::string> inputs_;
    std::string out_, png_;
    double exposure_ = 0;
};

}  // namespace penumbra
