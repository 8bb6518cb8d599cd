// Measurement, not a test: how far a bake's decoded positions lie outside their tiles' boxes in
// tileset.json, by kind (the margins of tile.h: kTileBoxMarginM, kOverlayBoxMarginM).
//   measure_tile_bounds DIR   (DIR holds tileset.json; default: the Andorra ctest fixture)
// Prints the largest excess (metres, along any ENU axis, 0 when inside) of the terrain vertices,
// the tiles' own landmarks, the neighbours' landmarks repeated as link ends, and the road points.
#include <clearroute/fetch.h>
#include <clearroute/tileset.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

using namespace clearroute;

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : CLEARROUTE_TEST_SCRATCH "/andorra";
  FileFetcher files(dir);
  const auto text = files.fetch("tileset.json");
  if (!text.ok()) {
    std::fprintf(stderr, "measure_tile_bounds: %s\n", text.errors.joinedErrors().c_str());
    return 1;
  }
  const auto ts = parseTileset(std::string_view(reinterpret_cast<const char*>(text.value->data()), text.value->size()));
  if (!ts.ok()) {
    std::fprintf(stderr, "measure_tile_bounds: %s\n", ts.errors.joinedErrors().c_str());
    return 1;
  }
  double terrain = 0, own = 0, linkEnds = 0, roads = 0;
  for (const TilesetTile& entry : ts.value->tiles) {
    const auto bytes = files.fetch(entry.uri);
    const auto tile = bytes.ok() ? decodeTile(*bytes.value) : Result<TileMesh>{};  // no box: measure, do not refuse
    if (!tile.ok()) {
      std::fprintf(stderr, "measure_tile_bounds: %s: unreadable\n", entry.uri.c_str());
      return 1;
    }
    // In the tile's own ENU frame (its transform), where its box is.
    TileMesh m = *tile.value;
    toLocalFrame(m, LocalFrame(ecefToGeodetic({entry.transform[12], entry.transform[13], entry.transform[14]})),
                 ts.value->frame);
    const TileBox& b = entry.localBox;
    auto excess = [&](const float* p) {
      double worst = 0;
      for (std::size_t k = 0; k < 3; ++k) {
        const double half = std::abs(b[3 + k]) + std::abs(b[6 + k]) + std::abs(b[9 + k]);
        worst = std::max(worst, std::abs(p[k] - b[k]) - half);
      }
      return worst;
    };
    for (std::size_t v = 0; v < m.vertexCount(); ++v) terrain = std::max(terrain, excess(&m.positions[v * 3]));
    for (const auto& l : m.terrainLandmarks) own = std::max(own, excess(l.position.data()));
    for (const auto& l : m.roadLandmarks)
      (l.owned ? own : linkEnds) = std::max(l.owned ? own : linkEnds, excess(l.position.data()));
    for (const auto& r : m.roads)
      for (const auto& p : r.points) roads = std::max(roads, excess(p.data()));
  }
  std::printf("%zu tiles; largest distance outside the tile's box, metres:\n", ts.value->tiles.size());
  std::printf(
      "  terrain vertices %.3f\n  own landmarks %.3f\n  neighbours' landmarks (link ends) %.3f\n  road points %.3f\n",
      terrain, own, linkEnds, roads);
  return 0;
}
