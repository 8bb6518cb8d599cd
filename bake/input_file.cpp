#include "input_file.h"

#include "bake_error.h"
#include "checksum.h"

#include <cpl_vsi.h>

#include <system_error>

namespace clearroute::bake {

bool isGdalVirtualPath(const std::filesystem::path& path) {
  return path.string().rfind("/vsi", 0) == 0;
}

InputKind inputKind(const std::filesystem::path& path) {
  if (isGdalVirtualPath(path)) {
    VSIStatBufL st{};
    if (VSIStatExL(path.c_str(), &st, VSI_STAT_EXISTS_FLAG | VSI_STAT_NATURE_FLAG) != 0) return InputKind::Missing;
    return VSI_ISDIR(st.st_mode) ? InputKind::Directory : InputKind::GdalVirtual;
  }
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) return InputKind::Missing;
  if (std::filesystem::is_directory(status)) return InputKind::Directory;
  if (std::filesystem::is_regular_file(status)) return InputKind::RegularFile;
  return InputKind::Special;
}

InputDigest digestInput(const std::filesystem::path& path) {
  VSILFILE* f = VSIFOpenL(path.c_str(), "rb");
  if (f == nullptr) throw BakeError(ExitCode::InputMissing, "checksum", path.string(), "cannot be read");
  InputDigest d;
  d.sha256 = sha256Stream([&](unsigned char* buffer, std::size_t capacity) {
    const std::size_t n = VSIFReadL(buffer, 1, capacity, f);
    d.bytes += n;
    return n;
  });
  VSIFCloseL(f);
  return d;
}

}  // namespace clearroute::bake
