#include "app/progress_bar.h"

#include <unistd.h>

#include <cstdio>

namespace penumbra {

ProgressBar::ProgressBar(bool enabled)
    : enabled_(enabled && isatty(STDERR_FILENO)), start_(std::chrono::steady_clock::now()) {}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::update(const char* phase, double fraction) {
    if (!enabled_) return;
    int permille = int(fraction * 1000);
    if (phase_ != phase) {
        if (drawn_) std::fputc('\n', stderr);
        phase_ = phase;
        start_ = std::chrono::steady_clock::now();
        last_permille_ = -1;
    }
    if (permille == last_permille_) return;
    last_permille_ = permille;
    double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    constexpr int kWidth = 40;
    int filled = int(fraction * kWidth);
    char bar[kWidth + 1];
    for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '#' : '.';
    bar[kWidth] = 0;
    double eta = fraction > 0 ? elapsed * (1 - fraction) / fraction : 0;
    std::fprintf(stderr, "\r%-14s [%s] %5.1f%%  %6.1fs  eta %6.1fs", phase, bar, 100 * fraction,
                 elapsed, eta);
    std::fflush(stderr);
    drawn_ = true;
}

void ProgressBar::finish() {
    if (drawn_) std::fputc('\n', stderr);
    drawn_ = false;
}

}  // namespace penumbra
