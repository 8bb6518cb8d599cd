#include "gltf_appender.h"

#include <algorithm>

namespace clearroute::bake {

using nlohmann::json;

std::size_t GltfAppender::append(const void* data, std::size_t bytes) {
  bin_.resize((bin_.size() + 7) & ~std::size_t{7}, 0);
  const std::size_t offset = bin_.size();
  const auto* p = static_cast<const std::uint8_t*>(data);
  bin_.insert(bin_.end(), p, p + bytes);
  return offset;
}

int GltfAppender::view(const void* data, std::size_t bytes, int target) {
  const std::size_t offset = append(data, bytes);
  json v = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}};
  if (target != 0) v["target"] = target;
  doc_["bufferViews"].push_back(std::move(v));
  return static_cast<int>(doc_["bufferViews"].size()) - 1;
}

int GltfAppender::fallbackView(std::size_t byteLength, std::size_t byteStride, int target, json extensions) {
  fallbackBytes_ = (fallbackBytes_ + 7) & ~std::size_t{7};
  json v = {{"buffer", kFallbackBuffer}, {"byteOffset", fallbackBytes_}, {"byteLength", byteLength}};
  if (byteStride != 0) v["byteStride"] = byteStride;
  if (target != 0) v["target"] = target;
  v["extensions"] = std::move(extensions);
  fallbackBytes_ += byteLength;
  doc_["bufferViews"].push_back(std::move(v));
  return static_cast<int>(doc_["bufferViews"].size()) - 1;
}

int GltfAppender::accessor(int viewIndex, int componentType, std::size_t count, const char* type) {
  doc_["accessors"].push_back(
      {{"bufferView", viewIndex}, {"componentType", componentType}, {"count", count}, {"type", type}});
  return static_cast<int>(doc_["accessors"].size()) - 1;
}

int GltfAppender::positions(const std::vector<std::array<float, 3>>& points) {
  std::vector<float> xyz;
  xyz.reserve(points.size() * 3);
  std::array<float, 3> lo{1e30f, 1e30f, 1e30f}, hi{-1e30f, -1e30f, -1e30f};
  for (const auto& v : points) {
    for (int a = 0; a < 3; ++a) {
      xyz.push_back(v[a]);
      lo[a] = std::min(lo[a], v[a]);
      hi[a] = std::max(hi[a], v[a]);
    }
  }
  const int a =
      accessor(view(xyz.data(), xyz.size() * sizeof(float), kGltfArrayBuffer), kGltfFloat, points.size(), "VEC3");
  doc_["accessors"][static_cast<std::size_t>(a)]["min"] = lo;
  doc_["accessors"][static_cast<std::size_t>(a)]["max"] = hi;
  return a;
}

std::vector<std::uint16_t> GltfAppender::toLimbs(const std::vector<std::uint64_t>& values) {
  std::vector<std::uint16_t> limbs;
  limbs.reserve(values.size() * 4);
  for (std::uint64_t v : values)
    for (int k = 0; k < 4; ++k) limbs.push_back(static_cast<std::uint16_t>(v >> (16 * k)));
  return limbs;
}

int GltfAppender::limbs64(const std::vector<std::uint64_t>& values) {
  const std::vector<std::uint16_t> limbs = toLimbs(values);
  return accessor(view(limbs.data(), limbs.size() * 2, kGltfArrayBuffer), kGltfUint16, values.size(), "VEC4");
}

int GltfAppender::bytes4(const std::vector<std::array<std::uint8_t, 4>>& values) {
  return accessor(view(values.data(), values.size() * 4, kGltfArrayBuffer), kGltfUint8, values.size(), "VEC4");
}

int GltfAppender::indices(const std::vector<std::uint32_t>& values) {
  return accessor(view(values.data(), values.size() * 4, kGltfElementArrayBuffer), kGltfUint32, values.size(),
                  "SCALAR");
}

int GltfAppender::unlitMaterial(const std::string& name, std::array<double, 3> rgb) {
  doc_["materials"].push_back(
      {{"name", name},
       {"pbrMetallicRoughness",
        {{"baseColorFactor", {rgb[0], rgb[1], rgb[2], 1.0}}, {"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}},
       {"extensions", {{"KHR_materials_unlit", json::object()}}}});
  return static_cast<int>(doc_["materials"].size()) - 1;
}

void GltfAppender::node(const std::string& name, json primitive, std::size_t scene, double liftM) {
  doc_["meshes"].push_back({{"name", name}, {"primitives", {std::move(primitive)}}});
  json node = {{"name", name}, {"mesh", doc_["meshes"].size() - 1}};
  const json& upright = doc_["nodes"][0]["matrix"];
  if (liftM != 0) {
    // The up axis in the tile's frame is row 1 of the upright matrix (column-major).
    node["translation"] = {liftM * upright[1].get<double>(), liftM * upright[5].get<double>(),
                           liftM * upright[9].get<double>()};
  }
  doc_["nodes"].push_back(std::move(node));
  const std::size_t child = doc_["nodes"].size() - 1;
  json& roots = doc_["scenes"][scene]["nodes"];
  if (roots.empty()) {
    doc_["nodes"].push_back({{"name", doc_["nodes"][0]["name"].get<std::string>() + " landmarks"},
                             {"matrix", upright},
                             {"children", json::array()}});
    roots.push_back(doc_["nodes"].size() - 1);
  }
  doc_["nodes"][roots[0].get<std::size_t>()]["children"].push_back(child);
}

}  // namespace clearroute::bake
