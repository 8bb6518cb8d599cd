// SHA-256 of files and strings (the runtime's sha256.h), for the tileset's input checksums and the bake id.
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>

namespace clearroute::bake {

/// Lower-case hex SHA-256 of a file, read in chunks. Throws BakeError(InputMissing).
std::string sha256File(const std::filesystem::path& path);

/// Lower-case hex SHA-256 of a byte stream: `read` fills up to `capacity` bytes of `buffer` and
/// returns how many it filled, 0 at the end.
std::string sha256Stream(const std::function<std::size_t(unsigned char* buffer, std::size_t capacity)>& read);

/// Lower-case hex SHA-256 of a string.
std::string sha256Text(std::string_view text);

}  // namespace clearroute::bake
