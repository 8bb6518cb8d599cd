#include "checksum.h"

#include "bake_error.h"

#include <clearroute/sha256.h>

#include <cstdio>
#include <vector>

namespace clearroute::bake {

std::string sha256Stream(const std::function<std::size_t(unsigned char* buffer, std::size_t capacity)>& read) {
  Sha256 hash;
  std::vector<unsigned char> chunk(1 << 20);
  std::size_t n = 0;
  while ((n = read(chunk.data(), chunk.size())) > 0) hash.update(std::span<const std::uint8_t>(chunk.data(), n));
  return hash.hexDigest();
}

std::string sha256File(const std::filesystem::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) throw BakeError(ExitCode::InputMissing, "checksum", path.string(), "cannot be read");
  const std::string result =
      sha256Stream([f](unsigned char* buffer, std::size_t capacity) { return std::fread(buffer, 1, capacity, f); });
  std::fclose(f);
  return result;
}

std::string sha256Text(std::string_view text) {
  return sha256Hex(text);
}

}  // namespace clearroute::bake
