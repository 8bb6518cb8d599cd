#include "encode_meshopt.h"

#include "bake_error.h"

#include <meshoptimizer.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

namespace clearroute::bake {
namespace {

using nlohmann::json;

constexpr const char* kStage = "encode_meshopt";

[[noreturn]] void fail(const std::string& context, const std::string& what) {
  throw BakeError(ExitCode::Internal, kStage, "", what, context);
}

// The extension's names of the modes and filters, in the enums' order.
const char* modeName(MeshoptMode m) {
  constexpr const char* kNames[] = {"ATTRIBUTES", "TRIANGLES", "INDICES"};
  return kNames[static_cast<int>(m)];
}
const char* filterName(MeshoptFilter f) {
  constexpr const char* kNames[] = {"NONE", "OCTAHEDRAL", "EXPONENTIAL"};
  return kNames[static_cast<int>(f)];
}

// EXT_meshopt_compression requires index codec version 1 (headers 0xe1 and 0xd1); meshoptimizer
// 0.18 writes version 0 unless told otherwise, through a process-wide setting. Set once, before
// the first index stream (a function-local static is initialised exactly once, thread-safely).
void useIndexCodecVersion1() {
  static const bool set = [] {
    meshopt_encodeIndexVersion(1);
    return true;
  }();
  (void)set;
}

// The triangle codec keeps the triangles and their order but may rotate a triangle's three
// indices (the winding stays): (a, b, c) may come back as (b, c, a) or (c, a, b).
bool sameTriangles(const std::vector<std::uint8_t>& decoded, const std::vector<std::uint32_t>& source,
                   std::size_t stride) {
  auto at = [&](std::size_t k) {
    std::uint32_t v = 0;
    if (stride == 2) {
      std::uint16_t narrow;
      std::memcpy(&narrow, decoded.data() + k * 2, 2);
      v = narrow;
    } else {
      std::memcpy(&v, decoded.data() + k * 4, 4);
    }
    return v;
  };
  for (std::size_t t = 0; t + 2 < source.size(); t += 3) {
    const std::uint32_t a = source[t], b = source[t + 1], c = source[t + 2];
    const std::uint32_t x = at(t), y = at(t + 1), z = at(t + 2);
    if (!((x == a && y == b && z == c) || (x == b && y == c && z == a) || (x == c && y == a && z == b))) return false;
  }
  return true;
}

}  // namespace

int appendMeshoptView(GltfAppender& out, std::span<const std::uint8_t> data, std::size_t count, std::size_t stride,
                      MeshoptMode mode, MeshoptFilter filter, int target, const std::string& context) {
  if (data.size() != count * stride) fail(context, "meshopt: data size is not count x stride");
  const bool indices = mode != MeshoptMode::Attributes;
  if (indices ? (stride != 2 && stride != 4) : (stride % 4 != 0 || stride > 256 || stride == 0))
    fail(context, "meshopt: byteStride not allowed for this mode");
  if (indices && filter != MeshoptFilter::None) fail(context, "meshopt: index data takes no filter");
  if (mode == MeshoptMode::Triangles && count % 3 != 0) fail(context, "meshopt: triangle count not a multiple of 3");

  // The index codecs read indices as 32-bit values, and their bounds want the vertex count.
  std::vector<std::uint32_t> wide;
  std::size_t vertices = 0;
  if (indices) {
    wide.resize(count);
    for (std::size_t k = 0; k < count; ++k) {
      if (stride == 2) {
        std::uint16_t v;
        std::memcpy(&v, data.data() + k * 2, 2);
        wide[k] = v;
      } else {
        std::memcpy(&wide[k], data.data() + k * 4, 4);
      }
      vertices = std::max<std::size_t>(vertices, std::size_t{wide[k]} + 1);
    }
    useIndexCodecVersion1();
  }
  std::vector<std::uint8_t> stream;
  std::size_t size = 0;
  std::vector<std::uint8_t> back(data.size());
  int decoded = -1;
  if (mode == MeshoptMode::Attributes) {
    stream.resize(meshopt_encodeVertexBufferBound(count, stride));
    size = meshopt_encodeVertexBuffer(stream.data(), stream.size(), data.data(), count, stride);
    decoded = meshopt_decodeVertexBuffer(back.data(), count, stride, stream.data(), size);
  } else if (mode == MeshoptMode::Triangles) {
    stream.resize(meshopt_encodeIndexBufferBound(count, vertices));
    size = meshopt_encodeIndexBuffer(stream.data(), stream.size(), wide.data(), count);
    decoded = meshopt_decodeIndexBuffer(back.data(), count, stride, stream.data(), size);
  } else {
    stream.resize(meshopt_encodeIndexSequenceBound(count, vertices));
    size = meshopt_encodeIndexSequence(stream.data(), stream.size(), wide.data(), count);
    decoded = meshopt_decodeIndexSequence(back.data(), count, stride, stream.data(), size);
  }
  bool same = std::equal(back.begin(), back.end(), data.begin());
  if (!same && decoded == 0 && mode == MeshoptMode::Triangles) same = sameTriangles(back, wide, stride);
  if (size == 0 || decoded != 0 || !same)
    fail(context, std::string("meshopt: the ") + modeName(mode) + " stream does not round-trip");
  const std::uint8_t header = mode == MeshoptMode::Attributes ? 0xa0 : mode == MeshoptMode::Triangles ? 0xe1 : 0xd1;
  if (stream[0] != header) fail(context, "meshopt: unexpected codec version (header byte)");

  const std::size_t offset = out.append(stream.data(), size);
  json ext = {{"buffer", 0},          {"byteOffset", offset}, {"byteLength", size},
              {"byteStride", stride}, {"count", count},       {"mode", modeName(mode)}};
  if (filter != MeshoptFilter::None) ext["filter"] = filterName(filter);
  // Index views carry no byteStride (glTF allows it for vertex attributes only).
  return out.fallbackView(data.size(), indices ? 0 : stride, target, {{"EXT_meshopt_compression", ext}});
}

int appendLatticePositions(GltfAppender& out, std::span<const float> xyz, double stepM, const std::string& context) {
  int exponent = 0;
  if (!(stepM > 0) || std::frexp(stepM, &exponent) != 0.5)
    fail(context, "meshopt: the lattice step is not a power of two");
  exponent -= 1;  // stepM = 2^exponent
  if (exponent < -100 || exponent > 100)
    fail(context, "meshopt: the lattice step is outside the EXPONENTIAL filter's range");
  const std::size_t n = xyz.size() / 3;
  constexpr double kMaxMantissa = 8388607;  // 2^23 - 1: a signed 24-bit mantissa
  std::vector<std::uint32_t> words(n * 3);
  std::array<float, 3> lo{std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                          std::numeric_limits<float>::max()};
  std::array<float, 3> hi{-lo[0], -lo[1], -lo[2]};
  for (std::size_t k = 0; k < n * 3; ++k) {
    const double steps = std::ldexp(static_cast<double>(xyz[k]), -exponent);
    if (steps != std::round(steps)) fail(context, "meshopt: a position is not a lattice point");
    if (std::abs(steps) > kMaxMantissa) fail(context, "meshopt: the tile spans more than 2^23 lattice steps");
    const auto mantissa = static_cast<std::int32_t>(steps);
    words[k] = (static_cast<std::uint32_t>(exponent) << 24) | (static_cast<std::uint32_t>(mantissa) & 0xffffffu);
    lo[k % 3] = std::min(lo[k % 3], xyz[k]);
    hi[k % 3] = std::max(hi[k % 3], xyz[k]);
  }
  // The filter must give the floats back exactly (2^e * m is exact for a 24-bit m).
  std::vector<std::uint32_t> check = words;
  meshopt_decodeFilterExp(check.data(), n * 3, 4);
  if (n > 0 && std::memcmp(check.data(), xyz.data(), n * 3 * sizeof(float)) != 0)
    fail(context, "meshopt: the EXPONENTIAL filter does not give the positions back exactly");
  const auto* bytes = reinterpret_cast<const std::uint8_t*>(words.data());
  const int view = appendMeshoptView(out, {bytes, words.size() * 4}, n, 12, MeshoptMode::Attributes,
                                     MeshoptFilter::Exponential, kGltfArrayBuffer, context);
  const int a = out.accessor(view, kGltfFloat, n, "VEC3");
  nlohmann::json& accessor = out.document()["accessors"][static_cast<std::size_t>(a)];
  accessor["min"] = lo;
  accessor["max"] = hi;
  return a;
}

int appendOctahedralNormals(GltfAppender& out, std::span<const float> xyz, int bits, const std::string& context) {
  if (bits < 4 || bits > 16) fail(context, "meshopt: octahedral normals take 4 to 16 bits");
  const std::size_t n = xyz.size() / 3;
  std::vector<float> xyzw(n * 4, 0.0f);
  for (std::size_t k = 0; k < n; ++k)
    for (int c = 0; c < 3; ++c) xyzw[k * 4 + static_cast<std::size_t>(c)] = xyz[k * 3 + static_cast<std::size_t>(c)];
  const std::size_t stride = bits <= 8 ? 4 : 8;
  std::vector<std::uint8_t> filtered(n * stride);
  meshopt_encodeFilterOct(filtered.data(), n, stride, bits, xyzw.data());
  // The fourth component is ignored by the VEC3 accessor; meshopt_encodeFilterOct writes w = 0.
  const int view = appendMeshoptView(out, filtered, n, stride, MeshoptMode::Attributes, MeshoptFilter::Octahedral,
                                     kGltfArrayBuffer, context);
  const int a = out.accessor(view, stride == 4 ? kGltfInt8 : kGltfInt16, n, "VEC3");
  out.document()["accessors"][static_cast<std::size_t>(a)]["normalized"] = true;
  return a;
}

int appendAttribute(GltfAppender& out, std::span<const std::uint8_t> data, std::size_t count, std::size_t stride,
                    int componentType, const char* type, bool normalized, const std::string& context) {
  const int view =
      appendMeshoptView(out, data, count, stride, MeshoptMode::Attributes, MeshoptFilter::None, kGltfArrayBuffer, context);
  const int a = out.accessor(view, componentType, count, type);
  if (normalized) out.document()["accessors"][static_cast<std::size_t>(a)]["normalized"] = true;
  return a;
}

int appendTexcoords(GltfAppender& out, std::span<const std::uint16_t> uv, const std::string& context) {
  const auto* bytes = reinterpret_cast<const std::uint8_t*>(uv.data());
  return appendAttribute(out, {bytes, uv.size() * 2}, uv.size() / 2, 4, kGltfUint16, "VEC2", true, context);
}

int appendTriangles(GltfAppender& out, std::span<const std::uint32_t> indices, std::size_t vertexCount,
                    const std::string& context) {
  for (const std::uint32_t v : indices)
    if (v >= vertexCount) fail(context, "meshopt: a triangle index is out of range");
  const bool narrow = vertexCount <= 65536;
  int view = 0;
  if (narrow) {
    std::vector<std::uint16_t> small(indices.begin(), indices.end());
    const auto* bytes = reinterpret_cast<const std::uint8_t*>(small.data());
    view = appendMeshoptView(out, {bytes, small.size() * 2}, small.size(), 2, MeshoptMode::Triangles,
                             MeshoptFilter::None, kGltfElementArrayBuffer, context);
  } else {
    const auto* bytes = reinterpret_cast<const std::uint8_t*>(indices.data());
    view = appendMeshoptView(out, {bytes, indices.size() * 4}, indices.size(), 4, MeshoptMode::Triangles,
                             MeshoptFilter::None, kGltfElementArrayBuffer, context);
  }
  return out.accessor(view, narrow ? kGltfUint16 : kGltfUint32, indices.size(), "SCALAR");
}

int appendIndexSequence(GltfAppender& out, std::span<const std::uint32_t> indices, int target, const std::string& context) {
  const auto* bytes = reinterpret_cast<const std::uint8_t*>(indices.data());
  const int view = appendMeshoptView(out, {bytes, indices.size() * 4}, indices.size(), 4, MeshoptMode::Indices,
                                     MeshoptFilter::None, target, context);
  return out.accessor(view, kGltfUint32, indices.size(), "SCALAR");
}

void finishMeshoptDocument(json& doc, const GltfAppender& out) {
  json& buffers = doc["buffers"];
  while (buffers.size() < static_cast<std::size_t>(GltfAppender::kFallbackBuffer))
    buffers.push_back({{"byteLength", 0}});
  buffers.push_back({{"byteLength", std::max<std::size_t>(out.fallbackBytes(), 1)},
                     {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}});
  for (const char* name : {"EXT_meshopt_compression", "KHR_mesh_quantization"}) {
    doc["extensionsUsed"].push_back(name);
    doc["extensionsRequired"].push_back(name);
  }
}

}  // namespace clearroute::bake
