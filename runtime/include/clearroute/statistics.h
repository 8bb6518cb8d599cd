// clearroute runtime: small summary statistics shared by the deformation and the drive tool's
// metrics. Pure; safe to call concurrently.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace clearroute {

/// The median of `v` (the upper one for an even count: element size / 2 in sorted order), in the
/// values' own units; 0 for an empty vector. Takes a copy because it reorders.
inline double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

/// The arithmetic mean of `v`, in the values' own units; 0 for an empty vector.
inline double mean(const std::vector<double>& v) {
  double sum = 0;
  for (const double x : v) sum += x;
  return v.empty() ? 0 : sum / static_cast<double>(v.size());
}

}  // namespace clearroute
