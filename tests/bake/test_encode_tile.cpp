// encode_tile: what viewers draw of a tile (schemas/tile-format.md, "What viewers draw"). The
// default scene holds the terrain and the roads, the roads lifted for display by a node
// translation of TileEncoding::roadDisplayLiftM; the landmarks are roots of a second scene; every
// node is in exactly one scene; and the runtime's reader still returns the exact road points and
// every landmark.
#include "encode_tile.h"
#include "plan_grid.h"

#include <clearroute/glb.h>
#include <clearroute/tile.h>

#include <draco/compression/decode.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

using namespace clearroute;
using nlohmann::json;

namespace {

// The tile's frame: a lattice at whole metres near Andorra, the step of level 0.
bake::TileLattice lattice() {
  const LocalFrame enu(Geodetic{42.5, 1.5, 0});
  const Ecef o = enu.toEcef({0, 0, 0});
  bake::TileLattice l{{std::round(o.x), std::round(o.y), std::round(o.z)}, 1.0 / 128, LocalFrame(ecefToGeodetic(o))};
  return l;
}

// A point given in the lattice's ENU, on the lattice (the tile frame's exact floats).
std::array<float, 3> at(double e, double n, double u) {
  const bake::TileLattice l = lattice();
  return bake::latticeOffset(l, l.enu.toEcef({e, n, u}));
}

// One 50 m cell at 1200 m, two triangles, counter-clockwise seen from above.
bake::TileGeometry oneCell() {
  bake::TileGeometry g;
  g.range = {0, 0, 1, 1};
  const bake::TileLattice l = lattice();
  const Ecef up = l.enu.rotateToEcef({0, 0, 1});
  for (const auto& [e, n] : {std::pair{0.0, 0.0}, {50.0, 0.0}, {0.0, 50.0}, {50.0, 50.0}}) {
    const auto p = at(e, n, 1200);
    g.positions.insert(g.positions.end(), p.begin(), p.end());
    g.normals.insert(g.normals.end(), {static_cast<float>(up.x), static_cast<float>(up.y), static_cast<float>(up.z)});
  }
  g.texcoords = {0.25f, 0.75f, 0.75f, 0.75f, 0.25f, 0.25f, 0.75f, 0.25f};
  g.indices = {0, 1, 2, 1, 3, 2};
  g.edges = {std::vector<std::uint32_t>{0, 2}, {0, 1}, {1, 3}, {2, 3}};
  return g;
}

bake::TileOverlay overlay(bool landmarks) {
  bake::TileOverlay o;
  if (landmarks) {
    o.terrainLandmarks.push_back({7, at(10, 20, 1200), {1, 0, 0, 0x80000000u}});
    o.roadLandmarks.push_back({8, at(5, 5, 1200), RoadLandmarkKind::Junction, RoadClass::Primary, 11, 12, true});
    o.roadLandmarks.push_back({9, at(45, 45, 1200), RoadLandmarkKind::DeadEnd, RoadClass::Primary, 11, 13, true});
    o.landmarkLinks.push_back({0, 1});
  }
  o.roads.push_back({11, RoadClass::Primary, 0, {at(5, 5, 1200.1234), at(25, 25, 1199.9876), at(45, 45, 1200.3333)}});
  o.roads.push_back({14, RoadClass::Service, 0, {at(0, 40, 1200.0001), at(50, 40, 1200.0002)}});
  return o;
}

std::vector<std::uint8_t> encode(const bake::TileOverlay& o) {
  const std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G'};  // embedded as bytes; never decoded here
  return bake::encodeTile(oneCell(), png, lattice(), bake::TileEncoding{}, {{0, 0}, std::string(64, 'a'), 0}, o).glb;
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
  // Each scene has one root, the upright matrix of the tile's frame; the meshes are its children.
  std::set<std::string> drawn, data;
  std::set<std::size_t> seen;
  for (std::size_t s = 0; s < 2; ++s) {
    ASSERT_EQ(doc["scenes"][s]["nodes"].size(), 1u);
    const auto root = doc["scenes"][s]["nodes"][0].get<std::size_t>();
    EXPECT_TRUE(seen.insert(root).second);
    EXPECT_EQ(doc["nodes"][root]["matrix"], doc["nodes"][0]["matrix"]);
    for (const auto& c : doc["nodes"][root]["children"]) {
      const auto node = c.get<std::size_t>();
      EXPECT_TRUE(seen.insert(node).second) << "node " << node << " in two scenes";
      (s == 0 ? drawn : data).insert(meshName(doc, node));
    }
  }
  EXPECT_EQ(seen.size(), doc["nodes"].size());  // no node outside the scenes: nothing unused
  EXPECT_EQ(drawn, (std::set<std::string>{"terrain", "roads_primary", "roads_service"}));
  EXPECT_EQ(data, (std::set<std::string>{"terrain_landmarks", "road_landmarks", "landmark_links"}));
  EXPECT_EQ(doc["scenes"][1]["name"], "landmarks");
  const double lift = bake::TileEncoding{}.roadDisplayLiftM;
  EXPECT_EQ(lift, 2.0);
  // The lift is along the tile's up: after the root's matrix, [0, lift, 0] in glTF's y-up.
  const json& m = doc["nodes"][0]["matrix"];
  for (std::size_t k = 0; k < doc["nodes"].size(); ++k) {
    const json& node = doc["nodes"][k];
    if (!node.contains("mesh")) continue;
    if (meshName(doc, k).rfind("roads_", 0) == 0) {
      ASSERT_TRUE(node.contains("translation")) << meshName(doc, k);
      const json& t = node["translation"];
      for (int r = 0; r < 3; ++r) {
        double y = 0;
        for (int c = 0; c < 3; ++c) y += m[c * 4 + r].get<double>() * t[c].get<double>();
        EXPECT_NEAR(y, r == 1 ? lift : 0.0, 1e-9) << meshName(doc, k);
      }
    } else {
      EXPECT_FALSE(node.contains("translation")) << meshName(doc, k);
    }
  }
}

TEST(EncodeTile, TheReaderGetsTheExactRoadPointsAndEveryLandmark) {
  const bake::TileOverlay in = overlay(true);
  const auto tile = decodeTile(encode(in));
  ASSERT_TRUE(tile.ok()) << tile.errors.joinedErrors();
  EXPECT_EQ(tile.value->formatVersion, bake::tileFormatVersion(bake::TileCodec::Draco));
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
  ASSERT_EQ(doc["scenes"][0]["nodes"].size(), 1u);
  EXPECT_EQ(doc["nodes"][0]["children"].size() + 1, doc["nodes"].size());
}

// Sequential Draco coding: the bake states each primitive's decoded positions (accessor count,
// min and max) without decoding its bitstream (encode_tile.cpp); Draco's own decoder is the
// oracle. A 12.8 km tile of 100 m cells with a 2 km skirt: far from the quantisation origin
// Draco's float dequantisation can land off the lattice, which the bounds must follow: at the
// bake's power-of-two step it does not here; at a step of 0.01 m (which no bake uses) most
// coordinates do.
TEST(EncodeTile, DracoBoundsAreThoseOfDracosDecoder) {
  for (const double step : {1.0 / 128, 0.01}) {
    SCOPED_TRACE(step);
    bake::TileLattice l = lattice();
    l.stepM = step;
    bake::TileGeometry g;
    constexpr int kSide = 129;
    g.range = {0, 0, kSide - 1, kSide - 1};
    for (int j = 0; j < kSide; ++j)
      for (int i = 0; i < kSide; ++i) {
        const double e = 100.0 * i - 6400, n = 100.0 * j - 6400;
        const auto p =
            bake::latticeOffset(l, l.enu.toEcef({e, n, 1500 + 700 * std::sin(e / 1900) * std::cos(n / 1300)}));
        g.positions.insert(g.positions.end(), p.begin(), p.end());
        const Ecef up = l.enu.rotateToEcef({0, 0, 1});
        g.normals.insert(g.normals.end(),
                         {static_cast<float>(up.x), static_cast<float>(up.y), static_cast<float>(up.z)});
        g.texcoords.insert(g.texcoords.end(),
                           {static_cast<float>((i + 0.5) / kSide), static_cast<float>((kSide - 1 - j + 0.5) / kSide)});
      }
    for (int r = 0; r + 1 < kSide; ++r)
      for (int c = 0; c + 1 < kSide; ++c) {
        const auto v = static_cast<std::uint32_t>(r * kSide + c), w = static_cast<std::uint32_t>(kSide);
        g.indices.insert(g.indices.end(), {v, v + 1, v + w, v + 1, v + w + 1, v + w});
      }
    for (int k = 0; k < kSide; ++k) {
      g.edges[0].push_back(static_cast<std::uint32_t>(k * kSide));
      g.edges[1].push_back(static_cast<std::uint32_t>(k));
      g.edges[2].push_back(static_cast<std::uint32_t>(k * kSide + kSide - 1));
      g.edges[3].push_back(static_cast<std::uint32_t>((kSide - 1) * kSide + k));
    }
    // Edgebreaker reorders the points and is decoded by the writer: the same check holds.
    for (const auto connectivity : {bake::DracoConnectivity::Sequential, bake::DracoConnectivity::Edgebreaker}) {
      SCOPED_TRACE(connectivity == bake::DracoConnectivity::Sequential ? "sequential" : "edgebreaker");
      bake::TileEncoding encoding;
      encoding.skirtDepthM = 2000;
      encoding.connectivity = connectivity;
      const std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G'};
      const auto glb = bake::encodeTile(g, png, l, encoding, {{0, 0}, std::string(64, 'a'), 0}).glb;
      const auto chunks = parseGlb(glb);
      ASSERT_TRUE(chunks.ok());
      const json doc = json::parse(chunks.value->json);
      const auto& primitives = doc["meshes"][0]["primitives"];
      ASSERT_EQ(primitives.size(), 2u);  // the surface and its skirt
      int offLattice = 0;
      for (const auto& primitive : primitives) {
        const json& view =
            doc["bufferViews"][primitive["extensions"]["KHR_draco_mesh_compression"]["bufferView"].get<std::size_t>()];
        draco::DecoderBuffer in;
        in.Init(reinterpret_cast<const char*>(chunks.value->bin.data()) + view.value("byteOffset", std::size_t{0}),
                view["byteLength"].get<std::size_t>());
        draco::Decoder decoder;
        auto decoded = decoder.DecodeMeshFromBuffer(&in);
        ASSERT_TRUE(decoded.ok()) << decoded.status().error_msg();
        const std::unique_ptr<draco::Mesh> mesh = std::move(decoded).value();
        const draco::PointAttribute* pos = mesh->GetAttributeByUniqueId(
            primitive["extensions"]["KHR_draco_mesh_compression"]["attributes"]["POSITION"].get<std::uint32_t>());
        ASSERT_NE(pos, nullptr);
        std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
        for (draco::PointIndex p(0); p < mesh->num_points(); ++p) {
          float v[3];
          pos->ConvertValue<float, 3>(pos->mapped_index(p), v);
          for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], static_cast<double>(v[a]));
            hi[a] = std::max(hi[a], static_cast<double>(v[a]));
            const double steps = v[a] / l.stepM;
            offLattice += steps != std::round(steps);
          }
        }
        const json& accessor = doc["accessors"][primitive["attributes"]["POSITION"].get<std::size_t>()];
        EXPECT_EQ(accessor["count"].get<std::size_t>(), mesh->num_points());
        EXPECT_EQ(doc["accessors"][primitive["indices"].get<std::size_t>()]["count"].get<std::size_t>(),
                  mesh->num_faces() * 3);
        for (int a = 0; a < 3; ++a) {
          EXPECT_EQ(accessor["min"][a].get<double>(), lo[a]) << a;  // to the bit
          EXPECT_EQ(accessor["max"][a].get<double>(), hi[a]) << a;
        }
      }
      std::printf("step %g m, %s: %d decoded coordinates off the lattice\n", step,
                  connectivity == bake::DracoConnectivity::Sequential ? "sequential" : "edgebreaker", offLattice);
      if (step == 0.01) {
        EXPECT_GT(offLattice, 1000);
      }
    }
  }
}
