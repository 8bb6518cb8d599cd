#include "small_bake.h"

#include "test_support.h"

#include <cmath>

namespace clearroute::test {

bake::BakeSettings smallRegionSettings(const std::filesystem::path& dir, int tileCells, int widthPx, int heightPx,
                                       double west, double north) {
  writeRaster(dir / "dem.tif", widthPx, heightPx, {west, 30, 0, north, 0, -30}, 32631, [=](int c, int r) {
    const double e = west + 30 * (c + 0.5), n = north - 30 * (r + 0.5);
    const double de = e - 381500, dn = n - 4701200;
    return 900.0 + 0.05 * (e - 380000) + 600.0 * std::exp(-(de * de + dn * dn) / (2 * 600.0 * 600.0));
  });
  bake::BakeSettings s;
  s.demPaths = {dir / "dem.tif"};
  s.outDir = dir / "out";
  s.tileCells = tileCells;
  s.progressBar = false;
  s.threads = 1;
  return s;
}

std::filesystem::path bakeSmallRegion(const std::filesystem::path& dir, int tileCells, int widthPx, int heightPx,
                                      double west, double north) {
  const bake::BakeSettings s = smallRegionSettings(dir, tileCells, widthPx, heightPx, west, north);
  const auto report = bake::runBake(s);
  EXPECT_EQ(report.tilesWritten, report.tilesTotal);
  return s.outDir;
}

TileAddress smallRegionTile(int dx, int dy, int tileCells) {
  // The grid's first vertex east of the DEM's west edge (380,000 m) and north of its south edge
  // (4,703,000 m - heightPx * 30 m = 4,700,000 m for the default 100 px), on the 50 m grid.
  const double tileM = tileCells * 50.0;
  return {static_cast<int>(std::floor(380000.0 / tileM)) + dx, static_cast<int>(std::floor(4700000.0 / tileM)) + dy, 0};
}

std::vector<TileAddress> tileAddresses(const TilesetInfo& tileset) {
  std::vector<TileAddress> out;
  for (const auto& t : tileset.tiles) out.push_back(t.address);
  return out;
}

}  // namespace clearroute::test
