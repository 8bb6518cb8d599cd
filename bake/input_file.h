// Inputs as the bake opens them (DEMs, road files): a path on disk or a GDAL virtual file system
// path (/vsigzip/, /vsizip/, /vsitar/, /vsicurl/, /vsis3/, /vsimem/, ...: GDAL's own conventions,
// https://gdal.org/user/virtual_file_systems.html). Anything else that is not a regular file (a
// FIFO, a device, a socket) is refused before it is opened: opening a FIFO blocks until a writer
// comes, and a device never ends.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace clearroute::bake {

/// What an input path names.
enum class InputKind {
  Missing,      ///< nothing there (or GDAL cannot stat the /vsi path)
  RegularFile,  ///< a regular file (symbolic links followed)
  Directory,
  Special,      ///< a FIFO, a device or a socket
  GdalVirtual,  ///< a /vsi path GDAL can stat (not a directory)
};

/// Whether the path starts with "/vsi", GDAL's prefix for its virtual file systems. Pure.
bool isGdalVirtualPath(const std::filesystem::path& path);

/// Classifies `path` without opening it (a /vsicurl/ path costs one HTTP request). Thread-safe.
InputKind inputKind(const std::filesystem::path& path);

/// An input's identity for the bake id: its size and SHA-256, read through GDAL's virtual file
/// system (for /vsigzip/ the decompressed bytes, for /vsizip/ the member; for a plain file, the
/// file). Throws BakeError(InputMissing, stage "checksum") when it cannot be read.
struct InputDigest {
  std::uint64_t bytes = 0;
  std::string sha256;
};
InputDigest digestInput(const std::filesystem::path& path);

}  // namespace clearroute::bake
