// Deterministic pseudo-random numbers for tests: splitmix64, the same sequence on every platform
// and standard library (unlike std::uniform_real_distribution).
#pragma once

#include <cstdint>

namespace clearroute::test {

/// Uniform numbers from a seed; a plain value, not thread-safe.
class Random {
 public:
  explicit Random(std::uint64_t seed) : state_(seed) {}
  /// The next number in [0, 1).
  double next() {
    std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * 0x1.0p-53;
  }
  /// The next number in [lo, hi).
  double in(double lo, double hi) { return lo + (hi - lo) * next(); }

 private:
  std::uint64_t state_;
};

}  // namespace clearroute::test
