// Real data: the Andorra bake with --codec meshopt (ctest fixture `andorra_meshopt_bake`) against
// the Draco bake of the same inputs (fixture `andorra_bake`):
//  - every tile of every level decodes to the Draco tile's positions, to the bit (so the heights
//    are the same, within the lattice step a fortiori, and border vertices stay the same ECEF
//    points in both neighbours, which andorra_tiles checks on the Draco bake), the same texture
//    coordinates, the same triangles in the same order (the meshopt codec may rotate a
//    triangle's indices, never its winding), normals within 2e-3 (both 12-bit octahedral), and
//    the same landmarks and roads (meshopt-coded too);
//  - the runtime's TileStream (a small budget, so evicted tiles' buffers are recycled) gives
//    every level-0 vertex the same ENU height from both bakes.
#include "test_support.h"
#include "tile_compare.h"

#include <clearroute/fetch.h>
#include <clearroute/tile.h>
#include <clearroute/tile_cache.h>
#include <clearroute/tileset.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

using namespace clearroute;

namespace {

std::filesystem::path bakeDir(const char* variable, const char* name) {
  const char* d = std::getenv(variable);
  return d ? std::filesystem::path(d) : std::filesystem::path(CLEARROUTE_TEST_SCRATCH) / name;
}

std::filesystem::path dracoDir() {
  return bakeDir("CLEARROUTE_ANDORRA_OUT", "andorra");
}
std::filesystem::path meshoptDir() {
  return bakeDir("CLEARROUTE_ANDORRA_MESHOPT_OUT", "andorra_meshopt");
}

TilesetInfo tilesetOf(const std::filesystem::path& dir) {
  auto t = parseTileset(test::readText(dir / "tileset.json"));
  if (!t.ok()) throw std::runtime_error(dir.string() + ": " + t.errors.joinedErrors());
  return *t.value;
}

}  // namespace

TEST(CodecAndorra, MeshoptTilesDecodeToTheDracoGeometry) {
  const TilesetInfo draco = tilesetOf(dracoDir()), meshopt = tilesetOf(meshoptDir());
  EXPECT_EQ(draco.formatVersion, 4);
  EXPECT_EQ(meshopt.formatVersion, 5);
  std::vector<TilesetTile> all = draco.tiles;
  all.insert(all.end(), draco.coarseTiles.begin(), draco.coarseTiles.end());
  ASSERT_EQ(all.size(), meshopt.tiles.size() + meshopt.coarseTiles.size());
  TileDecodeWorkspace workspace;
  std::size_t vertices = 0;
  for (const auto& t : all) {
    const auto a = decodeTile(test::readBytes(dracoDir() / t.uri));
    auto b = decodeTile(test::readBytes(meshoptDir() / t.uri), workspace);
    ASSERT_TRUE(a.ok()) << t.uri << ": " << a.errors.joinedErrors();
    ASSERT_TRUE(b.ok()) << t.uri << ": " << b.errors.joinedErrors();
    const TileMesh& d = *a.value;
    const TileMesh& m = *b.value;
    ASSERT_EQ(m.formatVersion, 5);
    ASSERT_EQ(m.address, d.address);
    ASSERT_EQ(m.positions, d.positions) << t.uri;
    ASSERT_EQ(m.texcoords, d.texcoords) << t.uri;
    ASSERT_EQ(m.indices.size(), d.indices.size()) << t.uri;
    for (std::size_t k = 0; k < d.indices.size(); k += 3)
      ASSERT_TRUE(test::sameTriangle(&m.indices[k], &d.indices[k])) << t.uri << " triangle " << k / 3;
    float worst = 0;
    for (std::size_t k = 0; k < d.normals.size(); ++k) worst = std::max(worst, std::abs(m.normals[k] - d.normals[k]));
    EXPECT_LE(worst, 2e-3f) << t.uri;
    test::expectSameOverlay(m, d);
    EXPECT_EQ(m.texturePng, d.texturePng);
    vertices += m.vertexCount();
    workspace.recycle(std::move(*b.value));
  }
  EXPECT_GT(vertices, 3'500'000u);
}

TEST(CodecAndorra, TheStreamGivesTheSameHeights) {
  TileCacheOptions options;
  options.synchronous = true;
  options.budgetBytes = std::size_t{12} << 20;  // about 3 tiles: most loads decode into recycled buffers
  auto draco = TileStream::open(makeFetcher(dracoDir().string()), options);
  auto meshopt = TileStream::open(makeFetcher(meshoptDir().string()), options);
  ASSERT_TRUE(draco.ok() && meshopt.ok());
  std::size_t compared = 0;
  for (const auto& t : (*draco.value)->tileset().tiles) {
    const TileAddress one[] = {t.address};
    const auto a = (*draco.value)->acquire(one);
    const auto b = (*meshopt.value)->acquire(one);
    ASSERT_EQ(a.tiles.size(), 1u) << a.errors.joinedErrors();
    ASSERT_EQ(b.tiles.size(), 1u) << b.errors.joinedErrors();
    const TileMesh& d = *a.tiles[0];
    const TileMesh& m = *b.tiles[0];
    ASSERT_EQ(m.vertexCount(), d.vertexCount());
    for (std::size_t v = 0; v < d.vertexCount(); ++v)
      ASSERT_EQ(m.positions[v * 3 + 2], d.positions[v * 3 + 2]) << tileName(t.address);
    compared += d.vertexCount();
  }
  EXPECT_GT(compared, 3'500'000u);
  EXPECT_GT((*meshopt.value)->stats().evictions, 50u);
}
