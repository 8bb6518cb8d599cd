// Progress reporting on stderr: a redrawn bar on a terminal, plain log lines otherwise (CI logs).
#pragma once

#include <chrono>
#include <mutex>
#include <string>

namespace clearroute::bake {

/// Thread-safe: workers call tick() concurrently.
class Progress {
 public:
  Progress(int total, bool allowBar);
  void tick(const std::string& what);
  void finish();

 private:
  std::mutex mutex_;
  int total_;
  int done_ = 0;
  bool bar_;
  int lastLogged_ = -1;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace clearroute::bake
