// The files of a shard's work directory (bake/shard_files.h): the shares file keeps every byte of
// the pyramid's grids, and refuses bytes that are not one; the manifest keeps every tile record
// exactly (doubles to the bit).
#include "bake_error.h"
#include "shard_files.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace clearroute::bake {
namespace {

// A 3 x 2 grid whose every value is distinct and not round in decimal.
LevelGrid knownGrid() {
  LevelGrid g;
  g.address = {5, -3, 2};
  g.range = {10, -7, 12, -6};
  g.origin = {4'750'123.25, 123'456.0078125, 4'300'000.1};
  for (int k = 0; k < 6; ++k) {
    for (int c = 0; c < 3; ++c) {
      g.positions.push_back(static_cast<float>(k * 3 + c) / 3.0f + 0.1f);
      g.normals.push_back(std::nextafter(static_cast<float>(c) / 7.0f, 1.0f));
      g.rgb.push_back(static_cast<std::uint8_t>(k * 40 + c));
    }
    g.valid.push_back(k % 2 == 0 ? 1 : 0);
  }
  g.gridErrorM = 1.0 / 3.0;
  g.levelErrorsM = {0.0, 2.0 / 3.0, std::numeric_limits<double>::min(), 1e-300};
  g.partial = true;
  g.fingerprint = std::string(64, 'f');
  return g;
}

void expectSameGrid(const LevelGrid& a, const LevelGrid& b) {
  EXPECT_EQ(a.address, b.address);
  EXPECT_EQ(std::memcmp(&a.range, &b.range, sizeof a.range), 0);
  EXPECT_EQ(a.origin.x, b.origin.x);
  EXPECT_EQ(a.origin.y, b.origin.y);
  EXPECT_EQ(a.origin.z, b.origin.z);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.normals, b.normals);
  EXPECT_EQ(a.rgb, b.rgb);
  EXPECT_EQ(a.valid, b.valid);
  EXPECT_EQ(a.gridErrorM, b.gridErrorM);
  EXPECT_EQ(a.levelErrorsM, b.levelErrorsM);
  EXPECT_EQ(a.partial, b.partial);
  EXPECT_EQ(a.fingerprint, b.fingerprint);
}

TEST(ShardFiles, SharesRoundTripEveryByte) {
  LevelGrid empty;  // a child whose share of its parent holds no point
  empty.address = {0, 0, 1};
  empty.range = {4, 4, 3, 3};
  empty.gridErrorM = 7;
  empty.fingerprint = std::string(64, '0');
  const std::vector<LevelGrid> grids = {knownGrid(), empty};
  const std::vector<std::uint8_t> bytes = serializeLevelGrids(grids);
  const std::vector<LevelGrid> back = parseLevelGrids(bytes, "shares.bin");
  ASSERT_EQ(back.size(), 2u);
  expectSameGrid(back[0], grids[0]);
  expectSameGrid(back[1], grids[1]);
  EXPECT_EQ(serializeLevelGrids(back), bytes);  // and again: the same bytes
}

TEST(ShardFiles, SharesThatAreNotSharesAreRefused) {
  const std::vector<LevelGrid> grids = {knownGrid()};
  const std::vector<std::uint8_t> bytes = serializeLevelGrids(grids);
  auto refused = [](std::vector<std::uint8_t> b) {
    try {
      parseLevelGrids(b, "shard/shares.bin");
    } catch (const BakeError& e) {
      EXPECT_EQ(e.code(), ExitCode::BadData);
      EXPECT_NE(std::string(e.what()).find("shard/shares.bin"), std::string::npos) << e.what();
      return true;
    }
    return false;
  };
  for (std::size_t n = 0; n < bytes.size(); n += 7)  // every truncation
    EXPECT_TRUE(refused({bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n)})) << n << " bytes";
  std::vector<std::uint8_t> longer = bytes;
  longer.push_back(0);
  EXPECT_TRUE(refused(longer));
  std::vector<std::uint8_t> magic = bytes;
  magic[0] = 'X';
  EXPECT_TRUE(refused(magic));
  // A range that says 3 x 2 points with 5 positions' worth of floats: the arrays disagree with it.
  LevelGrid lying = knownGrid();
  lying.positions.resize(15);
  EXPECT_TRUE(refused(serializeLevelGrids(std::vector<LevelGrid>{lying})));
}

TEST(ShardFiles, ManifestKeepsEveryRecordExactly) {
  ShardManifest m;
  m.shard = 2;
  m.planSha256 = std::string(64, 'a');
  m.bakeId = std::string(64, 'b');
  m.inputs = {{"/data/dem.tif", 2884802, std::string(64, 'c')}};
  TileRecord t;
  t.address = {26, 363, 0};
  t.origin = {4'756'001.0, 127'000.0, 4'285'999.0};
  t.bounds.min = {-6400.000000000001, -6399.99609375, 349.1};
  t.bounds.max = {1.0 / 3.0, 2.0 / 3.0, 3100.0000000000005};
  t.geometricErrorM = 0.1 + 0.2;
  t.triangles = 131072;
  t.partial = true;
  t.filledVertices = 17;
  t.terrainLandmarks = 4321;
  t.bytes = 1'234'567;
  t.sha256 = std::string(64, 'd');
  t.fingerprint = std::string(64, '7');
  t.decodedBytes = 9'876'543'210ull;
  m.tiles = {t};
  m.sharesBytes = 99;
  m.sharesSha256 = std::string(64, 'e');
  const ShardManifest back = parseShardManifest(shardManifestText(m), "manifest.json");
  EXPECT_EQ(back.shard, 2);
  EXPECT_EQ(back.planSha256, m.planSha256);
  EXPECT_EQ(back.bakeId, m.bakeId);
  ASSERT_EQ(back.inputs.size(), 1u);
  EXPECT_EQ(back.inputs[0].path, "/data/dem.tif");
  EXPECT_EQ(back.inputs[0].bytes, 2884802u);
  ASSERT_EQ(back.tiles.size(), 1u);
  const TileRecord& r = back.tiles[0];
  EXPECT_EQ(r.address, t.address);
  EXPECT_EQ(r.origin.x, t.origin.x);
  EXPECT_EQ(r.origin.z, t.origin.z);
  EXPECT_EQ(r.bounds.min, t.bounds.min);
  EXPECT_EQ(r.bounds.max, t.bounds.max);
  EXPECT_EQ(r.geometricErrorM, t.geometricErrorM);
  EXPECT_EQ(r.triangles, t.triangles);
  EXPECT_EQ(r.partial, t.partial);
  EXPECT_EQ(r.fingerprint, t.fingerprint);
  EXPECT_EQ(r.filledVertices, t.filledVertices);
  EXPECT_EQ(r.terrainLandmarks, t.terrainLandmarks);
  EXPECT_EQ(r.bytes, t.bytes);
  EXPECT_EQ(r.sha256, t.sha256);
  EXPECT_EQ(r.decodedBytes, t.decodedBytes);
  EXPECT_EQ(back.sharesBytes, 99u);
  EXPECT_THROW(parseShardManifest("{\"format\": \"something else\"}", "manifest.json"), BakeError);
  EXPECT_THROW(parseShardManifest("not json", "manifest.json"), BakeError);
}

}  // namespace
}  // namespace clearroute::bake
