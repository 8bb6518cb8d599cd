// The tile reader on good and bad bytes: a baked tile decodes with the counts the bake wrote;
// format 1 and 2 fixture tiles still decode; truncated, bit-flipped and JSON-damaged tiles give
// errors, never a crash or an exception.
#include "bake.h"
#include "encode_tile.h"
#include "test_support.h"

#include <clearroute/glb.h>
#include <clearroute/tile.h>
#include <clearroute/tileset.h>

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <map>
#include <string>
#include <vector>

using namespace clearroute;

namespace {

std::vector<std::uint8_t> bakeOneTile() {
  static std::vector<std::uint8_t> bytes;
  if (!bytes.empty()) return bytes;
  const auto dir = test::scratchDirForThisTest("tile_reader");
  test::writeRaster(dir / "dem.tif", 40, 40, {380000, 30, 0, 4701200, 0, -30}, 32631,
                    [](int c, int r) { return 1200.0 + 3.0 * c - 2.0 * r; });
  bake::BakeSettings s;
  s.demPaths = {dir / "dem.tif"};
  s.outDir = dir / "out";
  s.tileCells = 256;  // the 23 x 23 vertices from CRS (380050, 4700050) lie in one tile of 12.8 km
  s.progressBar = false;
  bake::runBake(s);
  bytes = test::readBytes(dir / "out" / "tiles" / "0" / "29_367.glb");
  return bytes;
}

// The tile in its own ENU frame (at its lattice origin), where up is z.
TileMesh upright(TileMesh tile) {
  const LocalFrame own(ecefToGeodetic(tile.frame.ecefOrigin));
  toLocalFrame(tile, own, own);
  return tile;
}

std::filesystem::path legacyDir(int version) {
  return std::filesystem::path(CLEARROUTE_SOURCE_DIR) / "tests" / "data" / ("legacy_v" + std::to_string(version));
}

}  // namespace

TEST(TileReader, DecodesABakedTile) {
  const auto bytes = bakeOneTile();
  const auto tile = decodeTile(bytes);
  ASSERT_TRUE(tile.ok()) << tile.errors.joinedErrors();
  // 40 pixels of 30 m: the 50 m grid has 23 x 23 vertices in one tile.
  EXPECT_EQ(tile.value->vertexCount(), 23u * 23u);
  EXPECT_EQ(tile.value->triangleCount(), 22u * 22u * 2u);
  EXPECT_EQ(tile.value->address, (TileAddress{29, 367, 0}));
  EXPECT_EQ(tile.value->formatVersion, bake::tileFormatVersion(bake::TileCodec::Draco));
  EXPECT_EQ(tile.value->bakeId.size(), 64u);
  EXPECT_EQ(tile.value->frame.kind, TileFrame::Kind::EcefOffset);
  EXPECT_EQ(tile.value->gridRange, (std::array<int, 4>{7601, 94001, 7623, 94023}));
  ASSERT_GT(tile.value->texturePng.size(), 8u);
  EXPECT_EQ(tile.value->texturePng[1], 'P');  // PNG signature
  const TileMesh enu = upright(*tile.value);
  for (std::size_t v = 0; v < enu.vertexCount(); ++v) {
    const float* n = &enu.normals[v * 3];
    EXPECT_GT(n[2], 0.9f);  // gentle slopes: normals point up in ENU
  }
}

TEST(TileReader, ReadsFormatOneAndTwoTiles) {
  // Fixture tilesets baked by the format 1 and 2 bakes from one DEM and road file
  // (tests/data/README.md): the reader still reads them, in the tileset's ENU frame, and both
  // give the same geometry (format 2 changed only where TEXCOORD_0 is stored).
  std::map<int, std::vector<TileMesh>> byVersion;
  for (const int version : {1, 2}) {
    const auto text = test::readText(legacyDir(version) / "tileset.json");
    const auto tileset = parseTileset(text);
    ASSERT_TRUE(tileset.ok()) << tileset.errors.joinedErrors();
    EXPECT_EQ(tileset.value->formatVersion, version);
    ASSERT_EQ(tileset.value->tiles.size(), 4u);
    EXPECT_TRUE(tileset.value->coarseTiles.empty());
    std::size_t landmarks = 0, roads = 0;
    for (const auto& entry : tileset.value->tiles) {
      auto tile = decodeTile(test::readBytes(legacyDir(version) / entry.uri));
      ASSERT_TRUE(tile.ok()) << entry.uri << ": " << tile.errors.joinedErrors();
      EXPECT_EQ(tile.value->formatVersion, version);
      EXPECT_EQ(tile.value->frame.kind, TileFrame::Kind::Enu);
      EXPECT_EQ(tile.value->address, entry.address);
      EXPECT_EQ(tile.value->texcoords.size(), tile.value->vertexCount() * 2);
      landmarks += tile.value->terrainLandmarks.size() + tile.value->roadLandmarks.size();
      roads += tile.value->roads.size();
      // ENU of the tileset: within its box (which the bake measured on the same floats).
      for (std::size_t v = 0; v < tile.value->vertexCount(); ++v)
        for (int a = 0; a < 3; ++a)
          EXPECT_LE(std::abs(tile.value->positions[v * 3 + a] - entry.box[a]), entry.box[3 + a * 4] + 1e-3);
      // Moving into the frame they are in changes nothing; into another and back, a millimetre.
      TileMesh moved = *tile.value;
      toLocalFrame(moved, tileset.value->frame, tileset.value->frame);
      EXPECT_EQ(moved.positions, tile.value->positions);
      const LocalFrame elsewhere(Geodetic{42.5, 1.6, 100});
      toLocalFrame(moved, elsewhere, tileset.value->frame);
      EXPECT_EQ(moved.frame.enuOrigin->latDeg, 42.5);
      EXPECT_GT(std::abs(moved.positions[0] - tile.value->positions[0]), 100.0f);
      toLocalFrame(moved, tileset.value->frame, tileset.value->frame);
      for (std::size_t k = 0; k < moved.positions.size(); ++k) EXPECT_NEAR(moved.positions[k], tile.value->positions[k], 1e-3);
      for (std::size_t k = 0; k < moved.normals.size(); ++k) EXPECT_NEAR(moved.normals[k], tile.value->normals[k], 1e-6);
      byVersion[version].push_back(std::move(*tile.value));
    }
    EXPECT_GT(landmarks, 0u);
    EXPECT_GT(roads, 0u);
  }
  // Format 1 tiles were coded with edgebreaker, which reorders vertices: compare by position.
  ASSERT_EQ(byVersion[1].size(), byVersion[2].size());
  for (std::size_t t = 0; t < byVersion[1].size(); ++t) {
    auto byPosition = [](const TileMesh& m) {
      std::map<std::array<float, 3>, std::array<float, 2>> out;
      for (std::size_t v = 0; v < m.vertexCount(); ++v)
        out[{m.positions[v * 3], m.positions[v * 3 + 1], m.positions[v * 3 + 2]}] = {m.texcoords[v * 2], m.texcoords[v * 2 + 1]};
      return out;
    };
    const auto a = byPosition(byVersion[1][t]), b = byPosition(byVersion[2][t]);
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(byVersion[1][t].triangleCount(), byVersion[2][t].triangleCount());
    for (const auto& [position, uv] : a) {
      const auto it = b.find(position);
      ASSERT_NE(it, b.end());
      EXPECT_NEAR(uv[0], it->second[0], 2e-4);  // 12-bit against 16-bit texture coordinates
      EXPECT_NEAR(uv[1], it->second[1], 2e-4);
    }
  }
}

TEST(TileReader, TruncatedTilesAreErrors) {
  const auto bytes = bakeOneTile();
  for (std::size_t n = 0; n < bytes.size(); n += 97) {
    const auto tile = decodeTile(std::span(bytes.data(), n));
    EXPECT_FALSE(tile.ok());
    EXPECT_TRUE(tile.errors.hasErrors());
  }
}

TEST(TileReader, FlippedBytesNeverCrash) {
  const auto original = bakeOneTile();
  std::uint64_t state = 12345;
  auto next = [&] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return state >> 33;
  };
  int rejected = 0;
  for (int trial = 0; trial < 300; ++trial) {
    auto bytes = original;
    for (int k = 0; k < 4; ++k) bytes[next() % bytes.size()] ^= static_cast<std::uint8_t>(1u << (next() % 8));
    const auto tile = decodeTile(bytes);
    if (!tile.ok()) {
      ++rejected;
      EXPECT_TRUE(tile.errors.hasErrors());
    } else {
      // Accepted damage (for example inside the PNG) must still give a consistent mesh.
      for (auto i : tile.value->indices) ASSERT_LT(i, tile.value->vertexCount());
    }
  }
  EXPECT_GT(rejected, 0);
}

TEST(TileReader, DamagedJsonIsAnError) {
  const auto bytes = bakeOneTile();
  const auto glb = parseGlb(bytes);
  ASSERT_TRUE(glb.ok());
  std::string json(glb.value->json);
  const std::vector<std::uint8_t> bin(glb.value->bin.begin(), glb.value->bin.end());
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"\"bufferView\":0", "\"bufferView\":9"},
           {"\"format_version\":" + std::to_string(bake::tileFormatVersion(bake::TileCodec::Draco)),
            "\"format_version\":99"},
           {"KHR_draco_mesh_compression\":{", "KHR_draco_mesh_compressionX\":{"},
           {"{", "["}}) {
    std::string bad = json;
    const auto at = bad.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    bad.replace(at, from.size(), to);
    const auto tile = decodeTile(composeGlb(bad, bin));
    EXPECT_FALSE(tile.ok()) << "accepted JSON with " << to;
  }
}

TEST(TileReader, TexcoordsArePlainAndOnTheTexelCentres) {
  // Format 2: TEXCOORD_0 is not in the Draco data but a plain UNSIGNED_SHORT normalised accessor
  // in Draco's point order. Each vertex must still sit on its own texel centre ((k + 0.5) / 23
  // for the 23 x 23 grid), every texel once, ordered like the positions (u east, v south).
  const auto bytes = bakeOneTile();
  const auto glb = parseGlb(bytes);
  ASSERT_TRUE(glb.ok());
  const std::string json(glb.value->json);
  const std::string dracoAttributes = "\"KHR_draco_mesh_compression\":{\"attributes\":{";
  const auto at = json.find(dracoAttributes);
  ASSERT_NE(at, std::string::npos);
  const std::string compressed = json.substr(at, json.find('}', at) - at);
  EXPECT_EQ(compressed.find("TEXCOORD_0"), std::string::npos) << compressed;
  EXPECT_NE(compressed.find("POSITION"), std::string::npos) << compressed;
  EXPECT_NE(json.find("\"componentType\":5123,\"count\":529,\"normalized\":true,\"type\":\"VEC2\""), std::string::npos);
  const auto decoded = decodeTile(bytes);
  ASSERT_TRUE(decoded.ok()) << decoded.errors.joinedErrors();
  const TileMesh tile = upright(*decoded.value);
  const std::size_t n = tile.vertexCount();
  ASSERT_EQ(tile.texcoords.size(), n * 2);
  std::vector<int> seen(23 * 23, 0);
  std::vector<std::array<int, 2>> texel(n);
  for (std::size_t v = 0; v < n; ++v) {
    const double tx = tile.texcoords[v * 2] * 23 - 0.5, ty = tile.texcoords[v * 2 + 1] * 23 - 0.5;
    const long ix = std::lround(tx), iy = std::lround(ty);
    EXPECT_NEAR(tx, static_cast<double>(ix), 1e-3);
    EXPECT_NEAR(ty, static_cast<double>(iy), 1e-3);
    ASSERT_TRUE(ix >= 0 && ix < 23 && iy >= 0 && iy < 23);
    ++seen[static_cast<std::size_t>(iy * 23 + ix)];
    texel[v] = {static_cast<int>(ix), static_cast<int>(iy)};
  }
  for (int count : seen) EXPECT_EQ(count, 1);
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = 0; b < n; ++b) {
      if (texel[a][1] == texel[b][1] && texel[a][0] < texel[b][0]) {
        EXPECT_LT(tile.positions[a * 3], tile.positions[b * 3]);  // east with u
      }
      if (texel[a][0] == texel[b][0] && texel[a][1] < texel[b][1]) {
        EXPECT_GT(tile.positions[a * 3 + 1], tile.positions[b * 3 + 1]);  // north against v
      }
    }
}
