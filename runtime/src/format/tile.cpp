// The one reader of clearroute tiles (schemas/tile-format.md), Draco and meshopt coded. The
// bake's tests and the runtime both decode through here. Safe on untrusted bytes: every index and
// length is checked, every number read from the JSON is type- and range-checked (json_read.h),
// every decoded position is finite and bounded (tile.h), and no exception escapes.
#include "format/json_read.h"

#include <clearroute/glb.h>
#include <clearroute/tile.h>

#include <draco/attributes/attribute_octahedron_transform.h>
#include <draco/attributes/attribute_quantization_transform.h>
#include <draco/compression/attributes/normal_compression_utils.h>
#include <draco/compression/decode.h>
#include <draco/core/quantization_utils.h>
#include <meshoptimizer.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <limits>
#include <map>
#include <type_traits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace clearroute {
namespace {

using nlohmann::json;
namespace jr = json_read;

// Largest index or length a glTF JSON field may give (the GLB container is at most 4 GB).
constexpr std::size_t kMaxJsonIndex = std::size_t{1} << 32;

// glTF y-up (x, y, z) = (east, up, -north) back to ENU, in place.
void yUpToEnu(std::vector<float>& xyz) {
  for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) {
    const float up = xyz[i + 1];
    xyz[i + 1] = -xyz[i + 2];
    xyz[i + 2] = up;
  }
}

// Copies one decoded Draco attribute into a flat float array with `dims` values per point.
// The decoder runs with Draco's attribute transforms skipped (SetSkipAttributeTransform), so a
// quantised attribute arrives as its portable integers and is dequantised here in one pass per
// point, with the very float expressions of Draco's AttributeQuantizationTransform
// (q * (range / (2^bits - 1)) + min, via draco::Dequantizer) and AttributeOctahedronTransform
// (OctahedronToolBox): bit-identical to Draco's own output. Together with the axis swap done in
// the same pass, this replaced Draco's per-value buffer writes and a per-point ConvertValue copy:
// 300 -> 250 ns per vertex on format 1 tiles. Anything else (unquantised data) goes through
// Draco's generic conversion. toEnu: the values are glTF y-up vectors (POSITION, NORMAL), written
// out as ENU (x, -z, y).
bool copyAttribute(const draco::Mesh& mesh, int uniqueId, int dims, bool toEnu, std::vector<float>& out,
                   ErrorList& errors, const char* name) {
  const draco::PointAttribute* attr = mesh.GetAttributeByUniqueId(static_cast<uint32_t>(uniqueId));
  if (attr == nullptr) {
    errors.addError(std::string("tile: Draco data has no usable ") + name + " attribute");
    return false;
  }
  const std::size_t n = mesh.num_points();
  out.resize(n * static_cast<std::size_t>(dims));
  const draco::AttributeTransformData* transform = attr->GetAttributeTransformData();
  const int components = attr->num_components();
  const bool portable =
      transform != nullptr && attr->data_type() == draco::DT_INT32 &&
      attr->byte_stride() == static_cast<std::int64_t>(sizeof(std::int32_t)) * components &&
      attr->buffer() != nullptr &&
      attr->buffer()->data_size() >= attr->size() * sizeof(std::int32_t) * static_cast<std::size_t>(components);
  auto valueIndex = [&](std::size_t p) {
    return attr->mapped_index(draco::PointIndex(static_cast<uint32_t>(p))).value();
  };
  auto fail = [&] {
    errors.addError(std::string("tile: cannot read ") + name + " values");
    return false;
  };
  if (portable && transform->transform_type() == draco::ATTRIBUTE_QUANTIZATION_TRANSFORM && components == dims) {
    draco::AttributeQuantizationTransform quantization;
    draco::Dequantizer dequantizer;
    if (!quantization.InitFromAttribute(*attr) || quantization.quantization_bits() < 1 ||
        quantization.quantization_bits() > 30 ||
        !dequantizer.Init(quantization.range(), (std::int32_t{1} << quantization.quantization_bits()) - 1))
      return fail();
    const auto* q = reinterpret_cast<const std::int32_t*>(attr->GetAddress(draco::AttributeValueIndex(0)));
    float minValue[3] = {0, 0, 0};
    for (int c = 0; c < dims; ++c) minValue[c] = quantization.min_value(c);
    if (dims == 3 && toEnu) {
      for (std::size_t p = 0; p < n; ++p) {
        const std::size_t v = valueIndex(p);
        if (v >= attr->size()) return fail();
        const std::int32_t* qv = q + v * 3;
        out[p * 3] = dequantizer.DequantizeFloat(qv[0]) + minValue[0];
        out[p * 3 + 1] = -(dequantizer.DequantizeFloat(qv[2]) + minValue[2]);
        out[p * 3 + 2] = dequantizer.DequantizeFloat(qv[1]) + minValue[1];
      }
      return true;
    }
    for (std::size_t p = 0; p < n; ++p) {
      const std::size_t v = valueIndex(p);
      if (v >= attr->size()) return fail();
      for (int c = 0; c < dims; ++c)
        out[p * static_cast<std::size_t>(dims) + static_cast<std::size_t>(c)] =
            dequantizer.DequantizeFloat(q[v * static_cast<std::size_t>(dims) + static_cast<std::size_t>(c)]) +
            minValue[c];
    }
    if (toEnu) yUpToEnu(out);
    return true;
  }
  if (portable && transform->transform_type() == draco::ATTRIBUTE_OCTAHEDRON_TRANSFORM && components == 2 &&
      dims == 3) {
    draco::AttributeOctahedronTransform octahedron;
    draco::OctahedronToolBox toolBox;
    if (!octahedron.InitFromAttribute(*attr) || !toolBox.SetQuantizationBits(octahedron.quantization_bits()))
      return fail();
    const auto* q = reinterpret_cast<const std::int32_t*>(attr->GetAddress(draco::AttributeValueIndex(0)));
    const std::int32_t maxValue = toolBox.max_quantized_value();
    for (std::size_t p = 0; p < n; ++p) {
      const std::size_t v = valueIndex(p);
      if (v >= attr->size()) return fail();
      const std::int32_t s = q[v * 2], t = q[v * 2 + 1];
      if (s < 0 || t < 0 || s > maxValue || t > maxValue) return fail();  // outside the octahedron's square
      float xyz[3];
      toolBox.QuantizedOctahedralCoordsToUnitVector(s, t, xyz);
      out[p * 3] = xyz[0];
      out[p * 3 + 1] = toEnu ? -xyz[2] : xyz[1];
      out[p * 3 + 2] = toEnu ? xyz[1] : xyz[2];
    }
    return true;
  }
  if (transform != nullptr && attr->data_type() == draco::DT_INT32) return fail();  // an unknown transform
  if (components != dims) return fail();
  // Unquantised data must be 32-bit floats, as glTF has them: Draco's generic conversion from
  // other types reads e.g. a DT_BOOL byte of 128 as a bool (undefined behaviour; found by
  // tests/fuzz/fuzz_tile_reader, kept in tests/fuzz/regressions/tile_reader).
  if (attr->data_type() != draco::DT_FLOAT32) {
    errors.addError(std::string("tile: ") + name + " values are neither quantised nor 32-bit floats");
    return false;
  }
  for (std::size_t p = 0; p < n; ++p) {
    const auto index = attr->mapped_index(draco::PointIndex(static_cast<uint32_t>(p)));
    bool converted = false;
    if (dims == 3) {
      converted = attr->ConvertValue<float, 3>(index, out.data() + p * 3);
    } else if (dims == 2) {
      converted = attr->ConvertValue<float, 2>(index, out.data() + p * 2);
    }
    if (!converted) return fail();
  }
  if (toEnu) yUpToEnu(out);
  return true;
}

std::span<const std::uint8_t> bufferViewBytes(const json& doc, std::size_t view, std::span<const std::uint8_t> bin,
                                              ErrorList& errors) {
  const auto& views = doc.at("bufferViews");
  if (view >= views.size()) {
    errors.addError("tile: bufferView index out of range");
    return {};
  }
  const auto& v = views[view];
  if (v.contains("buffer") && jr::count(v["buffer"], kMaxJsonIndex, "bufferView buffer") != 0) {
    errors.addError("tile: bufferView refers to an external buffer");
    return {};
  }
  const std::size_t offset = v.contains("byteOffset") ? jr::count(v["byteOffset"], kMaxJsonIndex, "byteOffset") : 0;
  const std::size_t length = jr::count(v.at("byteLength"), kMaxJsonIndex, "byteLength");
  if (offset > bin.size() || length > bin.size() - offset) {
    errors.addError("tile: bufferView runs past the binary chunk");
    return {};
  }
  return bin.subspan(offset, length);
}

// Sizes a buffer the decoder then overwrites whole. A buffer too small is freed before the new
// one is allocated, not copied into it: its old contents are not needed, and the heap can reuse
// its memory (fewer fresh pages to fault in).
template <typename T>
void resizeForOverwrite(std::vector<T>& v, std::size_t n) {
  if (v.capacity() < n) {
    v = std::vector<T>();
    v.reserve(n);
  }
  v.resize(n);
}

// UNSIGNED_SHORT normalised texture coordinates to floats (glTF: c / 65535, as a multiplication
// by the reciprocal: within an ulp of the division), as both codecs store them.
void texcoordsFromUnorm16(std::span<const std::uint16_t> uv, std::vector<float>& out) {
  resizeForOverwrite(out, uv.size());
  for (std::size_t k = 0; k < uv.size(); ++k) out[k] = static_cast<float>(uv[k]) * (1.0f / 65535.0f);
}

// One bufferView compressed with EXT_meshopt_compression: its compressed bytes and their layout.
struct MeshoptView {
  std::span<const std::uint8_t> bytes;
  std::size_t count = 0, stride = 0;
  std::string mode, filter;
};

// The view behind accessor `index` of a meshopt primitive, checked against the spec
// (EXT_meshopt_compression: strides per mode and filter, byteLength = byteStride * count) and
// against the accessor (`componentType`, `components`, the count, no byte offset), with a count
// the compressed bytes can plausibly hold (the attribute codec spends at least a byte per 64
// elements and byte of stride, the triangle codec a byte per triangle), so that a lying count
// cannot make the reader allocate much more than the tile's own size.
bool meshoptAccessor(const json& doc, std::span<const std::uint8_t> bin, std::size_t index, int componentType,
                     int components, const char* name, MeshoptView& out, ErrorList& errors) {
  auto fail = [&](const std::string& why) {
    errors.addError(std::string("tile: meshopt ") + name + ": " + why);
    return false;
  };
  const auto& accessors = doc.at("accessors");
  if (index >= accessors.size()) return fail("accessor index out of range");
  const auto& a = accessors[index];
  static const std::map<std::string, int> kComponents = {{"SCALAR", 1}, {"VEC2", 2}, {"VEC3", 3}, {"VEC4", 4}};
  const auto type = kComponents.find(a.at("type").get<std::string>());
  if (jr::small(a.at("componentType"), 0, 1 << 16, "componentType") != componentType || type == kComponents.end() ||
      type->second != components || !a.contains("bufferView") ||
      (a.contains("byteOffset") && jr::count(a["byteOffset"], kMaxJsonIndex, "byteOffset") != 0))
    return fail("unexpected accessor layout");
  const auto& views = doc.at("bufferViews");
  const std::size_t viewIndex = jr::count(a.at("bufferView"), kMaxJsonIndex, "bufferView");
  if (viewIndex >= views.size()) return fail("bufferView index out of range");
  const auto& view = views[viewIndex];
  if (!view.contains("extensions") || !view["extensions"].contains("EXT_meshopt_compression"))
    return fail("the bufferView is not meshopt-compressed");
  const auto& ext = view["extensions"]["EXT_meshopt_compression"];
  if (!ext.contains("buffer") || jr::count(ext["buffer"], kMaxJsonIndex, "buffer") != 0)
    return fail("compressed data outside the binary chunk");
  const std::size_t offset =
      ext.contains("byteOffset") ? jr::count(ext["byteOffset"], std::size_t{1} << 40, "byteOffset") : 0;
  const std::size_t length = jr::count(ext.at("byteLength"), std::size_t{1} << 40, "byteLength");
  if (offset > bin.size() || length > bin.size() - offset) return fail("compressed data runs past the binary chunk");
  out.bytes = bin.subspan(offset, length);
  out.count = jr::count(ext.at("count"), std::size_t{1} << 40, "count");
  out.stride = jr::count(ext.at("byteStride"), 1 << 16, "byteStride");
  out.mode = ext.at("mode").get<std::string>();
  out.filter = ext.value("filter", std::string("NONE"));
  const bool indices = out.mode == "TRIANGLES" || out.mode == "INDICES";
  if (!indices && out.mode != "ATTRIBUTES") return fail("unknown mode " + out.mode);
  if (indices ? ((out.stride != 2 && out.stride != 4) || out.filter != "NONE")
              : (out.stride == 0 || out.stride % 4 != 0 || out.stride > 256))
    return fail("byteStride or filter not allowed for mode " + out.mode);
  if (out.filter != "NONE" && out.filter != "OCTAHEDRAL" && out.filter != "EXPONENTIAL")
    return fail("unsupported filter " + out.filter);
  if ((out.filter == "OCTAHEDRAL" && out.stride != 4 && out.stride != 8) ||
      (out.mode == "TRIANGLES" && out.count % 3 != 0))
    return fail("layout not allowed by EXT_meshopt_compression");
  if (jr::count(view.at("byteLength"), std::size_t{1} << 40, "byteLength") != out.stride * out.count ||
      (view.contains("byteStride") && jr::count(view["byteStride"], 1 << 16, "byteStride") != out.stride))
    return fail("bufferView and extension disagree on the layout");
  if (jr::count(a.at("count"), std::size_t{1} << 40, "count") != out.count)
    return fail("accessor and extension counts differ");
  const std::size_t plausible = out.mode == "ATTRIBUTES" ? (length * 64 / out.stride + 64) : length * 3;
  if (out.count > kMaxTileElements || out.count > plausible) return fail("element count is implausibly large");
  return true;
}

// An accessor of the landmark and road primitives in a meshopt tile: its view decoded into `out`,
// tightly packed (byteStride = the element's size; EXPONENTIAL filter for float data only).
template <typename T>
bool readMeshoptAccessor(const json& doc, std::span<const std::uint8_t> bin, std::size_t index, int componentType,
                         int components, std::vector<T>& out, ErrorList& errors) {
  const std::string name = "accessor " + std::to_string(index);
  MeshoptView v;
  if (!meshoptAccessor(doc, bin, index, componentType, components, name.c_str(), v, errors)) return false;
  const std::size_t element = sizeof(T) * static_cast<std::size_t>(components);
  const bool attributes = v.mode == "ATTRIBUTES";
  if (v.stride != element || (v.filter == "EXPONENTIAL" && !std::is_same_v<T, float>) || v.filter == "OCTAHEDRAL" ||
      (!attributes && components != 1)) {
    errors.addError("tile: meshopt " + name + ": unexpected layout");
    return false;
  }
  out.resize(v.count * static_cast<std::size_t>(components));
  const int rc = attributes ? meshopt_decodeVertexBuffer(out.data(), v.count, v.stride, v.bytes.data(), v.bytes.size())
                 : v.mode == "INDICES"
                     ? meshopt_decodeIndexSequence(out.data(), v.count, sizeof(T), v.bytes.data(), v.bytes.size())
                     : meshopt_decodeIndexBuffer(out.data(), v.count, sizeof(T), v.bytes.data(), v.bytes.size());
  if (rc != 0) {
    errors.addError("tile: meshopt " + name + " stream is malformed");
    return false;
  }
  if (v.filter == "EXPONENTIAL") meshopt_decodeFilterExp(out.data(), v.count, v.stride);
  return true;
}

// Reads an accessor as `components` values of type T per element: plain, or compressed with
// EXT_meshopt_compression (readMeshoptAccessor). Checks type, count and that every byte lies
// inside its bufferView and the binary chunk.
template <typename T>
bool readAccessor(const json& doc, std::span<const std::uint8_t> bin, std::size_t index, int componentType,
                  int components, std::vector<T>& out, ErrorList& errors) {
  const auto& accessors = doc.at("accessors");
  if (index >= accessors.size()) {
    errors.addError("tile: accessor index out of range");
    return false;
  }
  const auto& a = accessors[index];
  const auto& views = doc.at("bufferViews");
  // Checked like every JSON number the reader takes (json_read.h): value() would cast a
  // bufferView of 4e25 to an integer, which is undefined (the tile reader's fuzzer found it).
  const std::size_t view =
      a.contains("bufferView") ? jr::count(a["bufferView"], kMaxJsonIndex, "bufferView") : views.size();
  if (view < views.size() && views[view].contains("extensions") &&
      views[view]["extensions"].contains("EXT_meshopt_compression"))
    return readMeshoptAccessor(doc, bin, index, componentType, components, out, errors);
  static const std::map<std::string, int> kComponents = {{"SCALAR", 1}, {"VEC2", 2}, {"VEC3", 3}, {"VEC4", 4}};
  const auto type = kComponents.find(a.at("type").get<std::string>());
  if (jr::small(a.at("componentType"), 0, 1 << 30, "componentType") != componentType || type == kComponents.end() ||
      type->second != components || !a.contains("bufferView")) {
    errors.addError("tile: accessor " + std::to_string(index) + " has an unexpected type");
    return false;
  }
  const std::size_t count = jr::count(a.at("count"), kMaxJsonIndex, "accessor count");
  const auto bytes = bufferViewBytes(doc, jr::count(a.at("bufferView"), kMaxJsonIndex, "bufferView"), bin, errors);
  const std::size_t offset = a.contains("byteOffset") ? jr::count(a["byteOffset"], kMaxJsonIndex, "byteOffset") : 0;
  const std::size_t element = sizeof(T) * static_cast<std::size_t>(components);
  if (errors.hasErrors() || count > (bytes.size() - std::min(offset, bytes.size())) / element) {
    errors.addError("tile: accessor " + std::to_string(index) + " runs past its bufferView");
    return false;
  }
  out.resize(count * static_cast<std::size_t>(components));
  if (!out.empty()) std::memcpy(out.data(), bytes.data() + offset, count * element);
  return true;
}

// Overlay points as the tile's frame holds them: format 4 and up store them as they are (ECEF
// offsets), formats 1 to 3 as glTF y-up ENU, turned back to z up here. checkOverlay checks
// them (finite, near the tile's box) once the tile is complete.
std::vector<std::array<float, 3>> framePoints(const std::vector<float>& gltf, bool yUp) {
  std::vector<std::array<float, 3>> points(gltf.size() / 3);
  for (std::size_t k = 0; k < points.size(); ++k)
    points[k] = yUp ? std::array<float, 3>{gltf[k * 3], -gltf[k * 3 + 2], gltf[k * 3 + 1]}
                    : std::array<float, 3>{gltf[k * 3], gltf[k * 3 + 1], gltf[k * 3 + 2]};
  return points;
}

std::uint64_t fromLimbs(const std::vector<std::uint16_t>& limbs, std::size_t k) {
  std::uint64_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 16) | limbs[k * 4 + static_cast<std::size_t>(i)];
  return v;
}

// The landmark and road nodes (schemas/tile-format.md), recognised by their mesh names.
// Their accessors are read into the workspace's scratch vectors, reused from tile to tile.
void decodeOverlay(const json& doc, std::span<const std::uint8_t> bin, TileMesh& tile, TileDecodeWorkspace& workspace,
                   ErrorList& errors) {
  constexpr int kFloat = 5126, kUint32 = 5125, kUint16 = 5123, kUint8 = 5121;
  const bool yUp = tile.formatVersion < 4;  // format 4 points are ECEF offsets
  if (!doc.contains("meshes")) return;
  for (const auto& mesh : doc["meshes"]) {
    const std::string name = mesh.value("name", std::string{});
    const auto& prim = mesh.at("primitives").at(0);
    const auto& attrs = prim.at("attributes");
    auto attr = [&](const char* semantic) { return jr::count(attrs.at(semantic), kMaxJsonIndex, semantic); };
    auto indices = [&] { return jr::count(prim.at("indices"), kMaxJsonIndex, "indices"); };
    std::vector<float>& pos = workspace.points;
    std::vector<std::uint16_t>&a = workspace.limbs[0], &b = workspace.limbs[1], &c = workspace.limbs[2];
    std::vector<std::uint8_t>& info = workspace.info;
    std::vector<std::uint32_t>& idx = workspace.lineIndices;
    if (name == "terrain_landmarks") {
      if (!readAccessor(doc, bin, attr("POSITION"), kFloat, 3, pos, errors) ||
          !readAccessor(doc, bin, attr("_LANDMARK_ID"), kUint16, 4, a, errors) ||
          !readAccessor(doc, bin, attr("_VIEW_MASK_LO"), kUint16, 4, b, errors) ||
          !readAccessor(doc, bin, attr("_VIEW_MASK_HI"), kUint16, 4, c, errors))
        return;
      const auto points = framePoints(pos, yUp);
      if (a.size() != points.size() * 4 || b.size() != a.size() || c.size() != a.size()) {
        errors.addError("tile: terrain landmark attributes disagree in count");
        return;
      }
      tile.terrainLandmarks.reserve(tile.terrainLandmarks.size() + points.size());
      for (std::size_t k = 0; k < points.size(); ++k) {
        const std::uint64_t lo = fromLimbs(b, k), hi = fromLimbs(c, k);
        tile.terrainLandmarks.push_back({fromLimbs(a, k),
                                         points[k],
                                         {static_cast<std::uint32_t>(lo), static_cast<std::uint32_t>(lo >> 32),
                                          static_cast<std::uint32_t>(hi), static_cast<std::uint32_t>(hi >> 32)}});
      }
    } else if (name == "road_landmarks") {
      if (!readAccessor(doc, bin, attr("POSITION"), kFloat, 3, pos, errors) ||
          !readAccessor(doc, bin, attr("_LANDMARK_ID"), kUint16, 4, a, errors) ||
          !readAccessor(doc, bin, attr("_OSM_WAY"), kUint16, 4, b, errors) ||
          !readAccessor(doc, bin, attr("_OSM_NODE"), kUint16, 4, c, errors) ||
          !readAccessor(doc, bin, attr("_LANDMARK_INFO"), kUint8, 4, info, errors))
        return;
      const auto points = framePoints(pos, yUp);
      if (a.size() != points.size() * 4 || b.size() != a.size() || c.size() != a.size() || info.size() != a.size()) {
        errors.addError("tile: road landmark attributes disagree in count");
        return;
      }
      tile.roadLandmarks.reserve(tile.roadLandmarks.size() + points.size());
      for (std::size_t k = 0; k < points.size(); ++k) {
        const std::uint8_t kind = info[k * 4];
        if (kind < 1 || kind > 4) {
          errors.addError("tile: unknown road landmark kind " + std::to_string(kind));
          return;
        }
        tile.roadLandmarks.push_back({fromLimbs(a, k), points[k], static_cast<RoadLandmarkKind>(kind),
                                      static_cast<RoadClass>(info[k * 4 + 1]),
                                      static_cast<std::int64_t>(fromLimbs(b, k)),
                                      static_cast<std::int64_t>(fromLimbs(c, k)), info[k * 4 + 2] != 0});
      }
    } else if (name == "landmark_links") {
      if (!readAccessor(doc, bin, indices(), kUint32, 1, idx, errors)) return;
      for (std::size_t k = 0; k + 1 < idx.size(); k += 2) tile.landmarkLinks.push_back({idx[k], idx[k + 1]});
    } else if (name.rfind("roads_", 0) == 0) {
      if (!readAccessor(doc, bin, attr("POSITION"), kFloat, 3, pos, errors) ||
          !readAccessor(doc, bin, attr("_OSM_WAY"), kUint16, 4, b, errors) ||
          !readAccessor(doc, bin, attr("_ROAD_INFO"), kUint8, 4, info, errors) ||
          !readAccessor(doc, bin, indices(), kUint32, 1, idx, errors))
        return;
      const auto points = framePoints(pos, yUp);
      if (b.size() != points.size() * 4 || info.size() != b.size()) {
        errors.addError("tile: road attributes disagree in count");
        return;
      }
      // Pieces are stored one after another; a segment that does not continue the previous one
      // starts a new piece.
      for (std::size_t k = 0; k + 1 < idx.size(); k += 2) {
        const std::uint32_t from = idx[k], to = idx[k + 1];
        if (from >= points.size() || to >= points.size()) {
          errors.addError("tile: road index out of range");
          return;
        }
        if (tile.roads.empty() || k == 0 || idx[k - 1] != from) {
          tile.roads.push_back({static_cast<std::int64_t>(fromLimbs(b, from)),
                                static_cast<RoadClass>(info[from * 4]),
                                info[from * 4 + 1],
                                {points[from]}});
        }
        tile.roads.back().points.push_back(points[to]);
      }
    }
  }
  for (const auto& link : tile.landmarkLinks)
    if (link[0] >= tile.roadLandmarks.size() || link[1] >= tile.roadLandmarks.size()) {
      errors.addError("tile: landmark link index out of range");
      return;
    }
}

// Per-axis intervals (ENU metres) a set of points must lie in: the axis-aligned box enclosing
// the tile's oriented box, grown by a margin, or +-kMaxTileCoordinateM without a box.
struct Bounds {
  std::array<double, 3> lo{}, hi{};
  [[nodiscard]] bool contains(const float* p) const {
    for (int k = 0; k < 3; ++k)
      if (!(p[k] >= lo[k] && p[k] <= hi[k])) return false;  // NaN fails too
    return true;
  }
};

// The box in the frame of the tile's positions: as given for format 1 to 3 tiles (the tileset's
// ENU); for a format 4 tile the axis-aligned box, along the ECEF axes, around the given box
// placed in ECEF by its transform, shifted to the tile's lattice origin.
std::optional<TileBox> boxInTileFrame(const std::optional<TileBoxInFrame>& bounds, const TileFrame& frame) {
  if (!bounds || frame.kind != TileFrame::Kind::EcefOffset) return bounds ? std::optional(bounds->box) : std::nullopt;
  const TileBox& b = bounds->box;
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (int corner = 0; corner < 8; ++corner) {
    std::array<double, 3> p{};
    for (std::size_t a = 0; a < 3; ++a)
      p[a] = b[a] + ((corner & 1) ? 1 : -1) * b[3 + a] + ((corner & 2) ? 1 : -1) * b[6 + a] +
             ((corner & 4) ? 1 : -1) * b[9 + a];
    const auto x = transformPoint(bounds->toEcef, p);
    const double v[3] = {x[0] - frame.ecefOrigin.x, x[1] - frame.ecefOrigin.y, x[2] - frame.ecefOrigin.z};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], v[a]);
      hi[a] = std::max(hi[a], v[a]);
    }
  }
  return TileBox{(lo[0] + hi[0]) / 2,
                 (lo[1] + hi[1]) / 2,
                 (lo[2] + hi[2]) / 2,
                 (hi[0] - lo[0]) / 2,
                 0,
                 0,
                 0,
                 (hi[1] - lo[1]) / 2,
                 0,
                 0,
                 0,
                 (hi[2] - lo[2]) / 2};
}

Bounds boundsOf(const std::optional<TileBox>& box, double marginM) {
  Bounds b;
  for (std::size_t k = 0; k < 3; ++k) {
    b.lo[k] = -kMaxTileCoordinateM;
    b.hi[k] = kMaxTileCoordinateM;
    if (!box) continue;
    const TileBox& x = *box;
    const double extent = std::abs(x[3 + k]) + std::abs(x[6 + k]) + std::abs(x[9 + k]) + marginM;
    if (std::isfinite(x[k]) && std::isfinite(extent)) {  // else the coordinate bound alone
      b.lo[k] = std::max(b.lo[k], x[k] - extent);
      b.hi[k] = std::min(b.hi[k], x[k] + extent);
    }
  }
  return b;
}

std::string pointText(const float* p) {
  char text[96];
  std::snprintf(text, sizeof text, "(%g, %g, %g)", static_cast<double>(p[0]), static_cast<double>(p[1]),
                static_cast<double>(p[2]));
  return text;
}

// Names a point outside its bounds. `where` says which bounds they are, for the message. `what`
// names the point ("vertex", "terrain landmark", ...) and `id` numbers it. Out of line: the check
// (checkPoint) runs on every overlay point of every tile, the message only for one that fails.
[[gnu::noinline]] void reportPoint(const float* p, const char* what, std::int64_t id, const char* where,
                                   ErrorList& errors) {
  const bool finite = std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
  errors.addError(std::string("tile: ") + what + " " + std::to_string(id) + " at " + pointText(p) +
                  (finite ? std::string(" lies outside ") + where : " is not finite"));
}
inline bool checkPoint(const float* p, const Bounds& bounds, const char* what, std::int64_t id, const char* where,
                       ErrorList& errors) {
  if (bounds.contains(p)) return true;
  reportPoint(p, what, id, where, errors);
  return false;
}

bool checkFinite(std::span<const float> values, const char* what, ErrorList& errors) {
  std::uint32_t bad = 0;  // one branch-free pass, then the first offender for the message
  for (const float v : values) bad |= static_cast<std::uint32_t>(!std::isfinite(v));
  if (bad == 0) return true;
  for (std::size_t i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i])) {
      errors.addError(std::string("tile: ") + what + " value " + std::to_string(i) + " is not finite");
      return false;
    }
  return false;
}

// Where a tile's terrain and skirt positions must lie (tile.h): the tile's bounding box placed in
// its frame, plus 1 m for the surface; the skirt hangs below the edges, so the box grown by its
// largest half-extent. Without a box, the plausible coordinate range.
struct TerrainBounds {
  Bounds surface, skirt;
  const char* surfaceWhere = "the plausible coordinate range";
  const char* skirtWhere = "the plausible coordinate range";
};

TerrainBounds terrainBounds(const std::optional<TileBoxInFrame>& bounds, const TileFrame& frame) {
  const std::optional<TileBox> box = boxInTileFrame(bounds, frame);
  TerrainBounds t;
  t.surface = boundsOf(box, kTileBoxMarginM);
  double largestHalf = 0;
  if (box)
    for (std::size_t k = 3; k < 12; ++k) largestHalf = std::max(largestHalf, std::abs((*box)[k]));
  t.skirt = boundsOf(box, largestHalf);
  if (box) {
    t.surfaceWhere = "the tile's bounding box (plus 1 m)";
    t.skirtWhere = "the tile's bounding box grown by its largest half-extent";
  }
  return t;
}

// The overlay's guarantees of tile.h (the terrain's are checkTerrain's): every landmark and road
// point finite and near the tile's box.
bool checkOverlay(const TileMesh& tile, const std::optional<TileBoxInFrame>& bounds, ErrorList& errors) {
  const std::optional<TileBox> box = boxInTileFrame(bounds, tile.frame);
  const char* overlayWhere = box ? "the tile's bounding box (plus 1 km)" : "the plausible coordinate range";
  const Bounds overlay = boundsOf(box, kOverlayBoxMarginM), anywhere = boundsOf(std::nullopt, 0);
  for (const TerrainLandmarkPoint& l : tile.terrainLandmarks)
    if (!checkPoint(l.position.data(), overlay, "terrain landmark", static_cast<std::int64_t>(l.id), overlayWhere,
                    errors))
      return false;
  for (const RoadLandmarkPoint& l : tile.roadLandmarks)
    if (!checkPoint(l.position.data(), l.owned ? overlay : anywhere, "road landmark", static_cast<std::int64_t>(l.id),
                    l.owned ? overlayWhere : "the plausible coordinate range", errors))
      return false;
  for (const TileRoad& r : tile.roads)
    for (const auto& p : r.points)
      if (!checkPoint(p.data(), overlay, "road point of way", r.wayId, overlayWhere, errors)) return false;
  return true;
}

// The grid vertices a tile covers, {i0, j0, i1, j1} (tile.h).
void readGridRange(const json& meta, TileMesh& tile) {
  const auto& g = meta.at("grid_range");
  constexpr int kRange = 1 << 29;
  for (std::size_t k = 0; k < 4; ++k) tile.gridRange[k] = jr::small(g.at(k), -kRange, kRange, "grid_range");
}

// Format 4: the tile's level, grid range and frame (schemas/tile-format.md, "Frames"). The ECEF
// origin must be a finite point within 10,000 km of the earth's centre, whole metres.
bool readTileFrame(const json& meta, TileMesh& tile, ErrorList& errors) {
  tile.address.level = jr::small(meta.at("level"), 0, kMaxTileLevel, "tile level");
  readGridRange(meta, tile);
  const auto& o = meta.at("frame").at("ecef_origin_m");
  tile.frame.kind = TileFrame::Kind::EcefOffset;
  tile.frame.ecefOrigin = {jr::finite(o.at(0), "frame origin x"), jr::finite(o.at(1), "frame origin y"),
                           jr::finite(o.at(2), "frame origin z")};
  tile.frame.latticeStepM = jr::finite(meta.at("frame").at("lattice_step_m"), "lattice step");
  const double r = std::hypot(tile.frame.ecefOrigin.x, tile.frame.ecefOrigin.y, tile.frame.ecefOrigin.z);
  if (!(r < 1e7) || !(tile.frame.latticeStepM > 0 && tile.frame.latticeStepM < 1e3) ||
      tile.gridRange[2] < tile.gridRange[0] || tile.gridRange[3] < tile.gridRange[1]) {
    errors.addError("tile: the frame origin or grid range is not plausible");
    return false;
  }
  return true;
}

// 16-bit normalised normals, 4 per vertex as meshopt stores them (the 4th unused), to 3 floats
// per vertex by glTF's rule for normalised integers, max(c / 32767, -1) (as a multiplication by
// the reciprocal: within an ulp of the division). With SSE2 each vertex is one 16-byte store that
// overlaps the next vertex's slot, which the next store overwrites (the same floats as the scalar
// loop, 3 times faster; the compiler does not vectorise the 4-to-3 stride itself).
void normalsFromSnorm16(const std::int16_t* q, std::size_t n, float* out) {
  constexpr float kScale = 1.0f / 32767.0f;
  std::size_t k = 0;
#if defined(__SSE2__)
  const __m128 scale = _mm_set1_ps(kScale), minusOne = _mm_set1_ps(-1.0f);
  for (; k + 1 < n; ++k) {
    const __m128i packed = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(q + k * 4));
    const __m128i wide = _mm_srai_epi32(_mm_unpacklo_epi16(packed, packed), 16);  // sign-extended
    _mm_storeu_ps(out + k * 3, _mm_max_ps(_mm_mul_ps(_mm_cvtepi32_ps(wide), scale), minusOne));
  }
#endif
  for (; k < n; ++k)
    for (std::size_t c = 0; c < 3; ++c) out[k * 3 + c] = std::max(static_cast<float>(q[k * 4 + c]) * kScale, -1.0f);
}

// The terrain primitive coded with EXT_meshopt_compression (format 5): POSITION FLOAT VEC3
// (filter NONE or EXPONENTIAL), NORMAL BYTE or SHORT normalised VEC3 (filter OCTAHEDRAL or NONE),
// TEXCOORD_0 UNSIGNED_SHORT normalised VEC2, indices UNSIGNED_SHORT or UNSIGNED_INT in mode
// TRIANGLES (schemas/tile-format.md, "Codecs"). Positions and indices decode straight into the
// tile; normals and texture coordinates through the workspace. Positions are kept as stored
// (format 5 is in tile frames).
bool decodeMeshoptTerrain(const json& doc, std::span<const std::uint8_t> bin, const json& prim, TileMesh& tile,
                          TileDecodeWorkspace& workspace, ErrorList& errors) {
  constexpr int kFloat = 5126, kUint32 = 5125, kUint16 = 5123, kInt16 = 5122, kInt8 = 5120;
  const auto& attrs = prim.at("attributes");
  auto malformed = [&](const char* name) {
    errors.addError(std::string("tile: meshopt ") + name + " stream is malformed");
    return false;
  };
  MeshoptView v;
  if (!meshoptAccessor(doc, bin, jr::count(attrs.at("POSITION"), kMaxJsonIndex, "POSITION"), kFloat, 3, "POSITION", v,
                       errors))
    return false;
  if (v.mode != "ATTRIBUTES" || v.stride != 12 || v.filter == "OCTAHEDRAL") {
    errors.addError("tile: meshopt POSITION: unexpected layout");
    return false;
  }
  const std::size_t n = v.count;
  resizeForOverwrite(tile.positions, n * 3);
  if (meshopt_decodeVertexBuffer(tile.positions.data(), n, 12, v.bytes.data(), v.bytes.size()) != 0)
    return malformed("POSITION");
  if (v.filter == "EXPONENTIAL") meshopt_decodeFilterExp(tile.positions.data(), n, 12);

  // NORMAL: octahedral (or plain) 8- or 16-bit normalised components, converted to floats with
  // glTF's rule for normalised integers (c / max, at least -1).
  const std::size_t normalAccessor = jr::count(attrs.at("NORMAL"), kMaxJsonIndex, "NORMAL");
  const int normalType =
      jr::small(doc.at("accessors").at(normalAccessor).at("componentType"), 0, 1 << 16, "NORMAL componentType");
  if (!meshoptAccessor(doc, bin, normalAccessor, normalType, 3, "NORMAL", v, errors)) return false;
  const bool shorts = normalType == kInt16 && v.stride == 8, bytes = normalType == kInt8 && v.stride == 4;
  if (v.count != n || v.mode != "ATTRIBUTES" || (!shorts && !bytes) || v.filter == "EXPONENTIAL") {
    errors.addError("tile: meshopt NORMAL: unexpected layout or count");
    return false;
  }
  resizeForOverwrite(workspace.normals, n * 4);  // 8 bytes per vertex: room for either stride
  if (meshopt_decodeVertexBuffer(workspace.normals.data(), n, v.stride, v.bytes.data(), v.bytes.size()) != 0)
    return malformed("NORMAL");
  if (v.filter == "OCTAHEDRAL") meshopt_decodeFilterOct(workspace.normals.data(), n, v.stride);
  resizeForOverwrite(tile.normals, n * 3);
  // (A multiplication by the reciprocal: within an ulp of the division, and 5 times faster here.)
  float* out = tile.normals.data();
  if (shorts) {
    normalsFromSnorm16(workspace.normals.data(), n, out);
  } else {
    const auto* q = reinterpret_cast<const std::int8_t*>(workspace.normals.data());
    for (std::size_t k = 0; k < n; ++k)
      for (std::size_t c = 0; c < 3; ++c)
        out[k * 3 + c] = std::max(static_cast<float>(q[k * 4 + c]) * (1.0f / 127.0f), -1.0f);
  }

  if (!meshoptAccessor(doc, bin, jr::count(attrs.at("TEXCOORD_0"), kMaxJsonIndex, "TEXCOORD_0"), kUint16, 2,
                       "TEXCOORD_0", v, errors))
    return false;
  if (v.count != n || v.mode != "ATTRIBUTES" || v.stride != 4 || v.filter != "NONE") {
    errors.addError("tile: meshopt TEXCOORD_0: unexpected layout or count");
    return false;
  }
  resizeForOverwrite(workspace.texcoords, n * 2);
  if (meshopt_decodeVertexBuffer(workspace.texcoords.data(), n, 4, v.bytes.data(), v.bytes.size()) != 0)
    return malformed("TEXCOORD_0");
  texcoordsFromUnorm16(workspace.texcoords, tile.texcoords);

  const std::size_t indexAccessor = jr::count(prim.at("indices"), kMaxJsonIndex, "indices");
  const int indexType =
      jr::small(doc.at("accessors").at(indexAccessor).at("componentType"), 0, 1 << 16, "indices componentType");
  if (indexType != kUint16 && indexType != kUint32) {
    errors.addError("tile: meshopt indices: unexpected component type");
    return false;
  }
  if (!meshoptAccessor(doc, bin, indexAccessor, indexType, 1, "indices", v, errors)) return false;
  if (v.mode != "TRIANGLES" || v.stride != (indexType == kUint16 ? 2u : 4u)) {
    errors.addError("tile: meshopt indices: unexpected layout");
    return false;
  }
  resizeForOverwrite(tile.indices, v.count);  // the decoder writes 32-bit indices whatever the stored width
  if (meshopt_decodeIndexBuffer(tile.indices.data(), v.count, 4, v.bytes.data(), v.bytes.size()) != 0)
    return malformed("indices");
  return true;
}

// Checks every codec's output the same way, in one pass over the positions: triangle indices
// below the vertex count; positions finite and inside `bounds` (the tile's box, TerrainBounds)
// and, in format 4 and up (positions as stored, the accessor's frame), inside the POSITION
// accessor's min/max plus 1 cm. Branch-free loops (the compiler vectorises them): a comparison
// with NaN is false, so NaN and infinities fail the bounds. `what` names the part ("vertex",
// "skirt vertex") and `where` the bounds, for the message made only when a point fails.
bool checkTerrain(const json& doc, const json& prim, const TileMesh& tile, const Bounds& bounds, const char* what,
                  const char* where, ErrorList& errors) {
  const auto n = static_cast<std::uint32_t>(tile.vertexCount());
  std::uint32_t outOfRange = 0;
  for (const std::uint32_t v : tile.indices) outOfRange |= static_cast<std::uint32_t>(v >= n);
  if (outOfRange != 0 || tile.indices.size() % 3 != 0) {
    errors.addError("tile: triangle index out of range");
    return false;
  }
  constexpr float kHuge = std::numeric_limits<float>::max();
  float accessorLo[3] = {-kHuge, -kHuge, -kHuge}, accessorHi[3] = {kHuge, kHuge, kHuge};
  if (tile.formatVersion >= 4) {
    const auto& a = doc.at("accessors").at(jr::count(prim.at("attributes").at("POSITION"), kMaxJsonIndex, "POSITION"));
    if (!a.contains("min") || !a.contains("max")) {
      errors.addError("tile: POSITION has no min/max");
      return false;
    }
    constexpr double kMarginM = 0.01;
    for (std::size_t c = 0; c < 3; ++c) {
      accessorLo[c] = static_cast<float>(std::max(jr::finite(a["min"].at(c), "POSITION min") - kMarginM, -1e30));
      accessorHi[c] = static_cast<float>(std::min(jr::finite(a["max"].at(c), "POSITION max") + kMarginM, 1e30));
    }
  }
  // Both bounds in one: their intersection, the box's rounded outwards to floats (an ulp of
  // slack on a bound of 1 m or more).
  float lo[3], hi[3];
  for (std::size_t c = 0; c < 3; ++c) {
    const auto boxLo = static_cast<float>(bounds.lo[c]), boxHi = static_cast<float>(bounds.hi[c]);
    lo[c] = std::max(accessorLo[c], static_cast<double>(boxLo) > bounds.lo[c] ? std::nextafter(boxLo, -kHuge) : boxLo);
    hi[c] = std::min(accessorHi[c], static_cast<double>(boxHi) < bounds.hi[c] ? std::nextafter(boxHi, kHuge) : boxHi);
  }
  const float* p = tile.positions.data();
  std::uint32_t outside = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const float x = p[k * 3], y = p[k * 3 + 1], z = p[k * 3 + 2];
    outside |= static_cast<std::uint32_t>(
        !((x >= lo[0]) & (x <= hi[0]) & (y >= lo[1]) & (y <= hi[1]) & (z >= lo[2]) & (z <= hi[2])));
  }
  if (outside == 0) return true;
  // Name the first offending vertex and the bound it breaks.
  auto inside = [](const float* v, const float* l, const float* h) {
    return (v[0] >= l[0]) && (v[0] <= h[0]) && (v[1] >= l[1]) && (v[1] <= h[1]) && (v[2] >= l[2]) && (v[2] <= h[2]);
  };
  std::size_t k = 0;
  while (k + 1 < n && inside(&p[k * 3], lo, hi)) ++k;
  const float* v = &p[k * 3];
  const bool finite = std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
  const bool inAccessor = inside(v, accessorLo, accessorHi);
  errors.addError(std::string("tile: ") + what + " " + std::to_string(k) + " at " + pointText(v) +
                  (!finite      ? " is not finite"
                   : inAccessor ? std::string(" lies outside ") + where
                                : std::string(" lies outside the POSITION accessor's min/max")));
  return false;
}

// Draco may carry raw float normals and texture coordinates; meshopt's are converted from
// integers (decodeMeshoptTerrain), finite by construction.
bool checkDracoFloats(const TileMesh& tile, const char* part, ErrorList& errors) {
  const std::string normal = std::string(part) + "NORMAL", texcoord = std::string(part) + "TEXCOORD_0";
  return checkFinite(tile.normals, normal.c_str(), errors) && checkFinite(tile.texcoords, texcoord.c_str(), errors);
}

// The terrain primitive coded with KHR_draco_mesh_compression (every format).
bool decodeDracoTerrain(const json& doc, std::span<const std::uint8_t> bin, const json& prim, TileMesh& tile,
                        ErrorList& errors) {
  const auto& draco = prim.at("extensions").at("KHR_draco_mesh_compression");
  const auto compressed =
      bufferViewBytes(doc, jr::count(draco.at("bufferView"), kMaxJsonIndex, "Draco bufferView"), bin, errors);
  if (errors.hasErrors()) return false;

  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(compressed.data()), compressed.size());
  draco::Decoder decoder;
  decoder.SetSkipAttributeTransform(draco::GeometryAttribute::POSITION);
  decoder.SetSkipAttributeTransform(draco::GeometryAttribute::NORMAL);
  decoder.SetSkipAttributeTransform(draco::GeometryAttribute::TEX_COORD);
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok()) {
    errors.addError(std::string("tile: Draco decode failed: ") + decoded.status().error_msg());
    return false;
  }
  const std::unique_ptr<draco::Mesh> mesh = std::move(decoded).value();
  const auto& ids = draco.at("attributes");
  auto uniqueId = [&](const char* semantic) { return jr::small(ids.at(semantic), 0, 1 << 30, semantic); };
  const bool yUp = tile.formatVersion < 4;  // format 4 positions are ECEF offsets, kept as stored
  if (!copyAttribute(*mesh, uniqueId("POSITION"), 3, yUp, tile.positions, errors, "POSITION") ||
      !copyAttribute(*mesh, uniqueId("NORMAL"), 3, yUp, tile.normals, errors, "NORMAL"))
    return false;
  if (ids.contains("TEXCOORD_0")) {
    // Format 1: inside the Draco data.
    if (!copyAttribute(*mesh, uniqueId("TEXCOORD_0"), 2, false, tile.texcoords, errors, "TEXCOORD_0")) return false;
  } else {
    // Format 2: a plain UNSIGNED_SHORT normalised accessor in Draco's decoded point order.
    constexpr int kUint16 = 5123;
    std::vector<std::uint16_t> uv;
    if (!readAccessor(doc, bin, jr::count(prim.at("attributes").at("TEXCOORD_0"), kMaxJsonIndex, "TEXCOORD_0"), kUint16,
                      2, uv, errors))
      return false;
    if (uv.size() != static_cast<std::size_t>(mesh->num_points()) * 2) {
      errors.addError("tile: TEXCOORD_0 count differs from the Draco point count");
      return false;
    }
    texcoordsFromUnorm16(uv, tile.texcoords);
  }

  // Draco keeps its faces as contiguous triples of 32-bit point indices: one copy (checkTerrain
  // checks their range).
  static_assert(sizeof(draco::Mesh::Face) == 3 * sizeof(std::uint32_t));
  tile.indices.clear();
  if (mesh->num_faces() > 0) {
    const auto* first = reinterpret_cast<const std::uint32_t*>(&mesh->face(draco::FaceIndex(0)));
    tile.indices.assign(first, first + static_cast<std::size_t>(mesh->num_faces()) * 3);
  }

  return true;
}

void decodeInto(std::span<const std::uint8_t> bytes, const std::optional<TileBoxInFrame>& bounds,
                TileDecodeWorkspace& workspace, Result<TileMesh>& result) {
  auto glb = parseGlb(bytes);
  if (!glb.ok()) {
    result.errors.merge(glb.errors);
    return;
  }
  const json doc = json::parse(glb.value->json);  // throws on malformed JSON; caught by caller
  // The buffers of a recycled tile (TileDecodeWorkspace::recycle): a tile of the same size then
  // decodes into memory already faulted in, and resize() does not even zero it (the decoders
  // overwrite every element).
  TileMesh tile;
  tile.positions = std::move(workspace.spare.positions);
  tile.normals = std::move(workspace.spare.normals);
  tile.texcoords = std::move(workspace.spare.texcoords);
  tile.indices = std::move(workspace.spare.indices);
  tile.texturePng = std::move(workspace.spare.texturePng);
  tile.terrainLandmarks = std::move(workspace.spare.terrainLandmarks);
  tile.roadLandmarks = std::move(workspace.spare.roadLandmarks);
  tile.landmarkLinks = std::move(workspace.spare.landmarkLinks);
  tile.terrainLandmarks.clear();  // filled by push_back: only their capacity is reused
  tile.roadLandmarks.clear();
  tile.landmarkLinks.clear();
  workspace.spare = TileMesh{};

  const auto& meta = doc.at("asset").at("extras").at("clearroute");
  tile.formatVersion = jr::small(meta.at("format_version"), 0, 1 << 30, "format_version");
  if (tile.formatVersion < 1 || tile.formatVersion > kTileFormatVersion) {
    result.errors.addError("tile: format version " + std::to_string(tile.formatVersion) +
                           " is newer than this reader (" + std::to_string(kTileFormatVersion) + ")");
    return;
  }
  tile.address = {jr::small(meta.at("tile").at(0), 0, 1 << 30, "tile x"),
                  jr::small(meta.at("tile").at(1), 0, 1 << 30, "tile y")};
  tile.bakeId = meta.value("bake_id", std::string{});
  if (tile.formatVersion >= 4 && !readTileFrame(meta, tile, result.errors)) return;
  if (tile.formatVersion < 4 && meta.contains("grid_range")) readGridRange(meta, tile);

  const auto& prim = doc.at("meshes").at(0).at("primitives").at(0);
  const bool draco = prim.contains("extensions") && prim["extensions"].contains("KHR_draco_mesh_compression");
  if (!draco && tile.formatVersion < 5) {
    result.errors.addError("tile: the terrain primitive of a format " + std::to_string(tile.formatVersion) +
                           " tile is not Draco-compressed");
    return;
  }
  const bool decoded = draco ? decodeDracoTerrain(doc, glb.value->bin, prim, tile, result.errors) &&
                                   checkDracoFloats(tile, "", result.errors)
                             : decodeMeshoptTerrain(doc, glb.value->bin, prim, tile, workspace, result.errors);
  const TerrainBounds where = terrainBounds(bounds, tile.frame);
  if (!decoded || !checkTerrain(doc, prim, tile, where.surface, "vertex", where.surfaceWhere, result.errors)) return;
  // A coarse tile's skirt (primitive 1), decoded and checked like the surface: the wall is
  // double-sided, so its triangles are kept in both windings for renderers that cull back faces.
  const auto& primitives = doc.at("meshes").at(0).at("primitives");
  if (tile.address.level > 0 && primitives.size() > 1) {
    const json& wall = primitives.at(1);
    const bool dracoWall = wall.contains("extensions") && wall["extensions"].contains("KHR_draco_mesh_compression");
    TileMesh skirt;
    skirt.formatVersion = tile.formatVersion;
    const bool ok = dracoWall ? decodeDracoTerrain(doc, glb.value->bin, wall, skirt, result.errors) &&
                                    checkDracoFloats(skirt, "skirt ", result.errors)
                              : decodeMeshoptTerrain(doc, glb.value->bin, wall, skirt, workspace, result.errors);
    if (!ok || !checkTerrain(doc, wall, skirt, where.skirt, "skirt vertex", where.skirtWhere, result.errors)) return;
    tile.skirt = {std::move(skirt.positions), std::move(skirt.normals), std::move(skirt.texcoords),
                  std::move(skirt.indices)};
    const std::size_t n = tile.skirt.indices.size();
    tile.skirt.indices.resize(2 * n);
    for (std::size_t k = 0; k < n; k += 3) {
      tile.skirt.indices[n + k] = tile.skirt.indices[k];
      tile.skirt.indices[n + k + 1] = tile.skirt.indices[k + 2];
      tile.skirt.indices[n + k + 2] = tile.skirt.indices[k + 1];
    }
  }

  tile.texturePng.clear();
  if (doc.contains("images") && !doc["images"].empty()) {
    const auto png =
        bufferViewBytes(doc, jr::count(doc["images"][0].at("bufferView"), kMaxJsonIndex, "image bufferView"),
                        glb.value->bin, result.errors);
    if (result.errors.hasErrors()) return;
    tile.texturePng.assign(png.begin(), png.end());
  }
  decodeOverlay(doc, glb.value->bin, tile, workspace, result.errors);
  if (result.errors.hasErrors() || !checkOverlay(tile, bounds, result.errors)) return;
  result.value = std::move(tile);
}

// Applies `point` to every position of the tile (terrain, landmarks, roads) and `vector` to
// every normal, in place.
template <typename Point, typename Vector>
void forEachPoint(TileMesh& t, const Point& point, const Vector& vector) {
  for (std::size_t k = 0; k + 2 < t.positions.size(); k += 3) point(&t.positions[k]);
  for (std::size_t k = 0; k + 2 < t.normals.size(); k += 3) vector(&t.normals[k]);
  for (std::size_t k = 0; k + 2 < t.skirt.positions.size(); k += 3) point(&t.skirt.positions[k]);
  for (std::size_t k = 0; k + 2 < t.skirt.normals.size(); k += 3) vector(&t.skirt.normals[k]);
  for (auto& l : t.terrainLandmarks) point(l.position.data());
  for (auto& l : t.roadLandmarks) point(l.position.data());
  for (auto& r : t.roads)
    for (auto& p : r.points) point(p.data());
}

}  // namespace

std::string tileName(TileAddress a) {
  return std::to_string(a.level) + "/" + std::to_string(a.x) + "_" + std::to_string(a.y);
}

void toLocalFrame(TileMesh& tile, const LocalFrame& to, const LocalFrame& tilesetFrame) {
  auto store = [](float* p, const Enu& e) {
    p[0] = static_cast<float>(e.e);
    p[1] = static_cast<float>(e.n);
    p[2] = static_cast<float>(e.u);
  };
  if (tile.frame.kind == TileFrame::Kind::EcefOffset) {
    // Exact ECEF (a lattice origin plus a lattice offset: no rounding), then the target frame.
    const Ecef o = tile.frame.ecefOrigin;
    forEachPoint(
        tile,
        [&](float* p) {
          store(p, to.fromEcef({o.x + p[0], o.y + p[1], o.z + p[2]}));
        },
        [&](float* n) {
          store(n, to.rotateFromEcef({n[0], n[1], n[2]}));
        });
  } else {
    const LocalFrame from(tile.frame.enuOrigin.value_or(tilesetFrame.origin()));
    const Geodetic& a = from.origin();
    const Geodetic& b = to.origin();
    if (a.latDeg != b.latDeg || a.lonDeg != b.lonDeg || a.heightM != b.heightM) {
      forEachPoint(
          tile,
          [&](float* p) {
            store(p, to.fromEcef(from.toEcef({p[0], p[1], p[2]})));
          },
          [&](float* n) {
            store(n, to.rotateFromEcef(from.rotateToEcef({n[0], n[1], n[2]})));
          });
    }
  }
  tile.frame.kind = TileFrame::Kind::Enu;
  tile.frame.enuOrigin = to.origin();
}

Result<TileMesh> decodeTile(std::span<const std::uint8_t> glb, const std::optional<TileBoxInFrame>& bounds) {
  TileDecodeWorkspace workspace;
  return decodeTile(glb, workspace, bounds);
}

Result<TileMesh> decodeTile(std::span<const std::uint8_t> glb, TileDecodeWorkspace& workspace,
                            const std::optional<TileBoxInFrame>& bounds) {
  Result<TileMesh> result;
  try {
    decodeInto(glb, bounds, workspace, result);
  } catch (const std::exception& e) {
    // nlohmann::json reports missing keys and wrong types by throwing; we turn that into data.
    result.value.reset();
    result.errors.addError(std::string("tile: malformed glTF JSON: ") + e.what());
  }
  if (result.errors.hasErrors()) result.value.reset();
  return result;
}

}  // namespace clearroute
