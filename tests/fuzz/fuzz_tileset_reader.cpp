// libFuzzer harness: the tileset reader (parseTileset, tileset.h) on arbitrary text, then the
// tile index and the selection helpers on whatever it accepts (they must stay cheap and safe on
// any accepted tileset).
#include <clearroute/tile_cache.h>
#include <clearroute/tileset.h>

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto parsed = clearroute::parseTileset(text);
  if (!parsed.ok()) return 0;
  const clearroute::TilesetInfo& ts = *parsed.value;
  for (const auto& t : ts.tiles)
    if (ts.index.find(t.address) < 0) __builtin_trap();  // every tile is findable
  (void)clearroute::maxTileFileBytes(ts);
  const std::vector<clearroute::Enu> line = {{0, 0, 0}, {5000, 3000, 0}, {-2000, 8000, 0}};
  (void)clearroute::tilesAround(ts, line[0], 8000);
  (void)clearroute::tilesAlong(ts, line, 2000);
  if (!ts.tiles.empty()) {
    const auto& b = ts.tiles.front().box;
    (void)clearroute::tilesAround(ts, {b[0], b[1], b[2]}, 1.0);
  }
  return 0;
}
