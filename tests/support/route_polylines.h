// Head-unit-like polylines made from a route's points, for the route matching tests and benchmark:
// simplified as a head unit's router would hand them over, and with deterministic noise.
#pragma once

#include <clearroute/geodesy.h>

#include "test_random.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

namespace clearroute::test {

/// Douglas-Peucker in the east-north plane: the points kept are within toleranceM (metres) of
/// the polyline's chords; the two ends are always kept.
inline std::vector<Enu> simplifiedPolyline(std::span<const Enu> p, double toleranceM) {
  if (p.size() < 3) return {p.begin(), p.end()};
  std::vector<std::uint8_t> keep(p.size(), 0);
  keep.front() = keep.back() = 1;
  std::vector<std::pair<std::size_t, std::size_t>> stack = {{0, p.size() - 1}};
  while (!stack.empty()) {
    const auto [a, b] = stack.back();
    stack.pop_back();
    double worst = 0;
    std::size_t at = a;
    const double de = p[b].e - p[a].e, dn = p[b].n - p[a].n, len = std::hypot(de, dn);
    for (std::size_t k = a + 1; k < b; ++k) {
      const double d = len > 0 ? std::abs((p[k].e - p[a].e) * dn - (p[k].n - p[a].n) * de) / len
                               : std::hypot(p[k].e - p[a].e, p[k].n - p[a].n);
      if (d > worst) {
        worst = d;
        at = k;
      }
    }
    if (worst > toleranceM) {
      keep[at] = 1;
      stack.push_back({a, at});
      stack.push_back({at, b});
    }
  }
  std::vector<Enu> out;
  for (std::size_t k = 0; k < p.size(); ++k)
    if (keep[k]) out.push_back(p[k]);
  return out;
}

/// The polyline resampled at most every `stepM` metres (its own points kept), then every point
/// but the two ends moved by up to `amplitudeM` metres east and north (uniform, from `seed`).
inline std::vector<Enu> jitteredPolyline(std::span<const Enu> p, double amplitudeM, double stepM, std::uint64_t seed) {
  std::vector<Enu> out;
  for (std::size_t k = 0; k + 1 < p.size(); ++k) {
    const double len = std::hypot(p[k + 1].e - p[k].e, p[k + 1].n - p[k].n);
    const int pieces = std::max(1, static_cast<int>(std::ceil(len / stepM)));
    for (int q = 0; q < pieces; ++q) {
      const double t = static_cast<double>(q) / pieces;
      out.push_back({p[k].e + t * (p[k + 1].e - p[k].e), p[k].n + t * (p[k + 1].n - p[k].n),
                     p[k].u + t * (p[k + 1].u - p[k].u)});
    }
  }
  if (!p.empty()) out.push_back(p.back());
  Random rng(seed);
  for (std::size_t k = 1; k + 1 < out.size(); ++k) {
    out[k].e += rng.in(-amplitudeM, amplitudeM);
    out[k].n += rng.in(-amplitudeM, amplitudeM);
  }
  return out;
}

}  // namespace clearroute::test
