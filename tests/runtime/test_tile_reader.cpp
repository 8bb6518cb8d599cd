// The tile reader on good and bad bytes: a baked tile decodes with the counts the bake wrote;
// format 1 to 3 fixture tiles still decode; truncated, bit-flipped and JSON-damaged tiles give
// errors, never a crash or an exception; crafted tiles with non-finite, huge or out-of-box
// positions, normals, texture coordinates and landmarks are refused (tile.h's guarantee that
// decoded positions are finite and bounded).
#include "bake.h"
#include "encode_tile.h"
#include "test_support.h"
#include "tile_builder.h"

#include <clearroute/glb.h>
#include <clearroute/tile.h>
#include <clearroute/tileset.h>

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <map>
#include <set>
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

// tileKey tells apart every address the readers accept: each level, the coordinate range's ends
// and zero, negative coordinates (a key made of 4 level bits above 30-bit coordinates used to put
// levels 8 and 24 on one key).
TEST(TileKey, DistinctForEveryAcceptedAddress) {
  const int m = clearroute::kMaxTileCoordinate;
  const std::vector<int> coordinates = {-m, -m + 1, -1, 0, 1, m - 2, m - 1};
  std::set<std::uint64_t> keys;
  std::size_t addresses = 0;
  for (int level = 0; level <= clearroute::kMaxTileLevel; ++level)
    for (const int x : coordinates)
      for (const int y : coordinates) {
        keys.insert(clearroute::tileKey({x, y, level}));
        ++addresses;
      }
  EXPECT_EQ(keys.size(), addresses);
  EXPECT_NE(clearroute::tileKey({3, 5, 8}), clearroute::tileKey({3, 5, 24}));
  EXPECT_NE(clearroute::tileKey({-1, 0, 0}), clearroute::tileKey({m - 1, 0, 0}));
}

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

TEST(TileReader, ReadsFormatOneToThreeTiles) {
  // Fixture tilesets baked by the format 1, 2 and 3 bakes from one DEM and road file
  // (tests/data/README.md): the reader still reads them, in the tileset's ENU frame, and all
  // give the same geometry (format 2 changed only where TEXCOORD_0 is stored, format 3 only the
  // scenes and nodes viewers draw).
  std::map<int, std::vector<TileMesh>> byVersion;
  for (const int version : {1, 2, 3}) {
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
  ASSERT_EQ(byVersion[2].size(), byVersion[3].size());
  for (std::size_t t = 0; t < byVersion[2].size(); ++t) {
    EXPECT_EQ(byVersion[2][t].positions, byVersion[3][t].positions);
    EXPECT_EQ(byVersion[2][t].texcoords, byVersion[3][t].texcoords);
    EXPECT_EQ(byVersion[2][t].indices, byVersion[3][t].indices);
  }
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
           {"{", "["},
           // Numbers of the wrong type or range: checked before any cast (no undefined behaviour).
           {"\"componentType\":5123,\"count\":529", "\"componentType\":5123,\"count\":1e300"},
           {"\"componentType\":5123,\"count\":529", "\"componentType\":5123,\"count\":-529"},
           {"\"componentType\":5123,\"count\":529", "\"componentType\":5123.0,\"count\":529"},
           {"\"format_version\":" + std::to_string(bake::tileFormatVersion(bake::TileCodec::Draco)), "\"format_version\":2.5"},
           {"\"bufferView\":0", "\"bufferView\":1e30"},
           {"\"tile\":[29,367]", "\"tile\":[1e99,367]"}}) {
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

namespace {

// A box around a crafted tile's positions: centre and half-axes along ENU (metres).
TileBox boxAround(const test::CraftedTile& t) {
  std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (std::size_t v = 0; v + 2 < t.positions.size(); v += 3)
    for (std::size_t k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], static_cast<double>(t.positions[v + k]));
      hi[k] = std::max(hi[k], static_cast<double>(t.positions[v + k]));
    }
  return {(lo[0] + hi[0]) / 2,
          (lo[1] + hi[1]) / 2,
          (lo[2] + hi[2]) / 2,
          (hi[0] - lo[0]) / 2,
          0,
          0,
          0,
          (hi[1] - lo[1]) / 2,
          0,
          0,
          0,
          (hi[2] - lo[2]) / 2};
}

std::string decodeError(const test::CraftedTile& t, const std::optional<TileBox>& box = std::nullopt) {
  const auto r = decodeTile(test::craftTileGlb(t), box ? std::optional(TileBoxInFrame{*box, {}}) : std::nullopt);
  return r.ok() ? std::string() : r.errors.joinedErrors();
}

}  // namespace

TEST(TileReader, CraftedTileDecodesExactly) {
  const auto t = test::flatGridTile(5, 10.0, 1000.0, -2000.0, 850.0);
  const auto r = decodeTile(test::craftTileGlb(t), TileBoxInFrame{boxAround(t), {}});
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  EXPECT_EQ(r.value->positions, t.positions);  // raw floats: bit-exact
  EXPECT_EQ(r.value->normals, t.normals);
  EXPECT_EQ(r.value->indices, t.indices);
}

TEST(TileReader, NonFiniteAndHugePositionsAreRefused) {
  // One vertex with NaN, +-inf or +-1e30 in one coordinate: each is an error naming the vertex,
  // with or without the tile's box (the drive's rasteriser would otherwise cast ceil(inf) to int).
  const auto good = test::flatGridTile(5, 10.0, 0.0, 0.0, 1000.0);
  const TileBox box = boxAround(good);
  for (const float bad : {std::nanf(""), INFINITY, -INFINITY, 1e30f, -1e30f, 2e7f})
    for (std::size_t k = 0; k < 3; ++k) {
      auto t = good;
      t.positions[7 * 3 + k] = bad;
      for (const bool withBox : {false, true}) {
        const std::string e = decodeError(t, withBox ? std::optional<TileBox>(box) : std::nullopt);
        EXPECT_NE(e.find("vertex 7"), std::string::npos) << bad << " axis " << k << " box " << withBox << ": " << e;
        if (!std::isfinite(bad)) {
          EXPECT_NE(e.find("not finite"), std::string::npos) << e;
        }
      }
    }
}

TEST(TileReader, PositionsOutsideTheTileBoxAreRefused) {
  const auto good = test::flatGridTile(5, 10.0, 500.0, 700.0, 1200.0);
  const TileBox box = boxAround(good);
  EXPECT_EQ(decodeError(good, box), "");
  auto t = good;
  t.positions[12 * 3 + 2] += 0.5f;  // within the 1 m margin (the box's rounding)
  EXPECT_EQ(decodeError(t, box), "");
  t.positions[12 * 3 + 2] += 5.0f;  // 5.5 m above the box
  EXPECT_NE(decodeError(t, box).find("outside the tile's bounding box"), std::string::npos) << decodeError(t, box);
  EXPECT_EQ(decodeError(t), "") << "without a box only plausibility is checked";
  t = good;
  t.positions[0] -= 100.0f;  // 100 m west of the box
  EXPECT_NE(decodeError(t, box).find("vertex 0"), std::string::npos);
}

TEST(TileReader, NonFiniteNormalsTexcoordsAndLandmarksAreRefused) {
  const auto good = test::flatGridTile(4, 10.0, 0.0, 0.0, 100.0);
  const TileBox box = boxAround(good);
  auto t = good;
  t.normals[5] = std::nanf("");
  EXPECT_NE(decodeError(t, box).find("NORMAL"), std::string::npos) << decodeError(t, box);
  t = good;
  t.formatVersion = 1;  // TEXCOORD_0 inside the Draco data, as raw floats
  EXPECT_EQ(decodeError(t, box), "");
  t.texcoords[3] = INFINITY;
  EXPECT_NE(decodeError(t, box).find("TEXCOORD_0"), std::string::npos) << decodeError(t, box);

  t = good;
  t.terrainLandmarks = {{5.0f, 5.0f, 100.0f}};
  EXPECT_EQ(decodeError(t, box), "");
  t.terrainLandmarks = {{5.0f, 5.0f, std::nanf("")}};
  EXPECT_NE(decodeError(t).find("terrain landmark"), std::string::npos) << decodeError(t);
  t.terrainLandmarks = {{5.0f, 500.0f, 100.0f}};  // inside the 1 km overlay margin
  EXPECT_EQ(decodeError(t, box), "");
  t.terrainLandmarks = {{5.0f, 2500.0f, 100.0f}};  // 2.5 km away from a 30 m tile
  EXPECT_NE(decodeError(t, box).find("outside the tile's bounding box"), std::string::npos) << decodeError(t, box);
  t.terrainLandmarks = {{1e30f, 0.0f, 0.0f}};
  EXPECT_NE(decodeError(t).find("terrain landmark"), std::string::npos);
}

TEST(TileReader, UnquantisedAttributesMustBeFloats) {
  // Found by the tile reader's fuzzer: a POSITION attribute of another Draco type (there DT_BOOL,
  // whose conversion to float is undefined behaviour for bytes other than 0 and 1).
  auto t = test::flatGridTile(4, 10.0, 0.0, 0.0, 100.0);
  t.positionsAsBytes = true;
  EXPECT_NE(decodeError(t).find("POSITION values are neither quantised nor 32-bit floats"), std::string::npos)
      << decodeError(t);
  const auto found = test::readBytes(std::filesystem::path(CLEARROUTE_FUZZ_DIR) / "regressions" / "tile_reader" /
                                     "draco_bool_position.glb");
  ASSERT_FALSE(found.empty());
  const auto r = decodeTile(found);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.errors.joinedErrors().find("neither quantised nor 32-bit floats"), std::string::npos)
      << r.errors.joinedErrors();
}

TEST(TileReader, BakedTilesDecodeWithinTheirBoxes) {
  // The bake's boxes are the decoded positions' boxes: every baked tile passes with its box,
  // here the box of its ECEF offsets placed by a translation to its lattice origin.
  const auto bytes = bakeOneTile();
  const auto tile = decodeTile(bytes);
  ASSERT_TRUE(tile.ok());
  std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (std::size_t v = 0; v < tile.value->vertexCount(); ++v)
    for (std::size_t k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], static_cast<double>(tile.value->positions[v * 3 + k]));
      hi[k] = std::max(hi[k], static_cast<double>(tile.value->positions[v * 3 + k]));
    }
  const TileBox box = {(lo[0] + hi[0]) / 2,
                       (lo[1] + hi[1]) / 2,
                       (lo[2] + hi[2]) / 2,
                       (hi[0] - lo[0]) / 2,
                       0,
                       0,
                       0,
                       (hi[1] - lo[1]) / 2,
                       0,
                       0,
                       0,
                       (hi[2] - lo[2]) / 2};
  const Ecef o = tile.value->frame.ecefOrigin;
  const std::array<double, 16> toEcef = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, o.x, o.y, o.z, 1};
  EXPECT_TRUE(decodeTile(bytes, TileBoxInFrame{box, toEcef}).ok());
  TileBox shifted = box;
  shifted[2] += 10;  // the box 10 m too far along ECEF z: the vertices nearest it lie outside
  EXPECT_FALSE(decodeTile(bytes, TileBoxInFrame{shifted, toEcef}).ok());
}
