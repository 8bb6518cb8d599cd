// clearroute runtime: SHA-256 digests (OpenSSL), the integrity check of tiles (tileset.h) and the
// bake's input checksums and bake id.
//
// Digests are 64 lower-case hex characters. Pure functions and a plain incremental hasher; no
// shared state, so thread-safe. Never throws on data (OpenSSL failures, which only happen when
// the library itself is broken, give an empty string).
#pragma once

#include <clearroute/format_export.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

namespace clearroute {

/// Incremental SHA-256: update() any number of times, then hexDigest() once.
class CLEARROUTE_FORMAT_EXPORT Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;

  void update(std::span<const std::uint8_t> bytes);
  void update(std::string_view text);
  /// The digest of everything passed to update(); the hasher is finished afterwards.
  [[nodiscard]] std::string hexDigest();

 private:
  struct Context;
  std::unique_ptr<Context> context_;
};

/// SHA-256 of a byte buffer, lower-case hex.
CLEARROUTE_FORMAT_EXPORT std::string sha256Hex(std::span<const std::uint8_t> bytes);

/// SHA-256 of a string's bytes, lower-case hex.
CLEARROUTE_FORMAT_EXPORT std::string sha256Hex(std::string_view text);

/// True for 64 lower-case hex characters (what sha256Hex returns).
CLEARROUTE_FORMAT_EXPORT bool isSha256Hex(std::string_view text);

}  // namespace clearroute
