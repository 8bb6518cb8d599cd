// GLB 2.0 container (glTF 2.0 specification, section 4.4 "Binary glTF Layout").
#include <clearroute/glb.h>

#include <cstring>

namespace clearroute {
namespace {

constexpr std::uint32_t kMagic = 0x46546C67;      // "glTF"
constexpr std::uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
constexpr std::uint32_t kChunkBin = 0x004E4942;   // "BIN\0"

std::uint32_t readU32(std::span<const std::uint8_t> b, std::size_t at) {
  std::uint32_t v = 0;
  std::memcpy(&v, b.data() + at, 4);  // GLB is little-endian, like every target we build for
  return v;
}

void appendU32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  const std::size_t at = out.size();
  out.resize(at + 4);
  std::memcpy(out.data() + at, &v, 4);  // little-endian, as GLB
}

std::size_t padded4(std::size_t n) { return (n + 3) & ~std::size_t{3}; }

}  // namespace

Result<GlbChunks> parseGlb(std::span<const std::uint8_t> bytes) {
  if (bytes.size() < 20) return Result<GlbChunks>::failure("GLB: shorter than a header and one chunk");
  if (readU32(bytes, 0) != kMagic) return Result<GlbChunks>::failure("GLB: bad magic (not a binary glTF)");
  if (readU32(bytes, 4) != 2) return Result<GlbChunks>::failure("GLB: unsupported container version");
  const std::size_t total = readU32(bytes, 8);
  if (total != bytes.size())
    return Result<GlbChunks>::failure("GLB: header length " + std::to_string(total) + " but " +
                                      std::to_string(bytes.size()) + " bytes present (truncated?)");
  GlbChunks chunks;
  std::size_t at = 12;
  bool haveJson = false;
  while (at + 8 <= total) {
    const std::size_t length = readU32(bytes, at);
    const std::uint32_t type = readU32(bytes, at + 4);
    if (length > total - at - 8) return Result<GlbChunks>::failure("GLB: chunk runs past the end");
    const auto body = bytes.subspan(at + 8, length);
    if (!haveJson) {
      if (type != kChunkJson) return Result<GlbChunks>::failure("GLB: first chunk is not JSON");
      chunks.json = std::string_view(reinterpret_cast<const char*>(body.data()), body.size());
      haveJson = true;
    } else if (type == kChunkBin && chunks.bin.empty()) {
      chunks.bin = body;
    }
    at += 8 + length;
  }
  if (!haveJson) return Result<GlbChunks>::failure("GLB: no JSON chunk");
  if (at != total) return Result<GlbChunks>::failure("GLB: trailing bytes after the last chunk");
  Result<GlbChunks> r;
  r.value = chunks;
  return r;
}

std::vector<std::uint8_t> composeGlb(std::string_view json, std::span<const std::uint8_t> bin) {
  const std::size_t jsonLen = padded4(json.size());
  const std::size_t binLen = padded4(bin.size());
  const std::size_t total = 12 + 8 + jsonLen + (bin.empty() ? 0 : 8 + binLen);
  std::vector<std::uint8_t> out;
  out.reserve(total);
  appendU32(out, kMagic);
  appendU32(out, 2);
  appendU32(out, static_cast<std::uint32_t>(total));
  appendU32(out, static_cast<std::uint32_t>(jsonLen));
  appendU32(out, kChunkJson);
  out.insert(out.end(), json.begin(), json.end());
  out.resize(out.size() + (jsonLen - json.size()), ' ');
  if (!bin.empty()) {
    appendU32(out, static_cast<std::uint32_t>(binLen));
    appendU32(out, kChunkBin);
    out.insert(out.end(), bin.begin(), bin.end());
    out.resize(out.size() + (binLen - bin.size()), 0);
  }
  return out;
}

}  // namespace clearroute
