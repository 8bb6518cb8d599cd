// The C API harness's input (fuzz_c_api.cpp), as far as the seed writer (write_seeds.cpp) must
// agree with it: which inputs may run frames.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace clearroute::fuzz {

/// One input in kUpdatesOneIn may run cr_view_update (the keyframes and the field: tens of
/// milliseconds under the sanitizers, a hundred times every other call); the rest make the same
/// calls without frames. Which ones is decided by a hash of the whole input, which mutations
/// scramble: the fuzzer cannot breed a corpus of frame-running inputs, so the frame path keeps
/// its share of the time and everything else runs a hundred times as often.
inline constexpr std::uint32_t kUpdatesOneIn = 64;

/// FNV-1a (32 bits) of the input.
inline std::uint32_t inputHash(std::span<const std::uint8_t> bytes) {
  std::uint32_t h = 2166136261u;
  for (const std::uint8_t b : bytes) h = (h ^ b) * 16777619u;
  return h;
}

/// Whether the input may run frames (cr_view_update).
inline bool mayUpdate(std::span<const std::uint8_t> bytes) {
  return inputHash(bytes) % kUpdatesOneIn == 0;
}

}  // namespace clearroute::fuzz
