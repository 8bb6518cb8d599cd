// The tile reader on good and bad bytes: a baked tile decodes with the counts the bake wrote;
// truncated, bit-flipped and JSON-damaged tiles give errors, never a crash or an exception.
#include "bake.h"
#include "test_support.h"

#include <clearroute/glb.h>
#include <clearroute/tile.h>

#include <gtest/gtest.h>

#include <string>

using namespace clearroute;

namespace {

std::vector<std::uint8_t> bakeOneTile() {
  static std::vector<std::uint8_t> bytes;
  if (!bytes.empty()) return bytes;
  const auto dir = test::scratchDir("tile_reader");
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
           {"\"format_version\":1", "\"format_version\":99"},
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
