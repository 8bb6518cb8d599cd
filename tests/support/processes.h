// Processes a test starts itself: the fault-injecting HTTP server on loopback
// (fault_http_server.py) and command-line tools. Everything started is stopped, bounded in time.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

namespace clearroute::test {

/// A TCP port on 127.0.0.1 that was free a moment ago.
int freeLoopbackPort();

/// fault_http_server.py serving `root` on 127.0.0.1 (see that file for the fault paths). Started
/// by the constructor; stopped (SIGTERM, after 5 s SIGKILL) by stop() or the destructor. The
/// server also exits by itself after `lifetimeS` or when this process is gone.
class FaultHttpServer {
 public:
  explicit FaultHttpServer(std::filesystem::path root, int port = 0, double lifetimeS = 120);
  ~FaultHttpServer();
  FaultHttpServer(const FaultHttpServer&) = delete;
  FaultHttpServer& operator=(const FaultHttpServer&) = delete;

  /// Polls until the port accepts connections (at most `timeout`); false if the process exited.
  [[nodiscard]] bool waitUntilUp(std::chrono::milliseconds timeout = std::chrono::seconds(15)) const;
  [[nodiscard]] std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  [[nodiscard]] int port() const { return port_; }
  /// Kills the server now (a server that dies); start() brings it back on the same port.
  void stop();
  void start();
  /// Requests the server has seen for `path` (as requested, e.g. "/status-404/tiles/0_0.glb"),
  /// and how many of them had a Range header. -1 when the server does not answer.
  [[nodiscard]] int requests(const std::string& path) const;
  [[nodiscard]] int rangeRequests(const std::string& path) const;

 private:
  std::filesystem::path root_;
  double lifetimeS_;
  int port_;
  pid_t pid_ = -1;
};

/// Runs `args` (args[0] found on PATH or given as a path) with stdout and stderr captured, waits
/// at most `timeout` (then SIGKILL). Returns the exit status (128 + signal when killed by one).
struct ProcessResult {
  int exitCode = -1;
  std::string output;  ///< stdout and stderr together
};
ProcessResult runProcess(const std::vector<std::string>& args,
                         std::chrono::seconds timeout = std::chrono::seconds(120));

}  // namespace clearroute::test
