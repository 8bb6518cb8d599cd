#include "fill_voids.h"

#include <cassert>
#include <cmath>

namespace clearroute::bake {

FillResult fillVoids(std::span<double> heights, std::span<std::uint8_t> state, int width, int height,
                     int maxSteps) {
  assert(heights.size() == state.size());
  assert(heights.size() == static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  static constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  static constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  FillResult result;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const std::size_t at = static_cast<std::size_t>(y) * width + x;
      if (state[at] != kVoidCell) continue;
      double sum = 0, weights = 0;
      for (int d = 0; d < 8; ++d) {
        const double stepLength = d < 4 ? 1.0 : std::sqrt(2.0);
        for (int s = 1; s <= maxSteps; ++s) {
          const int cx = x + kDx[d] * s, cy = y + kDy[d] * s;
          if (cx < 0 || cy < 0 || cx >= width || cy >= height) break;
          const std::size_t k = static_cast<std::size_t>(cy) * width + cx;
          if (state[k] == kValidCell) {
            const double dist = s * stepLength;
            const double w = 1.0 / (dist * dist);
            sum += w * heights[k];
            weights += w;
            break;
          }
        }
      }
      if (weights > 0) {
        heights[at] = sum / weights;
        state[at] = kFilledCell;
        ++result.filled;
      } else {
        if (result.unfilled == 0) {
          result.firstUnfilledX = x;
          result.firstUnfilledY = y;
        }
        ++result.unfilled;
      }
    }
  return result;
}

}  // namespace clearroute::bake
