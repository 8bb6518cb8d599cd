// clearroute runtime: the binary glTF (GLB) container, read and written in one place.
// GLB 2.0: a 12-byte header, a JSON chunk (padded with spaces) and an optional BIN chunk
// (padded with zeros). Pure functions, thread-safe, safe on untrusted bytes.
#pragma once

#include <clearroute/format_export.h>
#include <clearroute/result.h>

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace clearroute {

/// Views into a GLB byte buffer; valid while the buffer lives.
struct GlbChunks {
  std::string_view json;
  std::span<const std::uint8_t> bin;
};

/// Splits a GLB into its chunks, checking magic, version and every length.
CLEARROUTE_FORMAT_EXPORT Result<GlbChunks> parseGlb(std::span<const std::uint8_t> bytes);

/// Builds a GLB from a JSON text and a binary payload (which may be empty).
CLEARROUTE_FORMAT_EXPORT std::vector<std::uint8_t> composeGlb(std::string_view json, std::span<const std::uint8_t> bin);

}  // namespace clearroute
