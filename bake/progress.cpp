#include "progress.h"

#include <cstdio>
#include <unistd.h>

namespace clearroute::bake {

Progress::Progress(int total, bool allowBar, bool silent)
    : total_(total), bar_(!silent && allowBar && isatty(STDERR_FILENO) != 0), silent_(silent),
      start_(std::chrono::steady_clock::now()) {}

void Progress::tick(const std::string& what) {
  std::lock_guard lock(mutex_);
  ++done_;
  if (silent_) return;
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (bar_) {
    constexpr int kWidth = 40;
    const int filled = total_ > 0 ? done_ * kWidth / total_ : kWidth;
    std::fprintf(stderr, "\r[%.*s%*s] %d/%d tiles %.1f s", filled, "########################################",
                 kWidth - filled, "", done_, total_, seconds);
    std::fflush(stderr);
    return;
  }
  // Plain lines: about every 10 % (and the last), so large bakes do not flood the log.
  const int decile = total_ > 0 ? done_ * 10 / total_ : 10;
  if (decile != lastLogged_ || done_ == total_) {
    lastLogged_ = decile;
    std::fprintf(stderr, "clearroute-bake: %d/%d tiles (%s) %.1f s\n", done_, total_, what.c_str(), seconds);
  }
}

void Progress::finish() {
  std::lock_guard lock(mutex_);
  if (bar_) std::fprintf(stderr, "\n");
}

}  // namespace clearroute::bake
