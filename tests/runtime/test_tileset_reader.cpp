// The tileset reader (tileset.h) on good and hostile tileset.json text: the integrity record of a
// bake, compatibility with tilesets that lack it, the caps (depth, nodes, grid size, bytes), deep
// nesting (20,000 levels: an error, not a stack overflow, in-process and through
// `clearroute-bake inspect`), implausible bounding boxes and addresses; and the tile index
// (tile_index.h) against a brute-force scan of the same tiles.
#include "processes.h"
#include "small_bake.h"
#include "test_support.h"
#include "tile_builder.h"

#include <clearroute/sha256.h>
#include <clearroute/tile_cache.h>
#include <clearroute/tileset.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>

using namespace clearroute;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

json minimalTileset(int tilesX, int tilesY) {
  return json::parse(test::minimalTilesetJson(tilesX, tilesY));
}

std::string parseError(const std::string& text, const TilesetLimits& limits = {}) {
  const auto r = parseTileset(text, limits);
  return r.ok() ? std::string() : r.errors.joinedErrors();
}

std::string nestedTileset(int levels) {
  return test::nestedTilesetJson(levels);
}

fs::path bakeSmall(const std::string& name) {
  return test::bakeSmallRegion(test::scratchDir("tileset_reader_" + name));
}

}  // namespace

TEST(TilesetReader, RecordsEachTilesIntegrity) {
  const fs::path dir = bakeSmall("integrity");
  const auto ts = parseTileset(test::readText(dir / "tileset.json"));
  ASSERT_TRUE(ts.ok()) << ts.errors.joinedErrors();
  ASSERT_EQ(ts.value->tiles.size(), 20u);  // 3.6 x 3.0 km at 50 m, 16-cell tiles: 5 x 4
  EXPECT_EQ(ts.value->bakeId.size(), 64u);
  for (const TilesetTile& t : ts.value->tiles) {
    const auto bytes = test::readBytes(dir / t.uri);
    EXPECT_EQ(t.bytes, bytes.size()) << t.uri;
    EXPECT_EQ(t.sha256, sha256Hex(bytes)) << t.uri;
    // Each tile's record names its fingerprint (what it read), which its GLB carries too; the
    // tileset's bake_id names the whole bake.
    EXPECT_TRUE(isSha256Hex(t.bakeId)) << t.uri;
    EXPECT_NE(t.bakeId, ts.value->bakeId) << t.uri;
    const auto tile = decodeTilesetTile(bytes, t, ts.value->bakeId);
    EXPECT_TRUE(tile.ok()) << t.uri << ": " << tile.errors.joinedErrors();
    if (tile.ok()) {
      EXPECT_EQ(tile.value->bakeId, t.bakeId) << t.uri;
    }
    EXPECT_EQ(ts.value->index.find(t.address), static_cast<std::int32_t>(&t - ts.value->tiles.data()));
  }
  EXPECT_EQ(ts.value->index.find(test::smallRegionTile(5, 0)), -1);
  EXPECT_EQ(maxTileFileBytes(*ts.value),
            2 * std::max_element(ts.value->tiles.begin(), ts.value->tiles.end(), [](const auto& a, const auto& b) {
                  return a.bytes < b.bytes;
                })->bytes);
}

// A format 4 grid whose tiles would lie beyond kMaxTileCoordinate (where tile keys would meet) is
// refused with a message, before any tile is read.
TEST(TilesetReader, GridsBeyondTheTileCoordinateRangeAreErrors) {
  const fs::path dir = bakeSmall("far_grid");
  json doc = json::parse(test::readText(dir / "tileset.json"));
  json& grid = doc["extras"]["clearroute"]["grid"];
  ASSERT_TRUE(grid.contains("vertex_range"));
  // 1-cell tiles (vertex ranges are bounded by +-2^29, so only tiles of under 2 cells get there):
  // the tiles of vertices 2^28 - 1 .. 2^28 + 1 reach x = 2^28.
  json moved = doc;
  moved["extras"]["clearroute"]["grid"]["tile_cells"] = 1;
  moved["extras"]["clearroute"]["grid"]["vertex_range"] = {kMaxTileCoordinate - 1, 0, kMaxTileCoordinate + 1, 1};
  const auto r = parseTileset(moved.dump());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.errors.joinedErrors().find("beyond +-2^28"), std::string::npos) << r.errors.joinedErrors();
  // The same tileset as baked loads.
  EXPECT_TRUE(parseTileset(doc.dump()).ok());
}

TEST(TilesetReader, TilesetsWithoutIntegrityRecordsStillLoad) {
  // The compatibility promise: a tileset baked before the per-tile record (no content.extras;
  // its tiles carry the tileset's bake_id), the format 2 fixture.
  const fs::path dir = fs::path(CLEARROUTE_SOURCE_DIR) / "tests" / "data" / "legacy_v2";
  const auto ts = parseTileset(test::readText(dir / "tileset.json"));
  ASSERT_TRUE(ts.ok()) << ts.errors.joinedErrors();
  EXPECT_TRUE(ts.value->tiles[0].sha256.empty());
  EXPECT_EQ(ts.value->tiles[0].bytes, 0u);
  EXPECT_EQ(maxTileFileBytes(*ts.value), kDefaultMaxTileBytes);
  TileCacheOptions o;
  o.synchronous = true;
  auto stream = TileStream::open(std::make_unique<FileFetcher>(dir), o);
  ASSERT_TRUE(stream.ok()) << stream.errors.joinedErrors();
  const auto all = test::tileAddresses(*ts.value);
  const auto got = (*stream.value)->acquire(all);
  EXPECT_EQ(got.tiles.size(), all.size()) << got.errors.joinedErrors();
}

TEST(TilesetReader, IntegrityRecordsMustBeWellFormed) {
  json t = minimalTileset(1, 1);
  auto& content = t["root"]["children"][0]["content"];
  content["extras"] = {{"clearroute", {{"sha256", "abc"}}}};
  EXPECT_NE(parseError(t.dump()).find("sha256"), std::string::npos);
  content["extras"] = {{"clearroute", {{"bytes", -5}}}};
  EXPECT_NE(parseError(t.dump()).find("bytes"), std::string::npos);
  content["extras"] = {{"clearroute", {{"bake_id", std::string(64, 'G')}}}};
  EXPECT_NE(parseError(t.dump()).find("bake_id"), std::string::npos);
  content["extras"] = {
      {"clearroute", {{"bake_id", std::string(64, 'c')}, {"bytes", 10}, {"sha256", std::string(64, 'd')}}}};
  EXPECT_EQ(parseError(t.dump()), "");
}

TEST(TilesetReader, DeepNestingIsAnErrorNotAStackOverflow) {
  // 20,000 levels (313 KB): the recursive reader this replaced died with SIGSEGV.
  const std::string deep = nestedTileset(20000);
  EXPECT_GT(deep.size(), 300000u);
  EXPECT_NE(parseError(deep).find("deeper than 64 levels"), std::string::npos) << parseError(deep);
  // The cap is exact: 64 levels below the root are read, 65 are not.
  EXPECT_EQ(parseError(nestedTileset(64)), "");
  EXPECT_NE(parseError(nestedTileset(65)).find("deeper than 64"), std::string::npos);
  const auto ok = parseTileset(nestedTileset(64));
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(ok.value->tiles.size(), 1u);

  // Deep JSON elsewhere (never walked) parses and frees without recursion either.
  json t = minimalTileset(1, 1);
  std::string text = t.dump();
  text.insert(text.rfind('}'), ",\"junk\":" + std::string(200000, '[') + std::string(200000, ']'));
  EXPECT_EQ(parseError(text), "");
}

TEST(TilesetReader, DeepNestingThroughInspectExitsWithBadData) {
  const fs::path dir = test::scratchDir("tileset_reader_inspect_deep");
  std::ofstream(dir / "tileset.json") << nestedTileset(20000);
  const auto r = test::runProcess({CLEARROUTE_BAKE_EXE, "inspect", dir.string()});
  EXPECT_EQ(r.exitCode, 9) << r.output;  // BadData, not 139 (SIGSEGV)
  EXPECT_NE(r.output.find("tileset.json"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("deeper than 64 levels"), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;  // one line
}

TEST(TilesetReader, CapsOnNodesGridAndBytes) {
  const std::string text = minimalTileset(4, 3).dump();
  TilesetLimits limits;
  limits.maxTiles = 12;
  EXPECT_NE(parseError(text, limits).find("more than 12 tiles"), std::string::npos)
      << parseError(text, limits);  // 13 nodes
  limits.maxTiles = 13;
  EXPECT_EQ(parseError(text, limits), "");
  limits.maxBytes = text.size() - 1;
  EXPECT_NE(parseError(text, limits).find("more than the limit"), std::string::npos);
  // A grid of 2e5 x 2e5 tiles is refused before anything is allocated for it.
  json t = minimalTileset(1, 1);
  t["extras"]["clearroute"]["grid"]["tiles"] = {200000, 200000};
  EXPECT_NE(parseError(t.dump()).find("more than 1000000 tiles"), std::string::npos) << parseError(t.dump());
}

TEST(TilesetReader, ImplausibleBoxesAndNumbersAreErrors) {
  auto withBox = [](const json& box) {
    json t = minimalTileset(2, 1);
    t["root"]["children"][1]["boundingVolume"]["box"] = box;
    return parseError(t.dump());
  };
  EXPECT_EQ(withBox({50, 0, 500, 50, 0, 0, 0, 50, 0, 0, 0, 10}), "");
  // Half-axes of 1e308 m would make the tile wanted by every frame.
  EXPECT_NE(withBox({50, 0, 500, 1e308, 0, 0, 0, 50, 0, 0, 0, 10}).find("tile 0/1_0: bounding box half-axis"),
            std::string::npos)
      << withBox({50, 0, 500, 1e308, 0, 0, 0, 50, 0, 0, 0, 10});
  EXPECT_NE(withBox({50, 0, 500, 0, 2e6, 0, 0, 50, 0, 0, 0, 10}).find("half-axis"), std::string::npos);
  EXPECT_NE(withBox({5e6, 0, 500, 50, 0, 0, 0, 50, 0, 0, 0, 10}).find("centre"), std::string::npos);
  EXPECT_NE(withBox({50, 0, 500, 50, 0, 0}).find("12 numbers"), std::string::npos);
  EXPECT_NE(withBox({50, "x", 500, 50, 0, 0, 0, 50, 0, 0, 0, 10}).find("not a number"), std::string::npos);
  // 1e999 overflows to infinity in the JSON parser.
  json t = minimalTileset(1, 1);
  std::string text = t.dump();
  const std::string box = t["root"]["children"][0]["boundingVolume"]["box"].dump();
  text.replace(text.find(box), box.size(), "[0,0,500,1e999,0,0,0,50,0,0,0,10]");
  EXPECT_FALSE(parseError(text).empty());

  auto withGrid = [](const char* key, const json& value) {
    json x = minimalTileset(1, 1);
    x["extras"]["clearroute"]["grid"][key] = value;
    return parseError(x.dump());
  };
  EXPECT_NE(withGrid("tile_cells", 1e300).find("not an integer"), std::string::npos);  // no float-to-int UB
  EXPECT_NE(withGrid("tile_cells", 0).find("tile_cells"), std::string::npos);
  EXPECT_NE(withGrid("spacing_m", -50).find("positive"), std::string::npos);
  json frame = minimalTileset(1, 1);
  frame["extras"]["clearroute"]["frame"]["origin"]["lat_deg"] = 95;
  EXPECT_NE(parseError(frame.dump()).find("WGS84"), std::string::npos);
}

TEST(TilesetReader, AddressesOutsideTheGridOrTwiceAreErrors) {
  json t = minimalTileset(2, 2);
  t["root"]["children"][3]["extras"]["clearroute"]["tile"] = {2, 1};
  EXPECT_NE(parseError(t.dump()).find("outside 0..1"), std::string::npos) << parseError(t.dump());
  t["root"]["children"][3]["extras"]["clearroute"]["tile"] = {0, 0};
  EXPECT_NE(parseError(t.dump()).find("tile 0/0_0 is listed twice"), std::string::npos) << parseError(t.dump());
  t["root"]["children"][3]["extras"]["clearroute"]["tile"] = {-1, 0};
  EXPECT_FALSE(parseError(t.dump()).empty());
}

TEST(TilesetReader, TreeOrderIsDocumentOrder) {
  // Children of children, read depth first: the iterative walk keeps the recursive one's order.
  json t = minimalTileset(3, 1);
  json a = t["root"]["children"][0], b = t["root"]["children"][1], c = t["root"]["children"][2];
  a["children"] = json::array({b});
  t["root"]["children"] = json::array({a, c});
  const auto r = parseTileset(t.dump());
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  ASSERT_EQ(r.value->tiles.size(), 3u);
  EXPECT_EQ(r.value->tiles[0].address, (TileAddress{0, 0}));
  EXPECT_EQ(r.value->tiles[1].address, (TileAddress{1, 0}));
  EXPECT_EQ(r.value->tiles[2].address, (TileAddress{2, 0}));
}

namespace {

// The selection helpers' specification, by scanning every tile (the oracle for the index).
double rectDistance(double e, double n, const PlanRect& r) {
  return std::hypot(std::max({r.e0 - e, 0.0, e - r.e1}), std::max({r.n0 - n, 0.0, n - r.n1}));
}

std::vector<TileAddress> scanAround(const TilesetInfo& ts, const Enu& c, double radius) {
  std::vector<std::pair<double, TileAddress>> found;
  for (const auto& t : ts.tiles) {
    const double d = rectDistance(c.e, c.n, planRectOfBox(t.box));
    if (d <= radius) found.emplace_back(d, t.address);
  }
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) {
    if (a.first != b.first) return a.first < b.first;
    return a.second.x != b.second.x ? a.second.x < b.second.x : a.second.y < b.second.y;
  });
  std::vector<TileAddress> out;
  for (const auto& f : found) out.push_back(f.second);
  return out;
}

}  // namespace

TEST(TileIndex, TilesAroundAndAlongEqualAScanOfEveryTile) {
  // Regular tiles, a few spanning ones (over kMaxCellsPerIndexedTile cells), tiny ones, rotated
  // boxes; random circles and polylines, far outside included.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0, 1);
  TilesetInfo ts;
  ts.tileCount = {40, 30};
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) {
      if (unit(rng) < 0.1) continue;  // holes
      const double e = x * 1000.0 - 20000, n = y * 1000.0 - 15000;
      double h = 500 + 20 * unit(rng);
      if (unit(rng) < 0.01) h = 6000;  // spanning
      if (unit(rng) < 0.05) h = 5;     // tiny
      const double r = 0.3 * unit(rng);
      TilesetTile t;
      t.address = {x, y};
      t.uri = "t";
      t.box = {e, n, 0, h * std::cos(r), h * std::sin(r), 0, -h * std::sin(r), h * std::cos(r), 0, 0, 0, 10};
      ts.tiles.push_back(t);
    }
  indexTiles(ts);
  EXPECT_FALSE(ts.index.spanning.empty());
  for (int q = 0; q < 300; ++q) {
    const Enu c{unit(rng) * 60000 - 30000, unit(rng) * 50000 - 25000, 0};
    const double radius = q % 50 == 0 ? 1e9 : unit(rng) * 5000;
    EXPECT_EQ(tilesAround(ts, c, radius), scanAround(ts, c, radius)) << q;
  }
  // tilesAlong: every tile within the radius of some segment, each once, ordered by the first
  // segment reaching it and then by the distance of its rectangle from that segment's start. The
  // oracle scans every tile with its own segment distance (a ternary search over the convex
  // distance along the segment) and skips tiles within 1e-6 m of the radius.
  for (int q = 0; q < 60; ++q) {
    std::vector<Enu> line;
    Enu p{unit(rng) * 40000 - 20000, unit(rng) * 30000 - 15000, 0};
    for (int k = 0; k < 20; ++k) {
      line.push_back(p);
      p.e += unit(rng) * 3000 - 1500;
      p.n += unit(rng) * 3000 - 1500;
    }
    const double radius = unit(rng) * 2000;
    const auto along = tilesAlong(ts, line, radius);
    struct Hit {
      std::size_t segment;
      double distance;
      TileAddress address;
    };
    std::vector<Hit> expect;
    std::vector<TileAddress> ambiguous;
    for (const auto& t : ts.tiles) {
      const PlanRect r = planRectOfBox(t.box);
      for (std::size_t s = 0; s + 1 < line.size(); ++s) {
        // The segment's bounding box is no farther than the segment: a cheap exact pre-filter.
        const PlanRect bbox{std::min(line[s].e, line[s + 1].e), std::min(line[s].n, line[s + 1].n),
                            std::max(line[s].e, line[s + 1].e), std::max(line[s].n, line[s + 1].n)};
        const double gapE = std::max({bbox.e0 - r.e1, 0.0, r.e0 - bbox.e1}),
                     gapN = std::max({bbox.n0 - r.n1, 0.0, r.n0 - bbox.n1});
        if (std::hypot(gapE, gapN) > radius + 1e-6) continue;
        auto at = [&](double f) {
          return rectDistance(line[s].e + f * (line[s + 1].e - line[s].e), line[s].n + f * (line[s + 1].n - line[s].n),
                              r);
        };
        double lo = 0, hi = 1;
        for (int it = 0; it < 100; ++it) {
          const double m1 = lo + (hi - lo) / 3, m2 = hi - (hi - lo) / 3;
          if (at(m1) < at(m2))
            hi = m2;
          else
            lo = m1;
        }
        const double d = std::min({at(0), at(1), at((lo + hi) / 2)});
        if (std::abs(d - radius) < 1e-6) ambiguous.push_back(t.address);
        if (d <= radius) {
          expect.push_back({s, rectDistance(line[s].e, line[s].n, r), t.address});
          break;
        }
      }
    }
    std::sort(expect.begin(), expect.end(), [](const Hit& a, const Hit& b) {
      if (a.segment != b.segment) return a.segment < b.segment;
      if (a.distance != b.distance) return a.distance < b.distance;
      return a.address.x != b.address.x ? a.address.x < b.address.x : a.address.y < b.address.y;
    });
    std::vector<TileAddress> expected;
    for (const Hit& h : expect) expected.push_back(h.address);
    if (ambiguous.empty()) {
      EXPECT_EQ(along, expected) << q;
    }
  }
  // Outside the extent, and NaN queries: nothing (and no crash).
  EXPECT_TRUE(tilesAround(ts, {1e7, 1e7, 0}, 10).empty());
  EXPECT_TRUE(tilesAround(ts, {std::nan(""), 0, 0}, 10).empty());
  EXPECT_TRUE(tilesAround(ts, {0, 0, 0}, std::nan("")).empty());
}
