// The meshopt codec (bake/encode_meshopt.h) through the tile writer and the runtime's reader: a
// known small mesh (a plane on the lattice, analytic normals) round-trips with its positions
// exactly on the lattice (so within half a step of the exact points), its normals within the
// octahedral step, its texture coordinates to the 16-bit value and its triangles in order; the
// landmarks and roads come back as Draco tiles store them; the GLB follows
// EXT_meshopt_compression's layout rules; a truncated stream, a lying count, an
// implausible count and a position outside the declared box are errors; truncated and
// bit-flipped tiles never crash. And a small bake with --codec meshopt decodes to Draco's
// positions and triangles.
#include "bake.h"
#include "encode_tile.h"
#include "test_support.h"
#include "tile_compare.h"

#include <clearroute/glb.h>
#include <clearroute/tile.h>
#include <clearroute/tileset.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

using namespace clearroute;
using nlohmann::json;

namespace {

constexpr int kSide = 5;            // 5 x 5 vertices
constexpr double kSpacingM = 50.0;  // between them, east and north
constexpr double kStepM = 0.0078125;

// The tile's lattice: origin a whole-metre ECEF point in the Pyrenees, its ENU frame.
bake::TileLattice testLattice() {
  const LocalFrame frame(Geodetic{42.5, 1.55, 0});
  const Ecef o = frame.toEcef({0, 0, 0});
  bake::TileLattice lattice;
  lattice.origin = {std::round(o.x), std::round(o.y), std::round(o.z)};
  lattice.stepM = kStepM;
  lattice.enu = LocalFrame(ecefToGeodetic(lattice.origin));
  return lattice;
}

// The plane u = 1500 + 0.1 e + 0.05 n over a 5 x 5 grid, in the tile's frame (positions on the
// lattice), with its exact normal, texel-centre coordinates and the edges.
bake::TileGeometry planeGeometry(const bake::TileLattice& lattice) {
  bake::TileGeometry g;
  g.range = {0, 0, kSide - 1, kSide - 1};
  const Ecef normal = lattice.enu.rotateToEcef({-0.1, -0.05, 1.0});
  const double length = std::hypot(normal.x, normal.y, normal.z);
  for (int j = 0; j < kSide; ++j) {
    for (int i = 0; i < kSide; ++i) {
      const double e = i * kSpacingM, n = j * kSpacingM;
      const auto p = bake::latticeOffset(lattice, lattice.enu.toEcef({e, n, 1500 + 0.1 * e + 0.05 * n}));
      g.positions.insert(g.positions.end(), p.begin(), p.end());
      g.normals.insert(g.normals.end(), {static_cast<float>(normal.x / length), static_cast<float>(normal.y / length),
                                         static_cast<float>(normal.z / length)});
      g.texcoords.insert(g.texcoords.end(),
                         {static_cast<float>((i + 0.5) / kSide), static_cast<float>((kSide - 1 - j + 0.5) / kSide)});
    }
  }
  for (std::uint32_t j = 0; j + 1 < kSide; ++j)
    for (std::uint32_t i = 0; i + 1 < kSide; ++i) {
      const std::uint32_t a = j * kSide + i, b = a + 1, c = a + kSide, d = c + 1;
      g.indices.insert(g.indices.end(), {a, b, d, a, d, c});
    }
  for (std::uint32_t k = 0; k < kSide; ++k) {
    g.edges[0].push_back(k * kSide);                // west, by increasing j
    g.edges[1].push_back(k);                        // south, by increasing i
    g.edges[2].push_back(k * kSide + kSide - 1);    // east
    g.edges[3].push_back((kSide - 1) * kSide + k);  // north
  }
  return g;
}

// Two terrain landmarks, two linked road landmarks and a road on the plane's vertices.
bake::TileOverlay planeOverlay(const bake::TileGeometry& g) {
  auto at = [&](std::size_t v) { return std::array<float, 3>{g.positions[v * 3], g.positions[v * 3 + 1], g.positions[v * 3 + 2]}; };
  bake::TileOverlay o;
  o.terrainLandmarks = {{(std::uint64_t{7} << 32) | 3, at(6), {0x80000001u, 2, 0, 0xffffffffu}},
                        {std::uint64_t{1} << 63, at(18), {0, 0, 1, 0}}};
  o.roadLandmarks = {{11, at(1), RoadLandmarkKind::Junction, RoadClass::Primary, 123456789012, -42, true},
                     {12, at(23), RoadLandmarkKind::DeadEnd, RoadClass::Primary, 123456789012, 77, false}};
  o.landmarkLinks = {{0, 1}};
  o.roads = {{123456789012, RoadClass::Primary, 1, {at(1), at(7), at(13), at(23)}}};
  return o;
}

std::vector<std::uint8_t> encodePlane(bake::TileCodec codec, double skirtDepthM = 0) {
  const auto lattice = testLattice();
  bake::TileEncoding encoding;
  encoding.codec = codec;
  encoding.skirtDepthM = skirtDepthM;
  const std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G'};  // never decoded by the reader
  bake::TileMetadata meta;
  meta.address = {3, 4, 0};
  meta.bakeId = std::string(64, 'a');
  const bake::TileGeometry g = planeGeometry(lattice);
  return bake::encodeTile(g, png, lattice, encoding, meta, planeOverlay(g)).glb;
}

// The GLB's JSON, changed by `edit`, with the same binary chunk.
std::vector<std::uint8_t> withJson(const std::vector<std::uint8_t>& glb, const std::function<void(json&)>& edit) {
  const auto chunks = parseGlb(glb);
  json doc = json::parse(chunks.value->json);
  edit(doc);
  return composeGlb(doc.dump(), chunks.value->bin);
}

json& meshoptOf(json& doc, const char* attribute) {
  const json& prim = doc["meshes"][0]["primitives"][0];
  const std::size_t accessor = std::string(attribute) == "indices" ? prim["indices"].get<std::size_t>()
                                                                   : prim["attributes"][attribute].get<std::size_t>();
  return doc["bufferViews"][doc["accessors"][accessor]["bufferView"].get<std::size_t>()];
}

}  // namespace

TEST(EncodeMeshopt, KnownMeshRoundTrips) {
  const auto lattice = testLattice();
  const bake::TileGeometry source = planeGeometry(lattice);
  const auto glb = encodePlane(bake::TileCodec::Meshopt);
  const auto tile = decodeTile(glb);
  ASSERT_TRUE(tile.ok()) << tile.errors.joinedErrors();
  EXPECT_EQ(tile.value->formatVersion, 5);
  ASSERT_EQ(tile.value->vertexCount(), std::size_t{kSide * kSide});
  // Positions: exactly the lattice points written, so within half a step of the exact plane.
  EXPECT_EQ(tile.value->positions, source.positions);
  for (int j = 0; j < kSide; ++j)
    for (int i = 0; i < kSide; ++i) {
      const float* p = &tile.value->positions[static_cast<std::size_t>(j * kSide + i) * 3];
      const Ecef exact =
          lattice.enu.toEcef({i * kSpacingM, j * kSpacingM, 1500 + 0.1 * i * kSpacingM + 0.05 * j * kSpacingM});
      EXPECT_LE(std::abs(lattice.origin.x + p[0] - exact.x), kStepM / 2);
      EXPECT_LE(std::abs(lattice.origin.y + p[1] - exact.y), kStepM / 2);
      EXPECT_LE(std::abs(lattice.origin.z + p[2] - exact.z), kStepM / 2);
    }
  // Normals: 12-bit octahedral coordinates, 16-bit storage: within 1e-3 of the exact normal.
  for (std::size_t k = 0; k < source.normals.size(); ++k) EXPECT_NEAR(tile.value->normals[k], source.normals[k], 1e-3);
  // Texture coordinates: round(t * 65535) / 65535.
  for (std::size_t k = 0; k < source.texcoords.size(); ++k)
    EXPECT_EQ(tile.value->texcoords[k], static_cast<float>(std::round(source.texcoords[k] * 65535.0) / 65535.0));
  // Triangles in order; the codec may rotate a triangle's indices, never its winding.
  ASSERT_EQ(tile.value->indices.size(), source.indices.size());
  for (std::size_t t = 0; t < source.indices.size(); t += 3)
    EXPECT_TRUE(test::sameTriangle(&tile.value->indices[t], &source.indices[t])) << "triangle " << t / 3;
  EXPECT_EQ(tile.value->texturePng.size(), 4u);
}

TEST(EncodeMeshopt, PositionsAndTrianglesEqualDraco) {
  const auto draco = decodeTile(encodePlane(bake::TileCodec::Draco));
  const auto meshopt = decodeTile(encodePlane(bake::TileCodec::Meshopt));
  ASSERT_TRUE(draco.ok() && meshopt.ok());
  EXPECT_EQ(draco.value->formatVersion, 4);
  EXPECT_EQ(meshopt.value->positions, draco.value->positions);
  EXPECT_EQ(meshopt.value->texcoords, draco.value->texcoords);
  for (std::size_t t = 0; t < draco.value->indices.size(); t += 3)
    EXPECT_TRUE(test::sameTriangle(&meshopt.value->indices[t], &draco.value->indices[t]));
  for (std::size_t k = 0; k < draco.value->normals.size(); ++k)
    EXPECT_NEAR(meshopt.value->normals[k], draco.value->normals[k], 2e-3);  // both 12-bit octahedral
  // The landmarks and roads (plain in Draco tiles, meshopt-coded in meshopt tiles) are the same.
  const TileMesh &d = *draco.value, &m = *meshopt.value;
  test::expectSameOverlay(m, d);
  ASSERT_EQ(m.terrainLandmarks.size(), 2u);
  EXPECT_EQ(m.terrainLandmarks[0].viewMask[3], 0xffffffffu);
  ASSERT_EQ(m.roadLandmarks.size(), 2u);
  EXPECT_EQ(m.roadLandmarks[0].osmNodeId, -42);
  ASSERT_EQ(m.roads.size(), 1u);
  EXPECT_EQ(m.roads[0].wayId, 123456789012);
  EXPECT_EQ(m.roads[0].flags, 1);
}

TEST(EncodeMeshopt, FollowsTheExtensionsLayoutRules) {
  const auto glb = encodePlane(bake::TileCodec::Meshopt, 200.0);
  const auto chunks = parseGlb(glb);
  const json doc = json::parse(chunks.value->json);
  EXPECT_EQ(doc["extensionsRequired"], json({"EXT_meshopt_compression", "KHR_mesh_quantization"}));
  ASSERT_EQ(doc["buffers"].size(), 2u);
  EXPECT_EQ(doc["buffers"][1]["extensions"]["EXT_meshopt_compression"]["fallback"], true);
  EXPECT_FALSE(doc["buffers"][1].contains("uri"));
  int compressed = 0;
  std::size_t fallbackEnd = 0;
  for (const json& view : doc["bufferViews"]) {
    if (!view.contains("extensions")) {
      EXPECT_EQ(view["buffer"], 0);  // plain views (the PNG) lie in the GLB chunk
      continue;
    }
    const json& ext = view["extensions"]["EXT_meshopt_compression"];
    ++compressed;
    EXPECT_EQ(view["buffer"], 1);
    EXPECT_EQ(ext["buffer"], 0);
    const std::size_t stride = ext["byteStride"], count = ext["count"];
    EXPECT_EQ(view["byteLength"].get<std::size_t>(), stride * count);
    const std::string mode = ext["mode"];
    if (mode == "ATTRIBUTES") {
      EXPECT_EQ(stride % 4, 0u);
      EXPECT_EQ(view["byteStride"], stride);
    } else {
      EXPECT_TRUE(stride == 2 || stride == 4);
      EXPECT_FALSE(ext.contains("filter"));
      if (mode == "TRIANGLES") {
        EXPECT_EQ(count % 3, 0u);
      }
    }
    const std::size_t end = ext["byteOffset"].get<std::size_t>() + ext["byteLength"].get<std::size_t>();
    EXPECT_LE(end, chunks.value->bin.size());
    fallbackEnd = std::max(fallbackEnd, view["byteOffset"].get<std::size_t>() + view["byteLength"].get<std::size_t>());
  }
  // Surface and skirt: 4 views each; 4 CESIUM_tile_edges index lists (mode INDICES); the overlay:
  // terrain landmarks 4, road landmarks 5, links 1, the road 4.
  EXPECT_EQ(compressed, 26);
  EXPECT_LE(fallbackEnd, doc["buffers"][1]["byteLength"].get<std::size_t>());
}

TEST(EncodeMeshopt, TruncatedStreamIsAnError) {
  const auto glb = encodePlane(bake::TileCodec::Meshopt);
  for (const char* attribute : {"POSITION", "NORMAL", "TEXCOORD_0", "indices"}) {
    const auto bad = withJson(glb, [&](json& doc) {
      json& ext = meshoptOf(doc, attribute)["extensions"]["EXT_meshopt_compression"];
      ext["byteLength"] = ext["byteLength"].get<std::size_t>() - 5;
    });
    const auto tile = decodeTile(bad);
    EXPECT_FALSE(tile.ok()) << attribute;
    EXPECT_NE(tile.errors.joinedErrors().find(std::string("meshopt ") + attribute), std::string::npos)
        << tile.errors.joinedErrors();
  }
}

TEST(EncodeMeshopt, LyingCountIsAnError) {
  const auto glb = encodePlane(bake::TileCodec::Meshopt);
  for (const char* attribute : {"POSITION", "NORMAL", "TEXCOORD_0", "indices"}) {
    // A count that agrees everywhere in the JSON (accessor, bufferView, extension) but not with
    // the stream: more elements, then absurdly many.
    for (const std::size_t extra : {std::size_t{48}, std::size_t{1} << 28}) {
      const auto bad = withJson(glb, [&](json& doc) {
        const json& prim = doc["meshes"][0]["primitives"][0];
        const std::size_t accessor = std::string(attribute) == "indices"
                                         ? prim["indices"].get<std::size_t>()
                                         : prim["attributes"][attribute].get<std::size_t>();
        json& view = meshoptOf(doc, attribute);
        json& ext = view["extensions"]["EXT_meshopt_compression"];
        const std::size_t count = ext["count"].get<std::size_t>() + extra;
        ext["count"] = count;
        doc["accessors"][accessor]["count"] = count;
        view["byteLength"] = count * ext["byteStride"].get<std::size_t>();
      });
      const auto tile = decodeTile(bad);
      EXPECT_FALSE(tile.ok()) << attribute << " + " << extra;
      EXPECT_TRUE(tile.errors.hasErrors());
    }
  }
}

TEST(EncodeMeshopt, PositionOutsideTheBoxIsAnError) {
  const auto glb = encodePlane(bake::TileCodec::Meshopt);
  const auto bad = withJson(glb, [](json& doc) {
    const std::size_t a = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"];
    doc["accessors"][a]["max"][2] = doc["accessors"][a]["max"][2].get<double>() - 1.0;
  });
  const auto tile = decodeTile(bad);
  EXPECT_FALSE(tile.ok());
  EXPECT_NE(tile.errors.joinedErrors().find("min/max"), std::string::npos) << tile.errors.joinedErrors();
}

TEST(EncodeMeshopt, DamagedTilesNeverCrash) {
  const auto original = encodePlane(bake::TileCodec::Meshopt, 200.0);
  for (std::size_t n = 0; n < original.size(); n += 7) EXPECT_FALSE(decodeTile(std::span(original.data(), n)).ok());
  std::uint64_t state = 777;
  auto next = [&] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return state >> 33;
  };
  TileDecodeWorkspace workspace;  // shared across damaged tiles: no state may leak between them
  int rejected = 0;
  for (int trial = 0; trial < 500; ++trial) {
    auto bytes = original;
    for (int k = 0; k < 3; ++k) bytes[next() % bytes.size()] ^= static_cast<std::uint8_t>(1u << (next() % 8));
    auto tile = decodeTile(bytes, workspace);
    if (!tile.ok()) {
      ++rejected;
      continue;
    }
    // Accepted damage must still give a consistent mesh.
    ASSERT_EQ(tile.value->normals.size(), tile.value->positions.size());
    for (auto i : tile.value->indices) ASSERT_LT(i, tile.value->vertexCount());
    for (float p : tile.value->positions) ASSERT_TRUE(std::isfinite(p));
    workspace.recycle(std::move(*tile.value));
  }
  EXPECT_GT(rejected, 0);
}

TEST(EncodeMeshopt, RecycledBuffersGiveTheSameTile) {
  const auto big = decodeTile(encodePlane(bake::TileCodec::Meshopt, 200.0));
  const auto draco = encodePlane(bake::TileCodec::Draco);
  ASSERT_TRUE(big.ok());
  // A workspace holding a larger tile's buffers decodes a smaller tile (either codec) exactly as
  // a fresh one does.
  for (const auto& bytes : {encodePlane(bake::TileCodec::Meshopt), draco}) {
    TileDecodeWorkspace workspace;
    TileMesh spare = *big.value;
    spare.positions.resize(spare.positions.size() * 4, 7.0f);
    spare.indices.resize(spare.indices.size() * 4, 99);
    workspace.recycle(std::move(spare));
    const auto reused = decodeTile(bytes, workspace);
    const auto fresh = decodeTile(bytes);
    ASSERT_TRUE(reused.ok() && fresh.ok()) << reused.errors.joinedErrors();
    EXPECT_EQ(reused.value->positions, fresh.value->positions);
    EXPECT_EQ(reused.value->normals, fresh.value->normals);
    EXPECT_EQ(reused.value->texcoords, fresh.value->texcoords);
    EXPECT_EQ(reused.value->indices, fresh.value->indices);
    EXPECT_EQ(reused.value->texturePng, fresh.value->texturePng);
  }
}

TEST(EncodeMeshopt, BakeWithMeshoptDecodesToDracosGeometry) {
  const auto dir = test::scratchDirForThisTest("encode_meshopt");
  test::writeRaster(dir / "dem.tif", 40, 40, {380000, 30, 0, 4701200, 0, -30}, 32631, [](int c, int r) {
    return 1200.0 + 3.0 * c - 2.0 * r + 40.0 * std::sin(c * 0.3) * std::cos(r * 0.2);
  });
  std::vector<TileMesh> tiles;
  for (const bake::TileCodec codec : {bake::TileCodec::Draco, bake::TileCodec::Meshopt}) {
    bake::BakeSettings s;
    s.demPaths = {dir / "dem.tif"};
    s.outDir = dir / (codec == bake::TileCodec::Draco ? "draco" : "meshopt");
    s.codec = codec;
    s.progressBar = false;
    bake::runBake(s);
    const auto tileset = parseTileset(test::readText(s.outDir / "tileset.json"));
    ASSERT_TRUE(tileset.ok()) << tileset.errors.joinedErrors();
    EXPECT_EQ(tileset.value->formatVersion, bake::tileFormatVersion(codec));
    auto tile = decodeTile(test::readBytes(s.outDir / "tiles" / "0" / "29_367.glb"));
    ASSERT_TRUE(tile.ok()) << tile.errors.joinedErrors();
    tiles.push_back(std::move(*tile.value));
  }
  EXPECT_EQ(tiles[1].positions, tiles[0].positions);
  EXPECT_EQ(tiles[1].texcoords, tiles[0].texcoords);
  ASSERT_EQ(tiles[1].indices.size(), tiles[0].indices.size());
  for (std::size_t t = 0; t < tiles[0].indices.size(); t += 3)
    EXPECT_TRUE(test::sameTriangle(&tiles[1].indices[t], &tiles[0].indices[t]));
  EXPECT_NE(tiles[1].bakeId, tiles[0].bakeId);  // the codec is part of the bake's identity
}
