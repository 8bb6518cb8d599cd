#include "encode_quantized_mesh.h"

#include "bake_error.h"

#include <clearroute/glb.h>

#include <meshoptimizer.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace clearroute::bake {
namespace {

using nlohmann::json;
constexpr const char* kStage = "encode_quantized_mesh";
constexpr int kUint16 = 5123, kUint32 = 5125;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;
constexpr double kSteps = 65535.0;  // 16-bit normalised: value / 65535 in [0, 1]

// Appends the fallback bytes and their meshopt encoding to the one buffer, and the bufferView.
struct Buffer {
  std::vector<std::uint8_t> bin;
  json views = json::array();

  std::size_t append(const void* data, std::size_t bytes) {
    bin.resize((bin.size() + 7) & ~std::size_t{7}, 0);
    const std::size_t offset = bin.size();
    const auto* p = static_cast<const std::uint8_t*>(data);
    bin.insert(bin.end(), p, p + bytes);
    return offset;
  }

  // mode: "ATTRIBUTES", "TRIANGLES" or "INDICES"; target 0: none.
  int view(const std::vector<std::uint8_t>& raw, const std::vector<std::uint8_t>& compressed, std::size_t count,
           std::size_t stride, const char* mode, int target, bool strideInView) {
    const std::size_t rawOffset = append(raw.data(), raw.size());
    const std::size_t packedOffset = append(compressed.data(), compressed.size());
    json v = {{"buffer", 0}, {"byteOffset", rawOffset}, {"byteLength", raw.size()}};
    if (strideInView) v["byteStride"] = stride;
    if (target) v["target"] = target;
    v["extensions"] = {{"EXT_meshopt_compression",
                        {{"buffer", 0},
                         {"byteOffset", packedOffset},
                         {"byteLength", compressed.size()},
                         {"byteStride", stride},
                         {"count", count},
                         {"mode", mode}}}};
    views.push_back(v);
    return static_cast<int>(views.size()) - 1;
  }
};

template <typename T>
std::vector<std::uint8_t> bytesOf(const std::vector<T>& v) {
  std::vector<std::uint8_t> b(v.size() * sizeof(T));
  if (!b.empty()) std::memcpy(b.data(), v.data(), b.size());
  return b;
}

template <typename T>
std::vector<T> narrowed(std::span<const std::uint32_t> v) {
  return std::vector<T>(v.begin(), v.end());
}

// Index data (triangles or an edge list) in `T`, plain and meshopt-coded.
template <typename T>
int indexView(Buffer& buffer, std::span<const std::uint32_t> indices, std::size_t vertexCount, bool triangles) {
  const std::vector<T> plain = narrowed<T>(indices);
  std::vector<std::uint8_t> packed;
  if (triangles) {
    packed.resize(meshopt_encodeIndexBufferBound(plain.size(), vertexCount));
    packed.resize(meshopt_encodeIndexBuffer(packed.data(), packed.size(), plain.data(), plain.size()));
  } else {
    packed.resize(meshopt_encodeIndexSequenceBound(plain.size(), vertexCount));
    packed.resize(meshopt_encodeIndexSequence(packed.data(), packed.size(), plain.data(), plain.size()));
  }
  if (packed.empty() && !plain.empty())
    throw BakeError(ExitCode::Internal, kStage, "", "meshopt could not encode an index buffer");
  return buffer.view(bytesOf(plain), packed, plain.size(), sizeof(T), triangles ? "TRIANGLES" : "INDICES",
                     triangles ? kElementArrayBuffer : 0, false);
}

}  // namespace

QuantizedGlb encodeQuantizedMesh(const QuantizedMeshInput& mesh) {
  const std::size_t n = mesh.positions.size() / 3;
  if (n == 0 || mesh.indices.empty() || mesh.indices.size() % 3 != 0)
    throw BakeError(ExitCode::Internal, kStage, "", "a terrain tile without triangles");
  for (const std::uint32_t v : mesh.indices)
    if (v >= n) throw BakeError(ExitCode::Internal, kStage, "", "a triangle index out of range");

  // Quantisation box; a flat axis keeps a unit extent so the matrix stays invertible.
  std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (std::size_t v = 0; v < n; ++v)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], mesh.positions[3 * v + a]);
      hi[a] = std::max(hi[a], mesh.positions[3 * v + a]);
    }
  std::array<double, 3> extent{};
  for (int a = 0; a < 3; ++a) extent[a] = hi[a] > lo[a] ? hi[a] - lo[a] : 1.0;
  if (mesh.uniformScale) extent.fill(std::max({extent[0], extent[1], extent[2]}));

  // Positions: 4 x uint16 per vertex (the fourth is padding: meshopt wants 4-byte multiples).
  QuantizedGlb out;
  std::vector<std::uint16_t> q(4 * n, 0);
  std::array<int, 3> qmin{65535, 65535, 65535}, qmax{0, 0, 0};
  for (std::size_t v = 0; v < n; ++v) {
    double err2 = 0;
    for (int a = 0; a < 3; ++a) {
      const double t = (mesh.positions[3 * v + a] - lo[a]) / extent[a];
      const int k = std::clamp(static_cast<int>(std::lround(t * kSteps)), 0, 65535);
      q[4 * v + a] = static_cast<std::uint16_t>(k);
      qmin[a] = std::min(qmin[a], k);
      qmax[a] = std::max(qmax[a], k);
      const double back = lo[a] + k / kSteps * extent[a];
      err2 += (back - mesh.positions[3 * v + a]) * (back - mesh.positions[3 * v + a]);
    }
    out.maxQuantizationErrorM = std::max(out.maxQuantizationErrorM, std::sqrt(err2));
  }
  std::vector<std::uint8_t> packed(meshopt_encodeVertexBufferBound(n, 8));
  packed.resize(meshopt_encodeVertexBuffer(packed.data(), packed.size(), q.data(), n, 8));
  if (packed.empty()) throw BakeError(ExitCode::Internal, kStage, "", "meshopt could not encode the positions");

  Buffer buffer;
  json accessors = json::array();
  const int positionView = buffer.view(bytesOf(q), packed, n, 8, "ATTRIBUTES", kArrayBuffer, true);
  accessors.push_back({{"bufferView", positionView},
                       {"componentType", kUint16},
                       {"normalized", true},
                       {"count", n},
                       {"type", "VEC3"},
                       {"min", qmin},
                       {"max", qmax}});  // min and max are stored values
  const bool small = n < 65535;          // 16-bit indices (65535 itself is reserved as primitive restart)
  const int componentType = small ? kUint16 : kUint32;
  auto indexAccessor = [&](std::span<const std::uint32_t> idx, bool triangles) {
    const int view = small ? indexView<std::uint16_t>(buffer, idx, n, triangles)
                           : indexView<std::uint32_t>(buffer, idx, n, triangles);
    accessors.push_back(
        {{"bufferView", view}, {"componentType", componentType}, {"count", idx.size()}, {"type", "SCALAR"}});
    return static_cast<int>(accessors.size()) - 1;
  };
  const int indices = indexAccessor(mesh.indices, true);
  json edges = json::object();
  const char* names[4] = {"left", "bottom", "right", "top"};
  for (int s = 0; s < 4; ++s) {
    for (const std::uint32_t v : mesh.edges[s])
      if (v >= n) throw BakeError(ExitCode::Internal, kStage, "", "an edge index out of range");
    edges[names[s]] = mesh.edges[s].empty() ? -1 : indexAccessor(mesh.edges[s], false);
  }
  for (auto& [name, value] : edges.items())
    if (value == -1)
      throw BakeError(ExitCode::Internal, kStage, "", std::string("no vertex on the tile's ") + name + " edge");

  // The node: glTF y-up to 3D Tiles z-up undone (CesiumJS applies Y_UP_TO_Z_UP to it), the frame,
  // then the quantisation box. M = Z_UP_TO_Y_UP * frameToEcef * translate(lo) * scale(extent).
  ColumnMajor4 box{};
  for (int a = 0; a < 3; ++a) {
    box[a * 4 + a] = extent[a];
    box[12 + a] = lo[a];
  }
  box[15] = 1;
  const ColumnMajor4 zUpToYUp = {1, 0, 0, 0, 0, 0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1};  // (x, y, z) -> (x, z, -y)
  const ColumnMajor4 matrix = multiply(zUpToYUp, multiply(mesh.frameToEcef, box));

  json doc;
  doc["asset"] = {{"version", "2.0"}, {"generator", "clearroute-bake"}, {"extras", json::parse(mesh.extrasJson)}};
  doc["extensionsUsed"] = {"KHR_mesh_quantization", "EXT_meshopt_compression", "CESIUM_tile_edges"};
  doc["extensionsRequired"] = {"KHR_mesh_quantization", "EXT_meshopt_compression"};
  doc["scene"] = 0;
  doc["scenes"] = {{{"nodes", {0}}}};
  doc["nodes"] = {{{"name", "terrain"}, {"mesh", 0}, {"matrix", matrix}}};
  doc["materials"] = {
      {{"name", "terrain"}, {"pbrMetallicRoughness", {{"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}}}};
  const json primitive = {{"attributes", {{"POSITION", 0}}},
                          {"indices", indices},
                          {"material", 0},
                          {"mode", 4},
                          {"extensions", {{"CESIUM_tile_edges", edges}}}};
  doc["meshes"] = json::array({{{"name", "terrain"}, {"primitives", json::array({primitive})}}});
  doc["accessors"] = accessors;
  doc["bufferViews"] = buffer.views;
  doc["buffers"] = {{{"byteLength", buffer.bin.size()}}};
  out.glb = composeGlb(doc.dump(), buffer.bin);
  return out;
}

}  // namespace clearroute::bake
