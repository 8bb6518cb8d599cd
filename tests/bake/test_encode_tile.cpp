// encode_tile: what viewers draw of a tile (schemas/tile-format.md, "What viewers draw"). The
// default scene holds the terrain and the roads, the roads lifted for display by a node
// translation of TileEncoding::roadDisplayLiftM; the landmarks are roots of a second scene; every
// node is in exactly one scene; and the runtime's reader still returns the exact road points and
// every landmark.
#include "encode_tile.h"

#include <clearroute/glb.h>
#include <clearroute/tile.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <set>
#include <string>
#include <vector>

using namespace clearroute;
using nlohmann::json;

namespace {

// One 50 m cell at 1200 m, two triangles, counter-clockwise seen from above (glTF: x east, y up,
// z = -north).
bake::TileGeometry oneCell() {
  bake::TileGeometry g;
  g.range = {0, 0, 1, 1};
  g.positionsGltf = {0, 1200, 0, 50, 1200, 0, 0, 1200, -50, 50, 1200, -50};
  g.normalsGltf = {0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0};
  g.texcoords = {0.25f, 0.75f, 0.75f, 0.75f, 0.25f, 0.25f, 0.75f, 0.25f};
  g.indices = {0, 1, 2, 1, 3, 2};
  return g;
}

bake::Quantization quantization() {
  bake::Quantization q;
  q.bits = 16;
  q.origin = {-1000, 0, -1000};
  q.rangeM = q.stepM * 65535;
  return q;
}

bake::TileOverlay overlay(bool landmarks) {
  bake::TileOverlay o;
  if (landmarks) {
    o.terrainLandmarks.push_back({7, {10.0f, 20.0f, 1200.0f}, {1, 0, 0, 0x80000000u}});
    o.roadLandmarks.push_back({8, {5.0f, 5.0f, 1200.0f}, RoadLandmarkKind::Junction, RoadClass::Primary, 11, 12, true});
    o.roadLandmarks.push_back(
        {9, {45.0f, 45.0f, 1200.0f}, RoadLandmarkKind::DeadEnd, RoadClass::Primary, 11, 13, true});
    o.landmarkLinks.push_back({0, 1});
  }
  // Heights that a lift applied to the points themselves would not give back exactly.
  o.roads.push_back(
      {11, RoadClass::Primary, 0, {{5.0f, 5.0f, 1200.1234f}, {25.0f, 25.0f, 1199.9876f}, {45.0f, 45.0f, 1200.3333f}}});
  o.roads.push_back({14, RoadClass::Service, 0, {{0.0f, 40.0f, 1200.0001f}, {50.0f, 40.0f, 1200.0002f}}});
  return o;
}

std::vector<std::uint8_t> encode(const bake::TileOverlay& o) {
  const std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G'};  // embedded as bytes; never decoded here
  return bake::encodeTile(oneCell(), png, quantization(), bake::TileEncoding{}, {{0, 0}, std::string(64, 'a'), 0}, o)
      .glb;
}

json tileJson(const std::vector<std::uint8_t>& glb) {
  const auto chunks = parseGlb(glb);
  EXPECT_TRUE(chunks.ok()) << chunks.errors.joinedErrors();
  return json::parse(chunks.value->json);
}

std::string meshName(const json& doc, std::size_t node) {
  return doc["meshes"][doc["nodes"][node]["mesh"].get<std::size_t>()]["name"];
}

}  // namespace

TEST(EncodeTile, ViewersDrawTerrainAndLiftedRoadsOnly) {
  const json doc = tileJson(encode(overlay(true)));
  ASSERT_EQ(doc["scene"], 0);
  ASSERT_EQ(doc["scenes"].size(), 2u);
  std::set<std::string> drawn, data;
  std::set<std::size_t> seen;
  for (std::size_t s = 0; s < 2; ++s)
    for (const auto& n : doc["scenes"][s]["nodes"]) {
      const auto node = n.get<std::size_t>();
      EXPECT_TRUE(seen.insert(node).second) << "node " << node << " in two scenes";
      (s == 0 ? drawn : data).insert(meshName(doc, node));
    }
  EXPECT_EQ(seen.size(), doc["nodes"].size());  // no node outside the scenes: nothing unused
  EXPECT_EQ(drawn, (std::set<std::string>{"terrain", "roads_primary", "roads_service"}));
  EXPECT_EQ(data, (std::set<std::string>{"terrain_landmarks", "road_landmarks", "landmark_links"}));
  EXPECT_EQ(doc["scenes"][1]["name"], "landmarks");
  const double lift = bake::TileEncoding{}.roadDisplayLiftM;
  EXPECT_EQ(lift, 2.0);
  for (std::size_t k = 0; k < doc["nodes"].size(); ++k) {
    const json& node = doc["nodes"][k];
    if (meshName(doc, k).rfind("roads_", 0) == 0)
      EXPECT_EQ(node["translation"], json::array({0.0, lift, 0.0})) << meshName(doc, k);
    else
      EXPECT_FALSE(node.contains("translation")) << meshName(doc, k);
  }
}

TEST(EncodeTile, TheReaderGetsTheExactRoadPointsAndEveryLandmark) {
  const bake::TileOverlay in = overlay(true);
  const auto tile = decodeTile(encode(in));
  ASSERT_TRUE(tile.ok()) << tile.errors.joinedErrors();
  EXPECT_EQ(tile.value->formatVersion, kTileFormatVersion);
  ASSERT_EQ(tile.value->roads.size(), in.roads.size());
  for (std::size_t r = 0; r < in.roads.size(); ++r) {
    EXPECT_EQ(tile.value->roads[r].wayId, in.roads[r].wayId);
    EXPECT_EQ(tile.value->roads[r].points,
              in.roads[r].points);  // bit-identical: the lift is the node's, not the data's
  }
  ASSERT_EQ(tile.value->terrainLandmarks.size(), 1u);
  EXPECT_EQ(tile.value->terrainLandmarks[0].id, 7u);
  EXPECT_EQ(tile.value->terrainLandmarks[0].position, in.terrainLandmarks[0].position);
  EXPECT_EQ(tile.value->terrainLandmarks[0].viewMask, in.terrainLandmarks[0].viewMask);
  ASSERT_EQ(tile.value->roadLandmarks.size(), 2u);
  EXPECT_EQ(tile.value->roadLandmarks[1].osmNodeId, 13);
  ASSERT_EQ(tile.value->landmarkLinks.size(), 1u);
}

TEST(EncodeTile, WithoutLandmarksThereIsOneScene) {
  const json doc = tileJson(encode(overlay(false)));
  ASSERT_EQ(doc["scenes"].size(), 1u);
  EXPECT_EQ(doc["scenes"][0]["nodes"].size(), doc["nodes"].size());
}
