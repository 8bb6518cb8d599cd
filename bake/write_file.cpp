#include "write_file.h"

#include "bake_error.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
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

void writeFileAtomically(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) {
  std::filesystem::path temp = path;
  temp += kTempSuffix;
  std::FILE* f = std::fopen(temp.c_str(), "wb");
  if (f == nullptr) fail(path, std::string("cannot create: ") + std::strerror(errno));
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const int savedErrno = errno;
  if (std::fclose(f) != 0 || !written) {
    std::remove(temp.c_str());
    fail(path, std::string("cannot write: ") + std::strerror(written ? errno : savedErrno));
  }
  std::error_code ec;
  std::filesystem::rename(temp, path, ec);
  if (ec) {
    std::remove(temp.c_str());
    fail(path, "cannot rename into place: " + ec.message());
  }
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
