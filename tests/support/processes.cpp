#include "processes.h"

#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <thread>

extern char** environ;

namespace clearroute::test {
namespace {

using Clock = std::chrono::steady_clock;

// Stops a child: SIGTERM, then SIGKILL after `grace`. Reaps it either way.
void stopChild(pid_t pid, std::chrono::milliseconds grace) {
  if (pid <= 0) return;
  kill(pid, SIGTERM);
  const auto end = Clock::now() + grace;
  while (Clock::now() < end) {
    if (waitpid(pid, nullptr, WNOHANG) == pid) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
}

int connectLoopback(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return -1;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

// GET /_stats over a plain socket (no dependency on the client under test).
nlohmann::json fetchStats(int port) {
  const int fd = connectLoopback(port);
  if (fd < 0) return nullptr;
  timeval timeout{5, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  const std::string request = "GET /_stats HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n";
  if (write(fd, request.data(), request.size()) != static_cast<ssize_t>(request.size())) {
    close(fd);
    return nullptr;
  }
  std::string answer;
  char buffer[4096];
  ssize_t n = 0;
  while ((n = read(fd, buffer, sizeof buffer)) > 0) answer.append(buffer, static_cast<std::size_t>(n));
  close(fd);
  const auto body = answer.find("\r\n\r\n");
  if (body == std::string::npos) return nullptr;
  return nlohmann::json::parse(answer.substr(body + 4), nullptr, false);
}

int statOf(int port, const std::string& path, const char* field) {
  const nlohmann::json stats = fetchStats(port);
  if (!stats.is_object()) return -1;
  if (!stats.contains(path)) return 0;
  return stats[path].value(field, 0);
}

}  // namespace

int freeLoopbackPort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  close(fd);
  return ntohs(addr.sin_port);
}

FaultHttpServer::FaultHttpServer(std::filesystem::path root, int port, double lifetimeS)
    : root_(std::move(root)), lifetimeS_(lifetimeS), port_(port > 0 ? port : freeLoopbackPort()) {
  start();
}

FaultHttpServer::~FaultHttpServer() {
  stop();
}

void FaultHttpServer::start() {
  if (pid_ > 0) return;
  std::vector<std::string> args = {"python3",      CLEARROUTE_TEST_SUPPORT_DIR "/fault_http_server.py",
                                   "--root",       root_.string(),
                                   "--port",       std::to_string(port_),
                                   "--lifetime",   std::to_string(lifetimeS_),
                                   "--parent-pid", std::to_string(getpid())};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  if (posix_spawnp(&pid_, "python3", &actions, nullptr, argv.data(), environ) != 0) pid_ = -1;
  posix_spawn_file_actions_destroy(&actions);
}

void FaultHttpServer::stop() {
  stopChild(pid_, std::chrono::seconds(5));
  pid_ = -1;
}

bool FaultHttpServer::waitUntilUp(std::chrono::milliseconds timeout) const {
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    const int fd = connectLoopback(port_);
    if (fd >= 0) {
      close(fd);
      return true;
    }
    if (pid_ <= 0 || waitpid(pid_, nullptr, WNOHANG) == pid_) return false;  // exited: port taken?
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

int FaultHttpServer::requests(const std::string& path) const {
  return statOf(port_, path, "requests");
}
int FaultHttpServer::rangeRequests(const std::string& path) const {
  return statOf(port_, path, "ranges");
}

ProcessResult runProcess(const std::vector<std::string>& args, std::chrono::seconds timeout) {
  ProcessResult result;
  char outPath[] = "/tmp/clearroute-process-XXXXXX";
  const int outFd = mkstemp(outPath);
  if (outFd < 0) return result;
  std::vector<std::string> copy = args;
  std::vector<char*> argv;
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, outFd, 1);
  posix_spawn_file_actions_adddup2(&actions, outFd, 2);
  pid_t pid = -1;
  if (posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&actions);
  close(outFd);
  if (pid > 0) {
    int status = 0;
    const auto end = Clock::now() + timeout;
    bool done = false;
    while (Clock::now() < end) {
      if (waitpid(pid, &status, WNOHANG) == pid) {
        done = true;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (!done) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
    }
    result.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  std::ifstream in(outPath, std::ios::binary);
  result.output.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  std::remove(outPath);
  return result;
}

}  // namespace clearroute::test
