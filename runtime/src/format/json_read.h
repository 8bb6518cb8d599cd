// Checked reads of numbers from untrusted JSON (tileset.json, a tile's glTF JSON). nlohmann's
// get<int>() on a value like 1e300 casts a double out of range (undefined behaviour); these
// check the type and range first. They throw std::runtime_error, which each reader catches and
// turns into an error message (result.h).
#pragma once

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>

namespace clearroute::json_read {

/// A finite number (integer or floating point).
inline double finite(const nlohmann::json& j, std::string_view what) {
  if (!j.is_number()) throw std::runtime_error(std::string(what) + " is not a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) throw std::runtime_error(std::string(what) + " is not a finite number");
  return v;
}

/// An integer in [lo, hi]. Floating-point values are refused, even integral ones.
inline std::int64_t integer(const nlohmann::json& j, std::int64_t lo, std::int64_t hi, std::string_view what) {
  std::int64_t v = 0;
  if (j.is_number_unsigned()) {
    const auto u = j.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
      throw std::runtime_error(std::string(what) + " is too large");
    v = static_cast<std::int64_t>(u);
  } else if (j.is_number_integer()) {
    v = j.get<std::int64_t>();
  } else {
    throw std::runtime_error(std::string(what) + " is not an integer");
  }
  if (v < lo || v > hi)
    throw std::runtime_error(std::string(what) + " " + std::to_string(v) + " is outside " + std::to_string(lo) + ".." +
                             std::to_string(hi));
  return v;
}

/// A non-negative integer that fits in size_t and in [0, hi].
inline std::size_t count(const nlohmann::json& j, std::size_t hi, std::string_view what) {
  const auto top = static_cast<std::int64_t>(std::min<std::uint64_t>(hi, std::numeric_limits<std::int64_t>::max()));
  return static_cast<std::size_t>(integer(j, 0, top, what));
}

/// An int in [lo, hi].
inline int small(const nlohmann::json& j, int lo, int hi, std::string_view what) {
  return static_cast<int>(integer(j, lo, hi, what));
}

}  // namespace clearroute::json_read
