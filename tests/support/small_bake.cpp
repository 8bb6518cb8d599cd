#include "small_bake.h"

#include "test_support.h"

#include <cmath>

namespace clearroute::test {

bake::BakeSettings smallRegionSettings(const std::filesystem::path& dir, int tileCells, int widthPx, int heightPx) {
  writeRaster(dir / "dem.tif", widthPx, heightPx, {380000, 30, 0, 4703000, 0, -30}, 32631, [](int c, int r) {
    const double e = 380000 + 30 * (c + 0.5), n = 4703000 - 30 * (r + 0.5);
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

std::filesystem::path bakeSmallRegion(const std::filesystem::path& dir, int tileCells, int widthPx, int heightPx) {
  const bake::BakeSettings s = smallRegionSettings(dir, tileCells, widthPx, heightPx);
  const auto report = bake::runBake(s);
  EXPECT_EQ(report.tilesWritten, report.tilesTotal);
  return s.outDir;
}

std::vector<TileAddress> tileAddresses(const TilesetInfo& tileset) {
  std::vector<TileAddress> out;
  for (const auto& t : tileset.tiles) out.push_back(t.address);
  return out;
}

}  // namespace clearroute::test
