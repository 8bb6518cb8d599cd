#include "checksum.h"

#include "bake_error.h"

#include <clearroute/sha256.h>

#include <cstdio>
#include <vector>

namespace clearroute::bake {

std::string sha256File(const std::filesystem::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) throw BakeError(ExitCode::InputMissing, "checksum", path.string(), "cannot be read");
  Sha256 hash;
  std::vector<std::uint8_t> chunk(1 << 20);
  std::size_t n = 0;
  while ((n = std::fread(chunk.data(), 1, chunk.size(), f)) > 0) hash.update(std::span(chunk.data(), n));
  std::fclose(f);
  return hash.hexDigest();
}

std::string sha256Text(std::string_view text) {
  return sha256Hex(text);
}

}  // namespace clearroute::bake
