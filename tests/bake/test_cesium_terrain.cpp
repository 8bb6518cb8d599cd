// The cesium-terrain layout's kernels on cases with known answers: quadtree addressing (against
// CesiumJS's GeographicTilingScheme convention), subtree availability bits, clipping a known
// triangle against a rectangle, edge lists, a re-cut mesh's coverage, and the subtree bytes.
#include "cut_terrain.h"
#include "geographic_quadtree.h"
#include "write_cesium_terrain.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstring>

namespace clearroute::bake {
namespace {

TEST(GeographicQuadtree, RectanglesAndCesiumAddresses) {
  const LonLatRect r0 = tileRectangle({0, 0, 0, 0});
  EXPECT_EQ(r0.west, -180.0);
  EXPECT_EQ(r0.east, 0.0);
  EXPECT_EQ(r0.south, -90.0);
  EXPECT_EQ(r0.north, 90.0);
  // Level 2 of root 1: 45-degree tiles from lon 0; implicit y counts north, Cesium's y south.
  const GeoTile t{1, 2, 1, 3};
  const LonLatRect r = tileRectangle(t);
  EXPECT_EQ(r.west, 45.0);
  EXPECT_EQ(r.east, 90.0);
  EXPECT_EQ(r.south, 45.0);
  EXPECT_EQ(r.north, 90.0);
  EXPECT_EQ(cesiumTileXY(t), (std::array<int, 2>{5, 0}));
  EXPECT_EQ(cesiumTileXY({0, 0, 0, 0}), (std::array<int, 2>{0, 0}));
  EXPECT_EQ(cesiumTileXY({1, 0, 0, 0}), (std::array<int, 2>{1, 0}));
  // Andorra la Vella (1.5218 E, 42.5063 N) at level 11: 180 / 2048 degrees per tile.
  const GeoTile a = tileAt(11, 1.5218, 42.5063);
  EXPECT_EQ(a.root, 1);
  EXPECT_EQ(a.x, 17);                          // floor(1.5218 / 0.087890625)
  EXPECT_EQ(a.y, 1507);                        // floor(132.5063 / 0.087890625)
  EXPECT_EQ(tileAt(11, 180.0, 90.0).x, 2047);  // the world's east and north edges stay inside
  EXPECT_EQ(tileAt(3, -0.0001, 0).root, 0);
  EXPECT_EQ(parentTile(a), (GeoTile{1, 10, 8, 753}));
  EXPECT_EQ(childTile({1, 1, 1, 0}, 3), (GeoTile{1, 2, 3, 1}));
  EXPECT_TRUE(isAncestorOrSelf({1, 0, 0, 0}, a));
  EXPECT_FALSE(isAncestorOrSelf({0, 0, 0, 0}, a));
  EXPECT_EQ(levelForTileHeight(12800.0), 11);  // 9.77 km tiles for 256 cells of 50 m
}

TEST(GeographicQuadtree, SubtreeBits) {
  EXPECT_EQ(mortonIndex(0, 0), 0u);
  EXPECT_EQ(mortonIndex(1, 0), 1u);
  EXPECT_EQ(mortonIndex(0, 1), 2u);
  EXPECT_EQ(mortonIndex(3, 5), 0b100111u);  // x = 011, y = 101 interleaved y2 x2 y1 x1 y0 x0
  EXPECT_EQ(quadtreeTileCount(3), 21u);
  const GeoTile root{1, 6, 2, 3};
  EXPECT_EQ(subtreeTileBit(root, root), 0u);
  EXPECT_EQ(subtreeTileBit(root, {1, 7, 5, 6}), 1u + 1u);  // local (1, 0) of level 1
  EXPECT_EQ(subtreeTileBit(root, {1, 8, 8 + 3, 12 + 1}), 5u + mortonIndex(3, 1));
  EXPECT_EQ(childSubtreeBit(root, {1, 12, 2 * 64 + 7, 3 * 64 + 9}), mortonIndex(7, 9));
  EXPECT_EQ(subtreeLevelsFor(12), 6);
}

TEST(CutTerrain, ClipsAKnownTriangle) {
  // A right triangle (0,0) (4,0) (0,4), height = 10 * lon + lat, against [1, 3] x [1, 2]: the
  // rectangle minus its corner above the hypotenuse lon + lat = 4: a pentagon.
  const GeoPoint a{0, 0, 0}, b{4, 0, 40}, c{0, 4, 4};
  std::array<GeoPoint, 9> out;
  const int n = clipTriangleToRectangle(a, b, c, {1, 1, 3, 2}, out);
  ASSERT_EQ(n, 5);
  double area = 0;
  for (int k = 0; k < n; ++k) {
    const GeoPoint& p = out[k];
    const GeoPoint& q = out[(k + 1) % n];
    area += p.lonDeg * q.latDeg - q.lonDeg * p.latDeg;
    EXPECT_NEAR(p.heightM, 10 * p.lonDeg + p.latDeg, 1e-12);  // heights stay on the plane
    EXPECT_TRUE(p.lonDeg >= 1 && p.lonDeg <= 3 && p.latDeg >= 1 && p.latDeg <= 2);
  }
  EXPECT_NEAR(0.5 * area, 2.0 - 0.5, 1e-12);  // 2 x 1 minus the corner triangle (2,2) (3,1) (3,2)
  // Disjoint and containing cases.
  EXPECT_EQ(clipTriangleToRectangle(a, b, c, {5, 5, 6, 6}, out), 0);
  EXPECT_EQ(clipTriangleToRectangle(a, b, c, {-1, -1, 9, 9}, out), 3);
}

TEST(CutTerrain, CutPointsDoNotDependOnDirection) {
  const GeoPoint p{0.1, 0.2, 100.3}, q{0.7, 0.9, 250.1};
  std::array<GeoPoint, 9> one, two;
  // The same edge in two triangles, walked in opposite directions, cut by lon = 0.4.
  const int n1 = clipTriangleToRectangle(p, q, {0.1, 0.9, 0}, {0.4, 0, 1, 1}, one);
  const int n2 = clipTriangleToRectangle(q, p, {0.7, 0.2, 0}, {0.4, 0, 1, 1}, two);
  auto onEdge = [&](const std::array<GeoPoint, 9>& poly, int n) {
    for (int k = 0; k < n; ++k)
      if (poly[k].lonDeg == 0.4 && poly[k].latDeg > 0.2 && poly[k].latDeg < 0.9 &&
          std::abs((poly[k].latDeg - 0.2) / (poly[k].lonDeg - 0.1) - 0.7 / 0.6) < 1e-9)
        return poly[k];
    return GeoPoint{};
  };
  const GeoPoint c1 = onEdge(one, n1), c2 = onEdge(two, n2);
  EXPECT_EQ(c1.lonDeg, 0.4);
  EXPECT_EQ(c1.latDeg, c2.latDeg);  // to the bit
  EXPECT_EQ(c1.heightM, c2.heightM);
}

TEST(CutTerrain, EdgeListsInCesiumOrder) {
  // A 3 x 3 grid of points over [0, 2] x [0, 2], row-major from the south-west.
  std::vector<GeoPoint> pts;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) pts.push_back({double(i), double(j), 0});
  const auto e = edgeVertices(pts, {0, 0, 2, 2});
  EXPECT_EQ(e[0], (std::vector<std::uint32_t>{0, 3, 6}));  // west, south to north
  EXPECT_EQ(e[1], (std::vector<std::uint32_t>{2, 1, 0}));  // south, east to west
  EXPECT_EQ(e[2], (std::vector<std::uint32_t>{8, 5, 2}));  // east, north to south
  EXPECT_EQ(e[3], (std::vector<std::uint32_t>{6, 7, 8}));  // north, west to east
}

TEST(CutTerrain, RecutMeshCoversAndWelds) {
  // Two triangles over the unit square (heights on a plane) cut to its south-west quarter: the
  // diagonal meets the quarter's north-east corner, which both triangles cut: welded, 4 points
  // and 2 triangles that cover the quarter wholly.
  GeoMesh m;
  m.points = {{0, 0, 0}, {1, 0, 10}, {1, 1, 20}, {0, 1, 10}};
  m.indices = {0, 1, 2, 0, 2, 3};
  m.bounds = {0, 0, 1, 1};
  const std::vector<GeoMesh> meshes{m};
  const TerrainSurface s = cutTerrainTile(meshes, {0, 0, 0.5, 0.5});
  EXPECT_TRUE(coversRectangle(s));
  EXPECT_EQ(s.points.size(), 4u);
  EXPECT_EQ(s.indices.size(), 6u);
  for (const GeoPoint& p : s.points) EXPECT_NEAR(p.heightM, 10 * p.lonDeg + 10 * p.latDeg, 1e-12);
  EXPECT_EQ(s.edges[0].size(), 2u);
  const TerrainSurface half = cutTerrainTile(meshes, {0.5, 0.5, 1.5, 1.5});
  EXPECT_NEAR(half.coveredFraction, 0.25, 1e-12);
  EXPECT_FALSE(coversRectangle(half));
}

TEST(WriteCesiumTerrain, SubtreeBytes) {
  TerrainSurface s;
  s.points = {{1, 42, 100}, {2, 42, 200}, {1, 43, 300}};
  std::map<GeoTile, TerrainTileMetadata> tiles;
  const GeoTile root{1, 0, 0, 0}, child{1, 1, 0, 1}, deep{1, 2, 0, 2};
  tiles[root] = terrainTileMetadata(s, 5);
  tiles[child] = terrainTileMetadata(s, 2);
  tiles[deep] = terrainTileMetadata(s, 1);
  EXPECT_EQ(tiles[root].minimumHeightM, 100);
  EXPECT_EQ(tiles[root].maximumHeightM, 300);
  const std::vector<std::uint8_t> b = makeSubtree(root, 2, tiles);  // levels 0-1; level 2 is a child subtree
  std::uint32_t magic = 0, version = 0;
  std::uint64_t jsonBytes = 0, binBytes = 0;
  std::memcpy(&magic, b.data(), 4);
  std::memcpy(&version, b.data() + 4, 4);
  std::memcpy(&jsonBytes, b.data() + 8, 8);
  std::memcpy(&binBytes, b.data() + 16, 8);
  EXPECT_EQ(magic, 0x74627573u);
  EXPECT_EQ(version, 1u);
  EXPECT_EQ(jsonBytes % 8, 0u);
  ASSERT_EQ(b.size(), 24 + jsonBytes + binBytes);
  const auto doc = nlohmann::json::parse(std::string(b.begin() + 24, b.begin() + 24 + static_cast<long>(jsonBytes)));
  EXPECT_EQ(doc["tileAvailability"]["availableCount"], 2);
  EXPECT_EQ(doc["childSubtreeAvailability"]["availableCount"], 1);
  EXPECT_EQ(doc["propertyTables"][0]["count"], 2);
  const std::uint8_t* bin = b.data() + 24 + jsonBytes;
  auto viewByte = [&](int view) { return bin[doc["bufferViews"][view]["byteOffset"].get<std::size_t>()]; };
  // Tile bits: the root (bit 0) and level-1 (x 0, y 1): bit 1 + morton(0, 1) = 3.
  EXPECT_EQ(viewByte(doc["tileAvailability"]["bitstream"]), 0b1001);
  // Child subtree bits at level 2, (0, 2): morton 8.
  const auto& cv = doc["bufferViews"][doc["childSubtreeAvailability"]["bitstream"].get<int>()];
  EXPECT_EQ(bin[cv["byteOffset"].get<std::size_t>() + 1], 0b1);
  // Geometric errors in bit order: root 5, child 2.
  const auto& ev = doc["bufferViews"][doc["propertyTables"][0]["properties"]["geometricError"]["values"].get<int>()];
  double e[2];
  std::memcpy(e, bin + ev["byteOffset"].get<std::size_t>(), 16);
  EXPECT_EQ(e[0], 5);
  EXPECT_EQ(e[1], 2);
}

}  // namespace
}  // namespace clearroute::bake
