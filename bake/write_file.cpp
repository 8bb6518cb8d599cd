#include "write_file.h"

#include "bake_error.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <system_error>

namespace clearroute::bake {
namespace {

constexpr const char* kStage = "write";

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& what) {
  throw BakeError(ExitCode::OutputUnwritable, kStage, path.string(), what);
}

}  // namespace

std::vector<std::uint8_t> readFileBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::filesystem::path temporaryPath(const std::filesystem::path& path) {
  static std::atomic<std::uint64_t> counter{0};
  std::string suffix = ".";  // built by appends: GCC 12 warns (-Wrestrict, falsely) on "." + string
  suffix += std::to_string(::getpid());
  suffix += "-";
  suffix += std::to_string(counter.fetch_add(1));
  suffix += kTempSuffix;
  std::filesystem::path temp = path;
  temp += suffix;
  return temp;
}

void writeFileAtomically(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) {
  const std::filesystem::path temp = temporaryPath(path);
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) fail(path, std::string("cannot create: ") + std::strerror(errno));
  std::size_t done = 0;
  int error = 0;
  while (done < bytes.size() && error == 0) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno != EINTR) error = errno;
    if (n > 0) done += static_cast<std::size_t>(n);
  }
  if (error == 0 && ::fsync(fd) != 0) error = errno;
  if (::close(fd) != 0 && error == 0) error = errno;
  if (error != 0) {
    ::unlink(temp.c_str());
    fail(path, std::string("cannot write: ") + std::strerror(error));
  }
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    error = errno;
    ::unlink(temp.c_str());
    fail(path, std::string("cannot rename into place: ") + std::strerror(error));
  }
}

void syncDirectory(const std::filesystem::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) fail(dir, std::string("cannot open directory to sync it: ") + std::strerror(errno));
  const int result = ::fsync(fd);
  const int error = errno;
  ::close(fd);
  if (result != 0) fail(dir, std::string("cannot sync directory: ") + std::strerror(error));
}

void writeFileAtomically(const std::filesystem::path& path, std::string_view text) {
  writeFileAtomically(path, std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

void ensureWritableDirectory(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) fail(dir, "cannot create output directory" + (ec ? ": " + ec.message() : std::string()));
  const std::filesystem::path probe = dir / (".clearroute-write-probe" + std::string(kTempSuffix));
  std::FILE* f = std::fopen(probe.c_str(), "wb");
  if (f == nullptr) fail(dir, std::string("output directory is not writable: ") + std::strerror(errno));
  std::fclose(f);
  std::remove(probe.c_str());
}

void removeTemporaryFiles(const std::filesystem::path& dir) {
  std::error_code ec;
  for (auto it = std::filesystem::recursive_directory_iterator(dir, ec); !ec && it != std::filesystem::recursive_directory_iterator();
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (it->is_regular_file() && name.size() > kTempSuffix.size() && name.ends_with(kTempSuffix))
      std::filesystem::remove(it->path(), ec);
  }
}

}  // namespace clearroute::bake
