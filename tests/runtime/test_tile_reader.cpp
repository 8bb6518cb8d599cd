// The tile reader on good and bad bytes: a baked tile decodes with the counts the bake wrote;
// truncated, bit-flipped and JSON-damaged tiles give errors, never a crash or an exception; crafted
// tiles with non-finite, huge or out-of-box positions, normals, texture coordinates and landmarks
// are refused (tile.h's guarantee that decoded positions are finite and bounded).
#include "bake.h"
#include "test_support.h"
#include "tile_builder.h"

#include <clearroute/glb.h>
#include <clearroute/tile.h>

#include <gtest/gtest.h>

#include <array>
#include <cmath>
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
  s.tileCells = 64;
  s.progressBar = false;
  bake::runBake(s);
  bytes = test::readBytes(dir / "out" / "tiles" / "0_0.glb");
  return bytes;
}

}  // namespace

TEST(TileReader, DecodesABakedTile) {
  const auto bytes = bakeOneTile();
  const auto tile = decodeTile(bytes);
  ASSERT_TRUE(tile.ok()) << tile.errors.joinedErrors();
  // 40 pixels of 30 m: the 50 m grid has 23 x 23 vertices in one tile.
  EXPECT_EQ(tile.value->vertexCount(), 23u * 23u);
  EXPECT_EQ(tile.value->triangleCount(), 22u * 22u * 2u);
  EXPECT_EQ(tile.value->address, (TileAddress{0, 0}));
  EXPECT_EQ(tile.value->formatVersion, kTileFormatVersion);
  EXPECT_EQ(tile.value->bakeId.size(), 64u);
  ASSERT_GT(tile.value->texturePng.size(), 8u);
  EXPECT_EQ(tile.value->texturePng[1], 'P');  // PNG signature
  for (std::size_t v = 0; v < tile.value->vertexCount(); ++v) {
    const float* n = &tile.value->normals[v * 3];
    EXPECT_GT(n[2], 0.9f);  // gentle slopes: normals point up in ENU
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
           {"\"format_version\":" + std::to_string(kTileFormatVersion), "\"format_version\":99"},
           {"KHR_draco_mesh_compression\":{", "KHR_draco_mesh_compressionX\":{"},
           {"{", "["},
           // Numbers of the wrong type or range: checked before any cast (no undefined behaviour).
           {"\"componentType\":5123,\"count\":529", "\"componentType\":5123,\"count\":1e300"},
           {"\"componentType\":5123,\"count\":529", "\"componentType\":5123,\"count\":-529"},
           {"\"componentType\":5123,\"count\":529", "\"componentType\":5123.0,\"count\":529"},
           {"\"format_version\":" + std::to_string(kTileFormatVersion), "\"format_version\":2.5"},
           {"\"bufferView\":0", "\"bufferView\":1e30"},
           {"\"tile\":[0,0]", "\"tile\":[1e99,0]"}}) {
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
  const auto tile = decodeTile(bytes);
  ASSERT_TRUE(tile.ok()) << tile.errors.joinedErrors();
  const std::size_t n = tile.value->vertexCount();
  ASSERT_EQ(tile.value->texcoords.size(), n * 2);
  std::vector<int> seen(23 * 23, 0);
  std::vector<std::array<int, 2>> texel(n);
  for (std::size_t v = 0; v < n; ++v) {
    const double tx = tile.value->texcoords[v * 2] * 23 - 0.5, ty = tile.value->texcoords[v * 2 + 1] * 23 - 0.5;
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
        EXPECT_LT(tile.value->positions[a * 3], tile.value->positions[b * 3]);  // east with u
      }
      if (texel[a][0] == texel[b][0] && texel[a][1] < texel[b][1]) {
        EXPECT_GT(tile.value->positions[a * 3 + 1], tile.value->positions[b * 3 + 1]);  // north against v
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
  const auto r = decodeTile(test::craftTileGlb(t), box);
  return r.ok() ? std::string() : r.errors.joinedErrors();
}

}  // namespace

TEST(TileReader, CraftedTileDecodesExactly) {
  const auto t = test::flatGridTile(5, 10.0, 1000.0, -2000.0, 850.0);
  const auto r = decodeTile(test::craftTileGlb(t), boxAround(t));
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
  // The bake's boxes are the decoded positions' boxes: every baked tile passes with its box.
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
  EXPECT_TRUE(decodeTile(bytes, box).ok());
  TileBox shifted = box;
  shifted[2] += 10;  // the box 10 m too high: the lowest vertices lie 10 m below it
  EXPECT_FALSE(decodeTile(bytes, shifted).ok());
}
