// Stage "fill_voids": fill invalid heights by interpolation from valid neighbours.
//
// For each void, walk 8 rays (4 axis, 4 diagonal) up to `maxSteps` cells and take the first
// valid height on each; the fill is their inverse-square-distance weighted mean (the ray search
// of GDALFillNodata, without its smoothing passes). Only originally valid heights are used, so the
// result does not depend on the order of filling nor, given a margin of maxSteps cells, on
// which window was read. Pure function, thread-safe.
#pragma once

#include <cstdint>
#include <span>

namespace clearroute::bake {

struct FillResult {
  std::int64_t filled = 0;    ///< voids that received a height
  std::int64_t unfilled = 0;  ///< voids with no valid height on any ray
  int firstUnfilledX = -1, firstUnfilledY = -1;
};

/// Cell states for fillVoids.
enum : std::uint8_t { kVoidCell = 0, kValidCell = 1, kFilledCell = 2 };

/// Fills `heights` (row-major, width x height) where `state` is kVoidCell, and marks those cells
/// kFilledCell. Only kValidCell heights are interpolated from.
FillResult fillVoids(std::span<double> heights, std::span<std::uint8_t> state, int width, int height,
                     int maxSteps);

}  // namespace clearroute::bake
