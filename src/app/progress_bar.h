// A progress bar on stderr, drawn only when stderr is a terminal and the user did not ask
// for quiet.
#pragma once

#include <chrono>
#include <string>

namespace penumbra {

class ProgressBar {
  public:
    explicit ProgressBar(bool enabled);
    ~ProgressBar();
    void update(const char* phase, double fraction);
    void finish();

  private:
    bool enabled_;
    bool drawn_ = false;
    std::string phase_;
    int last_permille_ = -1;
    std::chrono::steady_clock::time_point start_;
};

}  // namespace penumbra
