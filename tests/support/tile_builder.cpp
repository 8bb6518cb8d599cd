#include "tile_builder.h"

#include <clearroute/glb.h>

#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace clearroute::test {
namespace {

using nlohmann::json;

// ENU (e, n, u) to glTF y-up (e, u, -n).
std::array<float, 3> toGltf(const float* p) {
  return {p[0], p[2], -p[1]};
}

int addFloatAttribute(draco::Mesh& mesh, draco::GeometryAttribute::Type type, const std::vector<float>& values,
                      int components, bool toYUp, bool asBytes = false) {
  const std::size_t n = mesh.num_points();
  draco::GeometryAttribute ga;
  ga.Init(type, nullptr, static_cast<std::uint8_t>(components), asBytes ? draco::DT_UINT8 : draco::DT_FLOAT32, false,
          static_cast<std::int64_t>(asBytes ? 1 : sizeof(float)) * components, 0);
  const int id = mesh.AddAttribute(ga, true, static_cast<std::uint32_t>(n));
  for (std::size_t v = 0; v < n; ++v) {
    std::array<float, 3> x{};
    if (toYUp) {
      x = toGltf(&values[v * 3]);
    } else {
      for (int c = 0; c < components; ++c)
        x[static_cast<std::size_t>(c)] = values[v * static_cast<std::size_t>(components) + static_cast<std::size_t>(c)];
    }
    std::array<std::uint8_t, 3> bytes{};
    for (std::size_t c = 0; c < 3; ++c) bytes[c] = static_cast<std::uint8_t>(static_cast<int>(x[c]) & 0xff);
    mesh.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(static_cast<std::uint32_t>(v)),
                                          asBytes ? static_cast<const void*>(bytes.data()) : x.data());
  }
  return static_cast<int>(mesh.attribute(id)->unique_id());
}

void append(std::vector<std::uint8_t>& bin, const void* data, std::size_t bytes) {
  while (bin.size() % 4 != 0) bin.push_back(0);
  const auto* p = static_cast<const std::uint8_t*>(data);
  bin.insert(bin.end(), p, p + bytes);
}

}  // namespace

CraftedTile flatGridTile(int n, double spacingM, double e, double north, double heightM) {
  CraftedTile t;
  const double half = (n - 1) * spacingM / 2;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      t.positions.insert(t.positions.end(),
                         {static_cast<float>(e - half + i * spacingM), static_cast<float>(north - half + j * spacingM),
                          static_cast<float>(heightM)});
      t.normals.insert(t.normals.end(), {0.0f, 0.0f, 1.0f});
      t.texcoords.insert(t.texcoords.end(),
                         {static_cast<float>((i + 0.5) / n), static_cast<float>((n - 1 - j + 0.5) / n)});
    }
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const auto v = [&](int a, int b) { return static_cast<std::uint32_t>(b * n + a); };
      t.indices.insert(t.indices.end(), {v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j), v(i + 1, j + 1), v(i, j + 1)});
    }
  return t;
}

std::vector<std::uint8_t> craftTileGlb(const CraftedTile& t) {
  const std::size_t n = t.positions.size() / 3;
  draco::Mesh mesh;
  mesh.set_num_points(static_cast<std::uint32_t>(n));
  const int positionId =
      addFloatAttribute(mesh, draco::GeometryAttribute::POSITION, t.positions, 3, true, t.positionsAsBytes);
  const int normalId = addFloatAttribute(mesh, draco::GeometryAttribute::NORMAL, t.normals, 3, true);
  int uvId = -1;
  if (t.formatVersion == 1) uvId = addFloatAttribute(mesh, draco::GeometryAttribute::TEX_COORD, t.texcoords, 2, false);
  for (std::size_t k = 0; k + 2 < t.indices.size(); k += 3)
    mesh.AddFace(
        {draco::PointIndex(t.indices[k]), draco::PointIndex(t.indices[k + 1]), draco::PointIndex(t.indices[k + 2])});
  draco::Encoder encoder;
  encoder.SetEncodingMethod(draco::MESH_SEQUENTIAL_ENCODING);
  draco::EncoderBuffer buffer;
  if (!encoder.EncodeMeshToBuffer(mesh, &buffer).ok()) throw std::runtime_error("Draco encoding failed");

  std::vector<std::uint8_t> bin;
  json views = json::array(), accessors = json::array();
  append(bin, buffer.data(), buffer.size());
  views.push_back({{"buffer", 0}, {"byteOffset", 0}, {"byteLength", buffer.size()}});
  json attributes = {{"POSITION", 0}, {"NORMAL", 1}};
  accessors.push_back({{"componentType", 5126}, {"count", n}, {"type", "VEC3"}});
  accessors.push_back({{"componentType", 5126}, {"count", n}, {"type", "VEC3"}});
  accessors.push_back({{"componentType", 5125}, {"count", t.indices.size()}, {"type", "SCALAR"}});
  json draco = {{"bufferView", 0}, {"attributes", {{"POSITION", positionId}, {"NORMAL", normalId}}}};
  if (t.formatVersion == 1) {
    draco["attributes"]["TEXCOORD_0"] = uvId;
    accessors.push_back({{"componentType", 5126}, {"count", n}, {"type", "VEC2"}});
  } else {
    std::vector<std::uint16_t> uv(t.texcoords.size());
    for (std::size_t k = 0; k < uv.size(); ++k)
      uv[k] = static_cast<std::uint16_t>(std::lround(t.texcoords[k] * 65535.0f));
    const std::size_t at = (bin.size() + 3) & ~std::size_t{3};
    append(bin, uv.data(), uv.size() * 2);
    views.push_back({{"buffer", 0}, {"byteOffset", at}, {"byteLength", uv.size() * 2}});
    accessors.push_back(
        {{"bufferView", 1}, {"componentType", 5123}, {"normalized", true}, {"count", n}, {"type", "VEC2"}});
  }
  attributes["TEXCOORD_0"] = 3;
  json meshes = json::array();
  meshes.push_back({{"primitives", json::array({{{"attributes", attributes},
                                                 {"indices", 2},
                                                 {"mode", 4},
                                                 {"extensions", {{"KHR_draco_mesh_compression", draco}}}}})}});
  if (!t.terrainLandmarks.empty()) {
    // terrain_landmarks: POSITION (float VEC3) and three u16 VEC4 attributes (id, mask lo, mask hi).
    const std::size_t m = t.terrainLandmarks.size();
    std::vector<float> xyz;
    for (const auto& p : t.terrainLandmarks) {
      const auto g = toGltf(p.data());
      xyz.insert(xyz.end(), g.begin(), g.end());
    }
    const std::vector<std::uint16_t> limbs(m * 4, 1);
    const std::size_t first = accessors.size();
    for (int a = 0; a < 4; ++a) {
      const std::size_t at = (bin.size() + 3) & ~std::size_t{3};
      if (a == 0)
        append(bin, xyz.data(), xyz.size() * sizeof(float));
      else
        append(bin, limbs.data(), limbs.size() * 2);
      views.push_back({{"buffer", 0}, {"byteOffset", at}, {"byteLength", a == 0 ? xyz.size() * 4 : limbs.size() * 2}});
      accessors.push_back({{"bufferView", views.size() - 1},
                           {"componentType", a == 0 ? 5126 : 5123},
                           {"count", m},
                           {"type", a == 0 ? "VEC3" : "VEC4"}});
    }
    meshes.push_back({{"name", "terrain_landmarks"},
                      {"primitives", json::array({{{"mode", 0},
                                                   {"attributes",
                                                    {{"POSITION", first},
                                                     {"_LANDMARK_ID", first + 1},
                                                     {"_VIEW_MASK_LO", first + 2},
                                                     {"_VIEW_MASK_HI", first + 3}}}}})}});
  }
  while (bin.size() % 4 != 0) bin.push_back(0);
  const json doc = {
      {"asset",
       {{"version", "2.0"},
        {"extras",
         {{"clearroute",
           {{"format_version", t.formatVersion}, {"tile", {t.address.x, t.address.y}}, {"bake_id", t.bakeId}}}}}}},
      {"extensionsUsed", {"KHR_draco_mesh_compression"}},
      {"extensionsRequired", {"KHR_draco_mesh_compression"}},
      {"buffers", json::array({{{"byteLength", bin.size()}}})},
      {"bufferViews", views},
      {"accessors", accessors},
      {"meshes", meshes},
      {"nodes", json::array({{{"mesh", 0}}})},
      {"scenes", json::array({{{"nodes", {0}}}})},
      {"scene", 0},
  };
  return composeGlb(doc.dump(), bin);
}

std::string minimalTilesetJson(int tilesX, int tilesY, double tileEastM, double tileNorthM) {
  json children = json::array();
  for (int y = 0; y < tilesY; ++y)
    for (int x = 0; x < tilesX; ++x) {
      const double e = (x - tilesX / 2.0 + 0.5) * tileEastM, n = (y - tilesY / 2.0 + 0.5) * tileNorthM;
      children.push_back(
          {{"boundingVolume", {{"box", {e, n, 500, tileEastM / 2, 0, 0, 0, tileNorthM / 2, 0, 0, 0, 10}}}},
           {"geometricError", 0},
           {"content", {{"uri", "tiles/" + std::to_string(x) + "_" + std::to_string(y) + ".glb"}}},
           {"extras", {{"clearroute", {{"tile", {x, y}}}}}}});
    }
  json transform = json::array();
  for (int k = 0; k < 16; ++k) transform.push_back(k % 5 == 0 ? 1.0 : 0.0);
  const int cells = std::max(1, static_cast<int>(std::lround(tileEastM / 50.0)));  // at 50 m spacing
  const json doc = {
      {"asset", {{"version", "1.1"}}},
      {"geometricError", 100},
      {"root", {{"transform", transform}, {"geometricError", 100}, {"refine", "ADD"}, {"children", children}}},
      {"extras",
       {{"clearroute",
         {{"format_version", kCraftedFormatVersion},
          {"bake_id", std::string(64, 'b')},
          {"frame", {{"origin", {{"lat_deg", 42.5}, {"lon_deg", 1.5}, {"height_m", 0}}}}},
          {"crs", {{"name", "EPSG:32631"}, {"wkt", "x"}}},
          {"grid",
           {{"spacing_m", 50.0},
            {"tile_cells", cells},
            {"origin_m", {0, 0}},
            {"vertices", {cells * tilesX + 1, cells * tilesY + 1}},
            {"tiles", {tilesX, tilesY}}}}}}}}};
  return doc.dump();
}

std::string nestedTilesetJson(int levels) {
  json t = json::parse(minimalTilesetJson(1, 1));
  const json tile = t["root"]["children"][0];
  t["root"]["children"] = json::array();
  const std::string text = t.dump();
  const std::string marker = "\"children\":[]";
  const auto at = text.find(marker);
  std::string open, close;
  for (int k = 1; k < levels; ++k) {
    open += "{\"geometricError\":0,\"children\":[";
    close += "]}";
  }
  return text.substr(0, at) + "\"children\":[" + open + tile.dump() + close + "]" + text.substr(at + marker.size());
}

}  // namespace clearroute::test
