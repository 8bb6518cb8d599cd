#include "encode_tile.h"

#include "bake_error.h"
#include "encode_meshopt.h"
#include "gltf_appender.h"

#include <clearroute/glb.h>

#include <draco/attributes/attribute_quantization_transform.h>
#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

namespace clearroute::bake {
namespace {

constexpr const char* kStage = "encode_tile";

int addAttribute(draco::Mesh& mesh, draco::GeometryAttribute::Type type, int dims, const std::vector<float>& values) {
  const std::size_t n = values.size() / static_cast<std::size_t>(dims);
  draco::GeometryAttribute ga;
  ga.Init(type, nullptr, static_cast<std::uint8_t>(dims), draco::DT_FLOAT32, false,
          static_cast<std::int64_t>(sizeof(float)) * dims, 0);
  const int id = mesh.AddAttribute(ga, true, static_cast<std::uint32_t>(n));
  draco::PointAttribute* attr = mesh.attribute(id);
  for (std::size_t v = 0; v < n; ++v)
    attr->SetAttributeValue(draco::AttributeValueIndex(static_cast<std::uint32_t>(v)), values.data() + v * dims);
  return id;
}

using nlohmann::json;

constexpr int kFloat = kGltfFloat, kUint32 = kGltfUint32, kUint16 = kGltfUint16;
constexpr int kArrayBuffer = kGltfArrayBuffer;

// Colours of the overlay primitives: landmarks bright and distinct from the terrain palette,
// roads ordered from major (dark red) to minor (grey).
std::array<double, 3> roadColour(RoadClass c) {
  switch (c) {
    case RoadClass::Motorway: case RoadClass::MotorwayLink: return {0.55, 0.05, 0.05};
    case RoadClass::Trunk: case RoadClass::TrunkLink: return {0.75, 0.15, 0.05};
    case RoadClass::Primary: case RoadClass::PrimaryLink: return {0.9, 0.35, 0.05};
    case RoadClass::Secondary: case RoadClass::SecondaryLink: return {0.95, 0.6, 0.1};
    case RoadClass::Tertiary: case RoadClass::TertiaryLink: return {0.95, 0.85, 0.3};
    default: return {0.6, 0.6, 0.6};
  }
}

// The overlay's accessors: plain (Draco tiles) or through the meshopt codec (meshopt tiles: points
// exact on the lattice, like the terrain's), with the same component types either way.
class OverlayAccessors {
 public:
  OverlayAccessors(GltfAppender& out, bool meshopt, double stepM, const std::string& tile)
      : out_(out), meshopt_(meshopt), stepM_(stepM), tile_(tile) {}

  int positions(const std::vector<std::array<float, 3>>& points) {
    static_assert(sizeof(std::array<float, 3>) == 3 * sizeof(float));
    if (!meshopt_) return out_.positions(points);
    return appendLatticePositions(out_, {points.front().data(), points.size() * 3}, stepM_, tile_);
  }
  int limbs64(const std::vector<std::uint64_t>& values) {
    if (!meshopt_) return out_.limbs64(values);
    const std::vector<std::uint16_t> limbs = GltfAppender::toLimbs(values);
    return appendAttribute(out_, {reinterpret_cast<const std::uint8_t*>(limbs.data()), limbs.size() * 2}, values.size(), 8,
                           kGltfUint16, "VEC4", false, tile_);
  }
  int bytes4(const std::vector<std::array<std::uint8_t, 4>>& values) {
    if (!meshopt_) return out_.bytes4(values);
    return appendAttribute(out_, {values.front().data(), values.size() * 4}, values.size(), 4, kGltfUint8, "VEC4", false,
                           tile_);
  }
  int indices(const std::vector<std::uint32_t>& values) {
    return meshopt_ ? appendIndexSequence(out_, values, kGltfElementArrayBuffer, tile_) : out_.indices(values);
  }
  int unlitMaterial(const std::string& name, std::array<double, 3> rgb) { return out_.unlitMaterial(name, rgb); }
  void node(const std::string& name, json primitive, std::size_t scene, double liftM = 0) {
    out_.node(name, std::move(primitive), scene, liftM);
  }

 private:
  GltfAppender& out_;
  bool meshopt_;
  double stepM_;
  const std::string& tile_;
};

void appendOverlay(OverlayAccessors& out, const TileOverlay& overlay, double roadLiftM) {
  if (!overlay.terrainLandmarks.empty()) {
    std::vector<std::array<float, 3>> pos;
    std::vector<std::uint64_t> ids, lo, hi;
    for (const auto& l : overlay.terrainLandmarks) {
      pos.push_back(l.position);
      ids.push_back(l.id);
      lo.push_back(l.viewMask[0] | (std::uint64_t{l.viewMask[1]} << 32));
      hi.push_back(l.viewMask[2] | (std::uint64_t{l.viewMask[3]} << 32));
    }
    json attributes = {{"POSITION", out.positions(pos)}, {"_LANDMARK_ID", out.limbs64(ids)},
                       {"_VIEW_MASK_LO", out.limbs64(lo)}, {"_VIEW_MASK_HI", out.limbs64(hi)}};
    out.node("terrain_landmarks", {{"attributes", attributes}, {"mode", 0},
                                   {"material", out.unlitMaterial("terrain_landmarks", {1.0, 0.45, 0.0})}},
             kDataScene);
  }
  if (!overlay.roadLandmarks.empty()) {
    std::vector<std::array<float, 3>> pos;
    std::vector<std::uint64_t> ids, ways, nodes;
    std::vector<std::array<std::uint8_t, 4>> info;
    for (const auto& l : overlay.roadLandmarks) {
      pos.push_back(l.position);
      ids.push_back(l.id);
      ways.push_back(static_cast<std::uint64_t>(l.wayId));
      nodes.push_back(static_cast<std::uint64_t>(l.osmNodeId));
      info.push_back({static_cast<std::uint8_t>(l.kind), static_cast<std::uint8_t>(l.roadClass),
                      static_cast<std::uint8_t>(l.owned ? 1 : 0), 0});
    }
    const int position = out.positions(pos);
    json attributes = {{"POSITION", position}, {"_LANDMARK_ID", out.limbs64(ids)}, {"_OSM_WAY", out.limbs64(ways)},
                       {"_OSM_NODE", out.limbs64(nodes)}, {"_LANDMARK_INFO", out.bytes4(info)}};
    out.node("road_landmarks", {{"attributes", attributes}, {"mode", 0},
                                {"material", out.unlitMaterial("road_landmarks", {1.0, 0.0, 0.8})}},
             kDataScene);
    if (!overlay.landmarkLinks.empty()) {
      std::vector<std::uint32_t> idx;
      for (const auto& link : overlay.landmarkLinks) idx.insert(idx.end(), {link[0], link[1]});
      out.node("landmark_links", {{"attributes", {{"POSITION", position}}}, {"indices", out.indices(idx)}, {"mode", 1},
                                  {"material", out.unlitMaterial("landmark_links", {1.0, 1.0, 0.2})}},
               kDataScene);
    }
  }
  // One LINES primitive per road class, so viewers can colour and toggle classes.
  std::map<RoadClass, std::vector<const TileRoad*>> byClass;
  for (const auto& r : overlay.roads)
    if (r.points.size() >= 2) byClass[r.roadClass].push_back(&r);
  for (const auto& [roadClass, roads] : byClass) {
    std::vector<std::array<float, 3>> pos;
    std::vector<std::uint64_t> ways;
    std::vector<std::array<std::uint8_t, 4>> info;
    std::vector<std::uint32_t> idx;
    for (const TileRoad* r : roads) {
      const auto first = static_cast<std::uint32_t>(pos.size());
      for (std::size_t k = 0; k < r->points.size(); ++k) {
        pos.push_back(r->points[k]);
        ways.push_back(static_cast<std::uint64_t>(r->wayId));
        info.push_back({static_cast<std::uint8_t>(roadClass), r->flags, 0, 0});
        if (k > 0) idx.insert(idx.end(), {first + static_cast<std::uint32_t>(k) - 1, first + static_cast<std::uint32_t>(k)});
      }
    }
    const std::string name = "roads_" + std::string(roadClassName(roadClass));
    json attributes = {{"POSITION", out.positions(pos)}, {"_OSM_WAY", out.limbs64(ways)}, {"_ROAD_INFO", out.bytes4(info)}};
    out.node(name, {{"attributes", attributes}, {"indices", out.indices(idx)}, {"mode", 1},
                    {"material", out.unlitMaterial(name, roadColour(roadClass))}},
             kViewScene, roadLiftM);
  }
}

// The tile's texture coordinates as a plain glTF accessor must follow Draco's decoded point order,
// which Draco chooses (edgebreaker reorders vertices; sequential coding keeps them). Each decoded
// point is matched to its source grid vertex by its lattice index: positions are lattice points,
// Draco's integers are their lattice indices, and Draco's own float dequantisation (what viewers
// decode) lands on them or, far from the quantisation origin, within a few ulps (seen on skirts of
// 100 m grids); the runtime dequantises the integers itself, exactly (tile.cpp). Values are
// UNSIGNED_SHORT normalised (u16 = round(u * 65535)), 0.002 texel apart from the exact centres.
std::vector<std::uint16_t> texcoordsInDecodedOrder(const std::vector<float>& decoded, const TileGeometry& geometry,
                                                   const float origin[3], double stepM, const std::string& tile,
                                                   std::vector<std::uint32_t>* sourceOf) {
  const std::size_t sources = geometry.positions.size() / 3;
  using Index = std::array<long long, 3>;
  auto indexOf = [&](const float* v) {
    Index k{};
    for (std::size_t a = 0; a < 3; ++a)
      k[a] = std::llround((static_cast<double>(v[a]) - static_cast<double>(origin[a])) / stepM);
    return k;
  };
  auto same = [&](std::size_t s, const float* v) {
    const float* q = &geometry.positions[s * 3];
    if (q[0] == v[0] && q[1] == v[1] && q[2] == v[2]) return true;  // the lattice floats themselves (nearly always)
    return indexOf(q) == indexOf(v);
  };
  // Built on first need only: with sequential coding every point is its own source vertex.
  std::map<Index, std::uint32_t> bySource;
  auto toU16 = [](float t) {
    const double q = std::round(static_cast<double>(t) * 65535.0);
    return static_cast<std::uint16_t>(std::clamp(q, 0.0, 65535.0));
  };
  const std::size_t points = decoded.size() / 3;
  std::vector<std::uint16_t> out(points * 2);
  sourceOf->assign(points, 0);
  for (std::size_t p = 0; p < points; ++p) {
    const float* v = &decoded[p * 3];
    std::size_t match = p;
    if (p >= sources || !same(p, v)) {
      if (bySource.empty())
        for (std::size_t k = 0; k < sources; ++k) bySource[indexOf(&geometry.positions[k * 3])] = static_cast<std::uint32_t>(k);
      const auto it = bySource.find(indexOf(v));
      if (it == bySource.end()) throw BakeError(ExitCode::Internal, kStage, "", "a decoded vertex matches no grid vertex", tile);
      match = it->second;
    }
    out[p * 2] = toU16(geometry.texcoords[match * 2]);
    out[p * 2 + 1] = toU16(geometry.texcoords[match * 2 + 1]);
    (*sourceOf)[p] = static_cast<std::uint32_t>(match);
  }
  return out;
}

// The tile root node's matrix (glTF, column-major): the tile's frame (ECEF-axis offsets) to its
// ENU frame in glTF's y-up convention, (east, up, -north). A rotation, so standalone viewers show
// the tile upright; 3D Tiles viewers undo it with the tile's transform.
json uprightMatrix(const LocalFrame& enu) {
  const Ecef e = enu.rotateToEcef({1, 0, 0}), n = enu.rotateToEcef({0, 1, 0}), u = enu.rotateToEcef({0, 0, 1});
  // Row r of the 3x3 part: east, up, -north; column c is ECEF axis c.
  const double rows[3][3] = {{e.x, e.y, e.z}, {u.x, u.y, u.z}, {-n.x, -n.y, -n.z}};
  json m = json::array();
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) m.push_back(c < 3 && r < 3 ? rows[r][c] : (c == 3 && r == 3 ? 1.0 : 0.0));
  return m;
}

}  // namespace

namespace {

// One Draco-coded triangle primitive and what its accessors must state.
struct DracoPrimitive {
  std::vector<std::uint8_t> bitstream;
  std::vector<float> positions;         // decoded, in Draco's point order
  std::vector<std::uint16_t> texcoords;  // the source's, in that order
  std::vector<std::uint32_t> decodedIndexOfSource;
  std::size_t faces = 0;
  std::array<double, 3> lo{}, hi{};
  std::uint32_t positionId = 0, normalId = 0;
};

DracoPrimitive encodeDraco(const TileGeometry& geometry, double stepM, const TileEncoding& encoding, const std::string& tile) {
  const std::size_t n = geometry.positions.size() / 3;
  draco::Mesh mesh;
  mesh.set_num_points(static_cast<std::uint32_t>(n));
  const int posId = addAttribute(mesh, draco::GeometryAttribute::POSITION, 3, geometry.positions);
  const int norId = addAttribute(mesh, draco::GeometryAttribute::NORMAL, 3, geometry.normals);
  const std::size_t faces = geometry.indices.size() / 3;
  mesh.SetNumFaces(faces);
  for (std::size_t f = 0; f < faces; ++f) {
    draco::Mesh::Face face;
    for (int k = 0; k < 3; ++k) face[k] = draco::PointIndex(geometry.indices[f * 3 + k]);
    mesh.SetFace(draco::FaceIndex(static_cast<std::uint32_t>(f)), face);
  }

  // Positions quantised on the tile's own lattice: origin at the lattice point of the smallest
  // coordinates, step = the lattice step, so Draco's integers are the lattice indices and its
  // decoder gives the lattice floats back exactly (checked below).
  float origin[3] = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                     std::numeric_limits<float>::max()};
  float extent = 0;
  for (std::size_t v = 0; v < n; ++v)
    for (int a = 0; a < 3; ++a) origin[a] = std::min(origin[a], geometry.positions[v * 3 + a]);
  for (std::size_t v = 0; v < n; ++v)
    for (int a = 0; a < 3; ++a) extent = std::max(extent, geometry.positions[v * 3 + a] - origin[a]);
  const int bits = quantizationBits(extent, stepM);
  if (bits > 24) throw BakeError(ExitCode::Internal, kStage, "", "the tile spans more than 2^24 lattice steps", tile);
  draco::Encoder encoder;
  encoder.SetAttributeExplicitQuantization(draco::GeometryAttribute::POSITION, bits, 3, origin,
                                           static_cast<float>(stepM * (std::ldexp(1.0, bits) - 1.0)));
  encoder.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, encoding.normalBits);
  encoder.SetSpeedOptions(encoding.dracoEncodingSpeed, encoding.dracoEncodingSpeed);
  const bool sequential = encoding.connectivity == DracoConnectivity::Sequential;
  if (sequential) {
    encoder.SetEncodingMethod(draco::MESH_SEQUENTIAL_ENCODING);
    // Without it the indices are stored as 3-byte varints: 3.3 times the Draco bytes.
    encoder.options().SetGlobalBool("compress_connectivity", true);
  } else {
    encoder.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  }
  if (!encoding.normalPrediction) {
    // Encoder::SetAttributePredictionScheme only offers difference or geometric prediction for
    // normals, so the option is set directly: Draco's normal encoder then creates no prediction
    // scheme and writes PREDICTION_NONE, which the decoders read like any unpredicted attribute
    // (checked: libdraco and three.js's DRACOLoader decoders give identical floats). A Draco
    // built with DRACO_DEBUG would assert here ("should never be reached"); release builds
    // return no scheme.
    encoder.options().SetAttributeInt(draco::GeometryAttribute::NORMAL, "prediction_scheme", draco::PREDICTION_NONE);
  }
  draco::EncoderBuffer buffer;
  const draco::Status status = encoder.EncodeMeshToBuffer(mesh, &buffer);
  if (!status.ok()) throw BakeError(ExitCode::Internal, kStage, "", std::string("Draco: ") + status.error_msg(), tile);
  if (sequential) {
    // Draco's decoder rejects a sequential mesh whose data after the face count is shorter than
    // 3 bytes per face ("Failed to decode geometry data."; MeshSequentialDecoder::
    // DecodeConnectivity, still so upstream): a plausibility check meant for uncompressed
    // indices, which compressed ones undercut on a regular grid. Checked with libdraco 1.5.5 and
    // the decoders three.js 0.187 bundles. Zero bytes after the bitstream satisfy it and are
    // never read. Andorra's tiles need none with unpredicted normals (up to 12 KB a tile with
    // delta-coded ones); flat terrain compresses further and gets some.
    constexpr std::size_t kHeaderBytes = 32;  // Draco header and the two varint counts, rounded up
    const std::size_t needed = faces * 3 + kHeaderBytes;
    if (buffer.size() < needed) {
      const std::vector<char> zeros(needed - buffer.size(), 0);
      buffer.Encode(zeros.data(), zeros.size());
    }
  }

  // The positions a reader decodes, in its point order: the accessors must state their count and
  // bounds. Sequential coding keeps the source's points in their order and codes the quantised
  // integers losslessly, so those positions are Draco's own quantisation and dequantisation of
  // the source (AttributeQuantizationTransform: the code its encoder and decoder run), computed
  // here without decoding the bitstream, which was a third of this stage's time
  // (docs/design/bake-throughput.md; test_encode_tile checks them against Draco's decoder).
  // Edgebreaker reorders the points: its bitstream is decoded once.
  DracoPrimitive out;
  out.bitstream.assign(buffer.data(), buffer.data() + buffer.size());
  std::unique_ptr<draco::Mesh> back;
  std::unique_ptr<draco::PointAttribute> dequantized;
  const draco::PointAttribute* pos = nullptr;
  std::size_t points = n;
  if (sequential) {
    const draco::PointAttribute& source = *mesh.attribute(posId);
    draco::AttributeQuantizationTransform quantization;
    if (!quantization.SetParameters(bits, origin, 3, static_cast<float>(stepM * (std::ldexp(1.0, bits) - 1.0))))
      throw BakeError(ExitCode::Internal, kStage, "", "Draco: invalid position quantisation", tile);
    const std::unique_ptr<draco::PointAttribute> integers =
        quantization.InitTransformedAttribute(source, static_cast<int>(n));
    dequantized = std::make_unique<draco::PointAttribute>();
    dequantized->Init(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32, false, n);
    if (!quantization.TransformAttribute(source, {}, integers.get()) ||
        !quantization.InverseTransformAttribute(*integers, dequantized.get()))
      throw BakeError(ExitCode::Internal, kStage, "", "Draco: position quantisation failed", tile);
    pos = dequantized.get();
    out.faces = faces;
  } else {
    draco::DecoderBuffer in;
    in.Init(buffer.data(), buffer.size());
    draco::Decoder decoder;
    auto decoded = decoder.DecodeMeshFromBuffer(&in);
    if (!decoded.ok())
      throw BakeError(ExitCode::Internal, kStage, "", std::string("Draco round trip: ") + decoded.status().error_msg(),
                      tile);
    back = std::move(decoded).value();
    pos = back->GetAttributeByUniqueId(mesh.attribute(posId)->unique_id());
    points = back->num_points();
    out.faces = back->num_faces();
  }
  out.positions.resize(points * 3);
  out.lo = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max(), std::numeric_limits<double>::max()};
  out.hi = {-out.lo[0], -out.lo[1], -out.lo[2]};
  for (std::uint32_t p = 0; p < points; ++p) {
    float* v = &out.positions[static_cast<std::size_t>(p) * 3];
    pos->ConvertValue<float, 3>(back ? pos->mapped_index(draco::PointIndex(p)) : draco::AttributeValueIndex(p), v);
    for (int a = 0; a < 3; ++a) {
      out.lo[a] = std::min(out.lo[a], static_cast<double>(v[a]));
      out.hi[a] = std::max(out.hi[a], static_cast<double>(v[a]));
    }
  }
  // Raises if a decoded position is not a source lattice point.
  std::vector<std::uint32_t> sourceOf;
  out.texcoords = texcoordsInDecodedOrder(out.positions, geometry, origin, stepM, tile, &sourceOf);
  out.decodedIndexOfSource.assign(n, 0);
  for (std::uint32_t d = 0; d < sourceOf.size(); ++d) out.decodedIndexOfSource[sourceOf[d]] = d;
  out.positionId = mesh.attribute(posId)->unique_id();
  out.normalId = mesh.attribute(norId)->unique_id();
  return out;
}

// The skirt of a tile (schemas/tile-format.md, "Skirts"): below each edge of the surface a wall
// `depthM` deep along the tile's up, its top the edge vertices, its bottom their copies lowered
// (on the lattice), the border normals and texture coordinates copied. Two triangles per edge
// segment; the skirt's material is double-sided, so the winding does not matter.
TileGeometry makeSkirt(const TileGeometry& g, const TileLattice& lattice, double depthM) {
  TileGeometry skirt;
  skirt.range = g.range;
  const Ecef up = lattice.enu.rotateToEcef({0, 0, 1});
  for (const auto& edge : g.edges) {
    if (edge.size() < 2) continue;
    const auto first = static_cast<std::uint32_t>(skirt.positions.size() / 3);
    for (const std::uint32_t v : edge) {
      const float* p = &g.positions[static_cast<std::size_t>(v) * 3];
      const Ecef low{lattice.origin.x + p[0] - depthM * up.x, lattice.origin.y + p[1] - depthM * up.y,
                     lattice.origin.z + p[2] - depthM * up.z};
      const auto q = latticeOffset(lattice, low);
      skirt.positions.insert(skirt.positions.end(), {p[0], p[1], p[2], q[0], q[1], q[2]});
      for (int copy = 0; copy < 2; ++copy) {
        skirt.normals.insert(skirt.normals.end(), {g.normals[v * 3], g.normals[v * 3 + 1], g.normals[v * 3 + 2]});
        skirt.texcoords.insert(skirt.texcoords.end(), {g.texcoords[v * 2], g.texcoords[v * 2 + 1]});
      }
    }
    for (std::uint32_t k = 0; k + 1 < edge.size(); ++k) {
      const std::uint32_t top = first + 2 * k, bottom = top + 1, nextTop = top + 2, nextBottom = top + 3;
      skirt.indices.insert(skirt.indices.end(), {top, bottom, nextTop, nextTop, bottom, nextBottom});
    }
  }
  return skirt;
}

// A Draco primitive's accessors (POSITION, NORMAL, TEXCOORD_0, indices) and its JSON, the
// texture coordinates in a plain bufferView appended through `out`.
json dracoPrimitiveJson(GltfAppender& out, json& doc, const DracoPrimitive& d, int material) {
  const int bitstream = out.rawView(d.bitstream.data(), d.bitstream.size());
  const int uvView = out.view(d.texcoords.data(), d.texcoords.size() * sizeof(std::uint16_t), kArrayBuffer);
  const std::size_t points = d.positions.size() / 3;
  auto& accessors = doc["accessors"];
  const auto position = accessors.size();
  accessors.push_back({{"componentType", kFloat}, {"count", points}, {"type", "VEC3"}, {"min", d.lo}, {"max", d.hi}});
  accessors.push_back({{"componentType", kFloat}, {"count", points}, {"type", "VEC3"}});
  accessors.push_back({{"bufferView", uvView}, {"componentType", kUint16}, {"normalized", true}, {"count", points}, {"type", "VEC2"}});
  accessors.push_back({{"componentType", kUint32}, {"count", d.faces * 3}, {"type", "SCALAR"}});
  // TEXCOORD_0 is a plain accessor (KHR_draco_mesh_compression leaves attributes it does not
  // list uncompressed), so the runtime never runs Draco's texture-coordinate decoder.
  return {{"attributes", {{"POSITION", position}, {"NORMAL", position + 1}, {"TEXCOORD_0", position + 2}}},
          {"indices", position + 3},
          {"material", material},
          {"mode", 4},
          {"extensions",
           {{"KHR_draco_mesh_compression",
             {{"bufferView", bitstream}, {"attributes", {{"POSITION", d.positionId}, {"NORMAL", d.normalId}}}}}}}};
}

// One terrain primitive (the surface or its skirt) written through `out`, and what the tile needs
// from it: the positions a reader decodes, in its point order, and where each source vertex went.
struct EncodedPrimitive {
  json primitive;
  std::vector<float> positions;
  std::vector<std::uint32_t> decodedIndexOfSource;
  std::size_t faces = 0;
};

EncodedPrimitive encodePrimitive(GltfAppender& out, json& doc, const TileGeometry& g, double stepM,
                                 const TileEncoding& encoding, int material, const std::string& tile) {
  EncodedPrimitive p;
  if (encoding.codec == TileCodec::Draco) {
    DracoPrimitive d = encodeDraco(g, stepM, encoding, tile);
    p.primitive = dracoPrimitiveJson(out, doc, d, material);
    p.positions = std::move(d.positions);
    p.decodedIndexOfSource = std::move(d.decodedIndexOfSource);
    p.faces = d.faces;
    return p;
  }
  // meshopt keeps the bake's vertex and triangle order and gives the lattice floats back exactly
  // (encode_meshopt.h), so the decoded points are the source vertices, index for index.
  std::vector<std::uint32_t> sourceOf;
  const float origin[3] = {0, 0, 0};  // lattice indices from the tile's own origin
  const std::vector<std::uint16_t> uv = texcoordsInDecodedOrder(g.positions, g, origin, stepM, tile, &sourceOf);
  const std::size_t n = g.positions.size() / 3;
  p.primitive = {{"attributes",
                  {{"POSITION", appendLatticePositions(out, g.positions, stepM, tile)},
                   {"NORMAL", appendOctahedralNormals(out, g.normals, encoding.normalBits, tile)},
                   {"TEXCOORD_0", appendTexcoords(out, uv, tile)}}},
                 {"indices", appendTriangles(out, g.indices, n, tile)},
                 {"material", material},
                 {"mode", 4}};
  p.positions = g.positions;
  p.decodedIndexOfSource = std::move(sourceOf);
  p.faces = g.indices.size() / 3;
  return p;
}

}  // namespace

int tileFormatVersion(TileCodec codec) {
  return codec == TileCodec::Meshopt ? 5 : 4;
}

EncodedTile encodeTile(const TileGeometry& geometry, std::span<const std::uint8_t> png, const TileLattice& lattice,
                       const TileEncoding& encoding, const TileMetadata& meta, const TileOverlay& overlay) {
  const std::string tile = tileName(meta.address);
  const bool draco = encoding.codec == TileCodec::Draco;
  json doc;
  json meta3 = {{"format_version", tileFormatVersion(encoding.codec)},
                {"tile", {meta.address.x, meta.address.y}},
                {"level", meta.address.level},
                {"bake_id", meta.bakeId},
                {"grid_range", {geometry.range.i0, geometry.range.j0, geometry.range.i1, geometry.range.j1}},
                {"filled_vertices", meta.filledVertices},
                {"geometric_error_m", meta.geometricErrorM},
                {"frame",
                 {{"kind", "ecef-offset"},
                  {"ecef_origin_m", {lattice.origin.x, lattice.origin.y, lattice.origin.z}},
                  {"lattice_step_m", lattice.stepM}}}};
  if (meta.partial) meta3["partial"] = true;
  doc["asset"] = {{"version", "2.0"}, {"generator", "clearroute-bake"}, {"extras", {{"clearroute", meta3}}}};
  doc["extensionsUsed"] = json::array({"CESIUM_tile_edges"});
  doc["extensionsRequired"] = json::array();
  if (draco) {
    doc["extensionsUsed"].push_back("KHR_draco_mesh_compression");
    doc["extensionsRequired"].push_back("KHR_draco_mesh_compression");
  }
  doc["scene"] = kViewScene;
  doc["scenes"] = {{{"name", "terrain and roads"}, {"nodes", {0}}}, {{"name", "landmarks"}, {"nodes", json::array()}}};
  doc["nodes"] = {{{"name", "tile " + tile}, {"matrix", uprightMatrix(lattice.enu)}, {"children", {1}}},
                  {{"name", "terrain"}, {"mesh", 0}}};
  doc["accessors"] = json::array();
  doc["bufferViews"] = json::array();
  constexpr int kLinear = 9729, kClampToEdge = 33071;
  doc["samplers"] = {{{"magFilter", kLinear}, {"minFilter", kLinear}, {"wrapS", kClampToEdge}, {"wrapT", kClampToEdge}}};
  doc["textures"] = {{{"sampler", 0}, {"source", 0}}};
  const json pbr = {{"baseColorTexture", {{"index", 0}}}, {"metallicFactor", 0.0}, {"roughnessFactor", 1.0}};
  doc["materials"] = {{{"name", "terrain"}, {"pbrMetallicRoughness", pbr}},
                      {{"name", "skirt"}, {"pbrMetallicRoughness", pbr}, {"doubleSided", true}}};

  // Binary chunk, each piece 8-byte aligned: the surface's data (Draco: its bitstream in
  // bufferView 0 and its texture coordinates; meshopt: its four compressed streams), the PNG,
  // then the tile edges, the skirt, the landmarks and the roads.
  std::vector<std::uint8_t> bin;
  GltfAppender appender(doc, bin);
  EncodedPrimitive surface = encodePrimitive(appender, doc, geometry, lattice.stepM, encoding, 0, tile);
  doc["images"] = {{{"bufferView", appender.rawView(png.data(), png.size())}, {"mimeType", "image/png"}}};
  // The tile's edges (CESIUM_tile_edges): indices of the surface's vertices along its west,
  // south, east and north edges, in decoded order.
  json edges = json::object();
  const char* sides[4] = {"left", "bottom", "right", "top"};
  for (std::size_t side = 0; side < 4; ++side) {
    std::vector<std::uint32_t> idx;
    for (const std::uint32_t v : geometry.edges[side]) idx.push_back(surface.decodedIndexOfSource[v]);
    edges[sides[side]] =
        draco ? appender.accessor(appender.rawView(idx.data(), idx.size() * 4), kUint32, idx.size(), "SCALAR")
              : appendIndexSequence(appender, idx, 0, tile);
  }
  surface.primitive["extensions"]["CESIUM_tile_edges"] = edges;
  json primitives = json::array({surface.primitive});
  std::size_t skirtVertices = 0, skirtTriangles = 0;
  if (encoding.skirtDepthM > 0) {
    const TileGeometry skirt = makeSkirt(geometry, lattice, encoding.skirtDepthM);
    if (!skirt.indices.empty()) {
      EncodedPrimitive wall = encodePrimitive(appender, doc, skirt, lattice.stepM, encoding, 1, tile);
      skirtVertices = wall.positions.size() / 3;
      skirtTriangles = wall.faces;
      primitives.push_back(std::move(wall.primitive));
    }
  }
  doc["meshes"] = {{{"name", "terrain"}, {"primitives", primitives}}};
  OverlayAccessors overlayAccessors(appender, !draco, lattice.stepM, tile);
  appendOverlay(overlayAccessors, overlay, encoding.roadDisplayLiftM);
  if (doc["scenes"][kDataScene]["nodes"].empty()) doc["scenes"].erase(kDataScene);  // no landmarks
  const bool unlit = doc["materials"].size() > 2;
  if (unlit) doc["extensionsUsed"].push_back("KHR_materials_unlit");
  doc["buffers"] = {{{"byteLength", bin.size()}}};
  if (!draco) finishMeshoptDocument(doc, appender);
  if (doc["extensionsRequired"].empty()) doc.erase("extensionsRequired");

  EncodedTile out;
  out.glb = composeGlb(doc.dump(), bin);
  out.vertices = surface.positions.size() / 3;
  out.triangles = surface.faces;
  out.skirtVertices = skirtVertices;
  out.skirtTriangles = skirtTriangles;
  out.bounds = tileBounds(surface.positions, lattice.enu);
  return out;
}

TileBounds tileBounds(std::span<const float> positions, const LocalFrame& enu) {
  TileBounds b;
  b.min = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max(), std::numeric_limits<double>::max()};
  b.max = {-b.min[0], -b.min[1], -b.min[2]};
  for (std::size_t v = 0; v + 2 < positions.size(); v += 3) {
    const Enu e = enu.rotateFromEcef({positions[v], positions[v + 1], positions[v + 2]});
    const double p[3] = {e.e, e.n, e.u};
    for (int a = 0; a < 3; ++a) {
      b.min[a] = std::min(b.min[a], p[a]);
      b.max[a] = std::max(b.max[a], p[a]);
    }
  }
  return b;
}

}  // namespace clearroute::bake
