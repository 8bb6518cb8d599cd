#include "encode_tile.h"

#include "bake_error.h"

#include <clearroute/glb.h>

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <limits>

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

}  // namespace

EncodedTile encodeTile(const TileGeometry& geometry, std::span<const std::uint8_t> png, const Quantization& q,
                       const TileEncoding& encoding, const TileMetadata& meta) {
  const std::string tile = tileName(meta.address);
  const std::size_t n = geometry.positionsGltf.size() / 3;
  draco::Mesh mesh;
  mesh.set_num_points(static_cast<std::uint32_t>(n));
  const int posId = addAttribute(mesh, draco::GeometryAttribute::POSITION, 3, geometry.positionsGltf);
  const int norId = addAttribute(mesh, draco::GeometryAttribute::NORMAL, 3, geometry.normalsGltf);
  const int uvId = addAttribute(mesh, draco::GeometryAttribute::TEX_COORD, 2, geometry.texcoords);
  const std::size_t faces = geometry.indices.size() / 3;
  mesh.SetNumFaces(faces);
  for (std::size_t f = 0; f < faces; ++f) {
    draco::Mesh::Face face;
    for (int k = 0; k < 3; ++k) face[k] = draco::PointIndex(geometry.indices[f * 3 + k]);
    mesh.SetFace(draco::FaceIndex(static_cast<std::uint32_t>(f)), face);
  }

  draco::Encoder encoder;
  const float origin[3] = {static_cast<float>(q.origin[0]), static_cast<float>(q.origin[1]),
                           static_cast<float>(q.origin[2])};
  encoder.SetAttributeExplicitQuantization(draco::GeometryAttribute::POSITION, q.bits, 3, origin,
                                           static_cast<float>(q.rangeM));
  encoder.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, encoding.normalBits);
  encoder.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, encoding.texcoordBits);
  encoder.SetSpeedOptions(encoding.dracoEncodingSpeed, encoding.dracoEncodingSpeed);
  encoder.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  draco::EncoderBuffer buffer;
  const draco::Status status = encoder.EncodeMeshToBuffer(mesh, &buffer);
  if (!status.ok()) throw BakeError(ExitCode::Internal, kStage, "", std::string("Draco: ") + status.error_msg(), tile);

  // Decode once: the accessors must state the decoded counts and bounds, and this proves the
  // bitstream round-trips before it is written.
  draco::DecoderBuffer in;
  in.Init(buffer.data(), buffer.size());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&in);
  if (!decoded.ok())
    throw BakeError(ExitCode::Internal, kStage, "", std::string("Draco round trip: ") + decoded.status().error_msg(), tile);
  const std::unique_ptr<draco::Mesh> back = std::move(decoded).value();
  const draco::PointAttribute* pos = back->GetAttributeByUniqueId(mesh.attribute(posId)->unique_id());
  std::array<double, 3> lo{std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
                           std::numeric_limits<double>::max()};
  std::array<double, 3> hi{-lo[0], -lo[1], -lo[2]};
  for (draco::PointIndex p(0); p < back->num_points(); ++p) {
    float v[3];
    pos->ConvertValue<float, 3>(pos->mapped_index(p), v);
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], static_cast<double>(v[a]));
      hi[a] = std::max(hi[a], static_cast<double>(v[a]));
    }
  }
  const std::size_t points = back->num_points();

  // Binary chunk: the Draco bitstream, then the PNG, each 4-byte aligned.
  std::vector<std::uint8_t> bin(buffer.data(), buffer.data() + buffer.size());
  const std::size_t dracoLength = bin.size();
  bin.resize((bin.size() + 3) & ~std::size_t{3}, 0);
  const std::size_t pngOffset = bin.size();
  bin.insert(bin.end(), png.begin(), png.end());

  using nlohmann::json;
  json doc;
  doc["asset"] = {{"version", "2.0"},
                  {"generator", "clearroute-bake"},
                  {"extras",
                   {{"clearroute",
                     {{"format_version", kTileFormatVersion},
                      {"tile", {meta.address.x, meta.address.y}},
                      {"bake_id", meta.bakeId},
                      {"grid_range", {geometry.range.i0, geometry.range.j0, geometry.range.i1, geometry.range.j1}},
                      {"filled_vertices", meta.filledVertices}}}}}};
  doc["extensionsUsed"] = {"KHR_draco_mesh_compression"};
  doc["extensionsRequired"] = {"KHR_draco_mesh_compression"};
  doc["scene"] = 0;
  doc["scenes"] = {{{"nodes", {0}}}};
  doc["nodes"] = {{{"name", "terrain " + tile}, {"mesh", 0}}};
  json attributes = {{"POSITION", 0}, {"NORMAL", 1}, {"TEXCOORD_0", 2}};
  json dracoAttributes = {{"POSITION", mesh.attribute(posId)->unique_id()},
                          {"NORMAL", mesh.attribute(norId)->unique_id()},
                          {"TEXCOORD_0", mesh.attribute(uvId)->unique_id()}};
  doc["meshes"] = {{{"name", "terrain"},
                    {"primitives",
                     {{{"attributes", attributes},
                       {"indices", 3},
                       {"material", 0},
                       {"mode", 4},
                       {"extensions", {{"KHR_draco_mesh_compression", {{"bufferView", 0}, {"attributes", dracoAttributes}}}}}}}}}};
  constexpr int kFloat = 5126, kUint32 = 5125;
  doc["accessors"] = {
      {{"componentType", kFloat}, {"count", points}, {"type", "VEC3"}, {"min", lo}, {"max", hi}},
      {{"componentType", kFloat}, {"count", points}, {"type", "VEC3"}},
      {{"componentType", kFloat}, {"count", points}, {"type", "VEC2"}},
      {{"componentType", kUint32}, {"count", back->num_faces() * 3}, {"type", "SCALAR"}},
  };
  doc["bufferViews"] = {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", dracoLength}},
                        {{"buffer", 0}, {"byteOffset", pngOffset}, {"byteLength", png.size()}}};
  doc["buffers"] = {{{"byteLength", bin.size()}}};
  doc["images"] = {{{"bufferView", 1}, {"mimeType", "image/png"}}};
  constexpr int kLinear = 9729, kClampToEdge = 33071;
  doc["samplers"] = {{{"magFilter", kLinear}, {"minFilter", kLinear}, {"wrapS", kClampToEdge}, {"wrapT", kClampToEdge}}};
  doc["textures"] = {{{"sampler", 0}, {"source", 0}}};
  doc["materials"] = {{{"name", "terrain"},
                       {"pbrMetallicRoughness",
                        {{"baseColorTexture", {{"index", 0}}}, {"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}}}};

  EncodedTile out;
  out.glb = composeGlb(doc.dump(), bin);
  out.vertices = points;
  out.triangles = back->num_faces();
  // glTF (x, y, z) = (e, u, -n).
  out.minEnu = {lo[0], -hi[2], lo[1]};
  out.maxEnu = {hi[0], -lo[2], hi[1]};
  return out;
}

}  // namespace clearroute::bake
