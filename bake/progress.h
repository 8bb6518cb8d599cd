// Progress reporting on stderr: a redrawn bar on a terminal, plain log lines otherwise (CI logs),
// or nothing at all (--quiet).
#pragma once

#include <chrono>
#include <mutex>
#include <string>

namespace clearroute::bake {

/// Thread-safe: workers call tick() concurrently.
class Progress {
 public:
  /// allowBar: a bar when stderr is a terminal; silent: no output at all.
  Progress(int total, bool allowBar, bool silent = false);
  void tick(const std::string& what);
  void finish();

 private:
  std::mutex mutex_;
  int total_;
  int done_ = 0;
  bool bar_;
  bool silent_;
  int lastLogged_ = -1;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace clearroute::bake
