// Stage "lock_output": one bake at a time per output directory. An exclusive flock on a lock
// file beside the directory (`.NAME.lock` in its parent; beside, because the directory itself is
// replaced when the bake is published, publish_bake.h), held for the whole bake and released by
// the kernel when the process ends, however it ends. A second bake into the same directory fails
// at once instead of interleaving its tiles with the first's (docs/design/bake-output.md).
#pragma once

#include <filesystem>
#include <string_view>

namespace clearroute::bake {

/// The held lock; unlocked when destroyed. Move-only.
class OutputLock {
 public:
  OutputLock() = default;
  explicit OutputLock(int fd) : fd_(fd) {}
  OutputLock(OutputLock&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }
  OutputLock& operator=(OutputLock&&) = delete;
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;
  ~OutputLock();

 private:
  int fd_ = -1;
};

/// The output directory as the bake names, locks and publishes it: absolute, symbolic links
/// resolved, no trailing separator.
std::filesystem::path resolvedOutputDirectory(const std::filesystem::path& outDir);

/// `.NAME` + `suffix` in the parent of `outDir` (a resolved output directory): the lock file,
/// the staging directory and the like, on the output's file system but outside it.
std::filesystem::path besideOutput(const std::filesystem::path& outDir, std::string_view suffix);

/// The lock file of output directory `outDir` (absolute or relative, as given).
std::filesystem::path lockFilePath(const std::filesystem::path& outDir);

/// Creates the parent directories of `outDir` and takes its lock without waiting. Throws
/// BakeError(OutputUnwritable) naming the directory (and the holder's pid) when another bake
/// holds it, or when the parent cannot be created or written.
OutputLock lockOutput(const std::filesystem::path& outDir);

}  // namespace clearroute::bake
