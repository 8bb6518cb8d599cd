#include "lock_output.h"

#include "bake_error.h"
#include "write_file.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

namespace clearroute::bake {
namespace {

constexpr const char* kStage = "lock_output";

}  // namespace

OutputLock::~OutputLock() {
  if (fd_ >= 0) ::close(fd_);  // closing the last descriptor releases the flock
}

std::filesystem::path resolvedOutputDirectory(const std::filesystem::path& outDir) {
  std::error_code ec;
  std::filesystem::path dir = std::filesystem::weakly_canonical(std::filesystem::absolute(outDir, ec), ec);
  if (ec) dir = std::filesystem::absolute(outDir, ec).lexically_normal();  // a component cannot be read
  if (dir.filename().empty()) dir = dir.parent_path();                     // "out/" -> "out"
  return dir;
}

std::filesystem::path besideOutput(const std::filesystem::path& outDir, std::string_view suffix) {
  std::string name = ".";
  name += outDir.filename().string();
  name += suffix;
  return outDir.parent_path() / name;
}

std::filesystem::path lockFilePath(const std::filesystem::path& outDir) {
  return besideOutput(resolvedOutputDirectory(outDir), ".lock");
}

OutputLock lockOutput(const std::filesystem::path& outDir) {
  const std::filesystem::path dir = resolvedOutputDirectory(outDir);
  ensureWritableDirectory(dir.parent_path());
  const std::filesystem::path lockFile = lockFilePath(outDir);
  const int fd = ::open(lockFile.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0)
    throw BakeError(ExitCode::OutputUnwritable, kStage, lockFile.string(),
                    std::string("cannot create the output directory's lock file: ") + std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    char holder[32] = {};
    const ssize_t n = ::pread(fd, holder, sizeof holder - 1, 0);
    ::close(fd);
    std::string pid = n > 0 ? std::string(holder, static_cast<std::size_t>(n)) : std::string();
    while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
    if (error == EWOULDBLOCK)
      throw BakeError(ExitCode::OutputUnwritable, kStage, outDir.string(),
                      "another clearroute-bake" + (pid.empty() ? std::string() : " (pid " + pid + ")") +
                          " is writing this output directory; wait for it to finish or give another --out");
    throw BakeError(ExitCode::OutputUnwritable, kStage, lockFile.string(),
                    std::string("cannot lock the output directory: ") + std::strerror(error));
  }
  // The holder's pid, for the message of a bake that finds the lock taken.
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    const int error = errno;
    ::close(fd);
    throw BakeError(ExitCode::OutputUnwritable, kStage, lockFile.string(),
                    std::string("cannot write the output directory's lock file: ") + std::strerror(error));
  }
  return OutputLock(fd);
}

}  // namespace clearroute::bake
