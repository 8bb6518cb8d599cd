// The address table and plan grid of tile_index.h.
#include <clearroute/tile_index.h>

#include <algorithm>
#include <cmath>

namespace clearroute {
namespace {

bool valid(const PlanRect& r) {
  return std::isfinite(r.e0) && std::isfinite(r.n0) && std::isfinite(r.e1) && std::isfinite(r.n1) && r.e0 <= r.e1 &&
         r.n0 <= r.n1;
}

// The cell holding coordinate v along an axis of n cells, clamped to [0, n - 1] before any cast
// (v may be huge: a query radius of 1e300 is legal and means "everything").
int cellOf(double v, double origin, double cellM, int n) {
  const double c = std::floor((v - origin) / cellM);
  if (!(c > 0)) return 0;
  if (c >= n - 1) return n - 1;
  return static_cast<int>(c);
}

}  // namespace

PlanRect planRectOfBox(const TileBox& b) {
  const double he = std::abs(b[3]) + std::abs(b[6]) + std::abs(b[9]);
  const double hn = std::abs(b[4]) + std::abs(b[7]) + std::abs(b[10]);
  return {b[0] - he, b[1] - hn, b[0] + he, b[1] + hn};
}

std::int32_t TileIndex::find(TileAddress a) const {
  const std::int64_t x = std::int64_t{a.x} - firstTile[0], y = std::int64_t{a.y} - firstTile[1];
  if (a.level != 0 || x < 0 || y < 0 || x >= tileCount[0] || y >= tileCount[1]) return -1;
  const std::size_t slot =
      static_cast<std::size_t>(y) * static_cast<std::size_t>(tileCount[0]) + static_cast<std::size_t>(x);
  return slot < byAddress.size() ? byAddress[slot] : -1;
}

void TileIndex::appendCandidates(const PlanRect& area, std::vector<std::uint32_t>& out) const {
  if (!(area.e0 <= area.e1 && area.n0 <= area.n1)) return;  // NaN or inverted
  out.insert(out.end(), spanning.begin(), spanning.end());
  if (cellsE == 0 || cellsN == 0) return;
  // Entirely outside the grid: no cell can hold a tile there.
  if (area.e1 < originE || area.n1 < originN || area.e0 > originE + cellsE * cellM ||
      area.n0 > originN + cellsN * cellM)
    return;
  const int i0 = cellOf(area.e0, originE, cellM, cellsE), i1 = cellOf(area.e1, originE, cellM, cellsE);
  const int j0 = cellOf(area.n0, originN, cellM, cellsN), j1 = cellOf(area.n1, originN, cellM, cellsN);
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      const std::size_t c =
          static_cast<std::size_t>(j) * static_cast<std::size_t>(cellsE) + static_cast<std::size_t>(i);
      out.insert(out.end(), cellTiles.begin() + cellStart[c], cellTiles.begin() + cellStart[c + 1]);
    }
}

TileIndex buildTileIndex(std::span<const TileAddress> addresses, std::span<const PlanRect> rects,
                         std::array<int, 2> firstTile, std::array<int, 2> tileCount) {
  TileIndex index;
  const std::size_t n = std::min(addresses.size(), rects.size());
  index.rects.assign(rects.begin(), rects.begin() + static_cast<std::ptrdiff_t>(n));

  // Address table. The tileset reader has checked that tileCount is within its tile cap.
  if (tileCount[0] > 0 && tileCount[1] > 0) {
    index.firstTile = firstTile;
    index.tileCount = tileCount;
    index.byAddress.assign(static_cast<std::size_t>(tileCount[0]) * static_cast<std::size_t>(tileCount[1]), -1);
    for (std::size_t t = 0; t < n; ++t) {
      const std::int64_t x = std::int64_t{addresses[t].x} - firstTile[0], y = std::int64_t{addresses[t].y} - firstTile[1];
      if (addresses[t].level != 0 || x < 0 || y < 0 || x >= tileCount[0] || y >= tileCount[1]) continue;
      auto& entry = index.byAddress[static_cast<std::size_t>(y) * static_cast<std::size_t>(tileCount[0]) +
                                    static_cast<std::size_t>(x)];
      if (entry < 0) entry = static_cast<std::int32_t>(t);
    }
  }

  // Plan grid over the valid rectangles: cells as wide as the median tile, grown when that would
  // make more than about four cells per tile (a few very small tiles in a large extent).
  std::vector<double> sizes;
  PlanRect extent{1, 1, 0, 0};
  for (std::size_t t = 0; t < n; ++t) {
    const PlanRect& r = index.rects[t];
    if (!valid(r)) continue;
    if (sizes.empty()) {
      extent = r;
    } else {
      extent = {std::min(extent.e0, r.e0), std::min(extent.n0, r.n0), std::max(extent.e1, r.e1),
                std::max(extent.n1, r.n1)};
    }
    sizes.push_back(std::max(r.e1 - r.e0, r.n1 - r.n0));
  }
  if (sizes.empty()) return index;
  std::nth_element(sizes.begin(), sizes.begin() + static_cast<std::ptrdiff_t>(sizes.size() / 2), sizes.end());
  const double width = extent.e1 - extent.e0, height = extent.n1 - extent.n0;
  const double maxCells = 4.0 * static_cast<double>(sizes.size()) + 64.0;
  double cell = std::max(sizes[sizes.size() / 2], 1.0);
  cell = std::max(cell, std::sqrt(width * height / maxCells));
  cell = std::max({cell, width / maxCells, height / maxCells});  // long thin extents
  index.originE = extent.e0;
  index.originN = extent.n0;
  index.cellM = cell;
  index.cellsE = std::max(1, static_cast<int>(std::ceil(width / cell)));
  index.cellsN = std::max(1, static_cast<int>(std::ceil(height / cell)));

  // Counting sort of (cell, tile) pairs: one pass to count, one to fill.
  const std::size_t cells = static_cast<std::size_t>(index.cellsE) * static_cast<std::size_t>(index.cellsN);
  index.cellStart.assign(cells + 1, 0);
  auto forEachCell = [&](const PlanRect& r, auto&& visit) {
    const int i0 = cellOf(r.e0, index.originE, cell, index.cellsE),
              i1 = cellOf(r.e1, index.originE, cell, index.cellsE);
    const int j0 = cellOf(r.n0, index.originN, cell, index.cellsN),
              j1 = cellOf(r.n1, index.originN, cell, index.cellsN);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i)
        visit(static_cast<std::size_t>(j) * static_cast<std::size_t>(index.cellsE) + static_cast<std::size_t>(i));
  };
  auto coveredCells = [&](const PlanRect& r) {
    const long di = cellOf(r.e1, index.originE, cell, index.cellsE) - cellOf(r.e0, index.originE, cell, index.cellsE);
    const long dj = cellOf(r.n1, index.originN, cell, index.cellsN) - cellOf(r.n0, index.originN, cell, index.cellsN);
    return (di + 1) * (dj + 1);
  };
  std::vector<std::uint8_t> inGrid(n, 0);
  for (std::size_t t = 0; t < n; ++t) {
    const PlanRect& r = index.rects[t];
    if (!valid(r)) continue;
    if (coveredCells(r) > kMaxCellsPerIndexedTile) {
      index.spanning.push_back(static_cast<std::uint32_t>(t));
      continue;
    }
    inGrid[t] = 1;
    forEachCell(r, [&](std::size_t c) { ++index.cellStart[c + 1]; });
  }
  for (std::size_t c = 0; c < cells; ++c) index.cellStart[c + 1] += index.cellStart[c];
  index.cellTiles.resize(index.cellStart[cells]);
  std::vector<std::uint32_t> fill(index.cellStart.begin(), index.cellStart.end() - 1);
  for (std::size_t t = 0; t < n; ++t)
    if (inGrid[t])
      forEachCell(index.rects[t], [&](std::size_t c) { index.cellTiles[fill[c]++] = static_cast<std::uint32_t>(t); });
  return index;
}

}  // namespace clearroute
