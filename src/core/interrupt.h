// Cooperative stopping. A signal handler (the command line's) or a test asks the passes to stop;
// the pass loops check between units of work (a light-pass row, an eye-pass tile) and finish
// what they hold. The flag is a lock-free atomic, so setting it is async-signal-safe.
#pragma once

#include <chrono>

namespace penumbra {

void request_stop();
bool stop_requested();
void clear_stop();  // for tests, and before a new render in the same process

// A time budget: none (never expires by time) or a point in time. Either way it expires once a
// stop is requested.
class Deadline {
  public:
    Deadline() = default;
    // `seconds` <= 0 means no time budget, and so does one the clock cannot reach: its
    // nanoseconds overflowed from about 9.2e9 s, which made a limit of 1e10 s expire at once.
    static constexpr double kLongestBudget = 1e9;  // about 32 years
    static Deadline after(double seconds) {
        Deadline d;
        if (seconds > 0 && seconds <= kLongestBudget) {
            d.timed_ = true;
            d.at_ = std::chrono::steady_clock::now() +
                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                        std::chrono::duration<double>(seconds));
        }
        return d;
    }
    bool timed() const { return timed_; }
    bool expired() const {
        return stop_requested() || (timed_ && std::chrono::steady_clock::now() >= at_);
    }
    // Seconds left (0 when expired); a large number without a budget.
    double remaining() const {
        if (!timed_) return 1e300;
        double s = std::chrono::duration<double>(at_ - std::chrono::steady_clock::now()).count();
        return s > 0 ? s : 0;
    }

  private:
    bool timed_ = false;
    std::chrono::steady_clock::time_point at_{};
};

}  // namespace penumbra
