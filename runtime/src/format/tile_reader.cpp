// The one reader of clearroute tiles (schemas/tile-format.md). The bake's tests and the runtime
// both decode through here. Safe on untrusted bytes: every index and length is checked, and no
// exception escapes.
#include <clearroute/glb.h>
#include <clearroute/tile.h>

#include <draco/compression/decode.h>
#include <nlohmann/json.hpp>

#include <exception>

namespace clearroute {
namespace {

using nlohmann::json;

// Copies one decoded Draco attribute into a flat float array with `dims` values per point.
bool copyAttribute(const draco::Mesh& mesh, int uniqueId, int dims, std::vector<float>& out,
                   ErrorList& errors, const char* name) {
  const draco::PointAttribute* attr = mesh.GetAttributeByUniqueId(static_cast<uint32_t>(uniqueId));
  if (attr == nullptr || attr->num_components() != dims) {
    errors.addError(std::string("tile: Draco data has no usable ") + name + " attribute");
    return false;
  }
  const std::size_t n = mesh.num_points();
  out.resize(n * static_cast<std::size_t>(dims));
  for (std::size_t p = 0; p < n; ++p) {
    const auto index = attr->mapped_index(draco::PointIndex(static_cast<uint32_t>(p)));
    bool converted = false;
    if (dims == 3) {
      converted = attr->ConvertValue<float, 3>(index, out.data() + p * 3);
    } else if (dims == 2) {
      converted = attr->ConvertValue<float, 2>(index, out.data() + p * 2);
    }
    if (!converted) {
      errors.addError(std::string("tile: cannot read ") + name + " values");
      return false;
    }
  }
  return true;
}

// glTF y-up (x, y, z) = (east, up, -north) back to ENU, in place.
void yUpToEnu(std::vector<float>& xyz) {
  for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) {
    const float up = xyz[i + 1];
    xyz[i + 1] = -xyz[i + 2];
    xyz[i + 2] = up;
  }
}

std::span<const std::uint8_t> bufferViewBytes(const json& doc, std::size_t view,
                                              std::span<const std::uint8_t> bin, ErrorList& errors) {
  const auto& views = doc.at("bufferViews");
  if (view >= views.size()) {
    errors.addError("tile: bufferView index out of range");
    return {};
  }
  const auto& v = views[view];
  if (v.value("buffer", 0) != 0) {
    errors.addError("tile: bufferView refers to an external buffer");
    return {};
  }
  const std::size_t offset = v.value("byteOffset", std::size_t{0});
  const std::size_t length = v.at("byteLength").get<std::size_t>();
  if (offset > bin.size() || length > bin.size() - offset) {
    errors.addError("tile: bufferView runs past the binary chunk");
    return {};
  }
  return bin.subspan(offset, length);
}

void decodeInto(std::span<const std::uint8_t> bytes, Result<TileMesh>& result) {
  auto glb = parseGlb(bytes);
  if (!glb.ok()) {
    result.errors.merge(glb.errors);
    return;
  }
  const json doc = json::parse(glb.value->json);  // throws on malformed JSON; caught by caller
  TileMesh tile;

  const auto& meta = doc.at("asset").at("extras").at("clearroute");
  tile.formatVersion = meta.at("format_version").get<int>();
  if (tile.formatVersion < 1 || tile.formatVersion > kTileFormatVersion) {
    result.errors.addError("tile: format version " + std::to_string(tile.formatVersion) +
                           " is newer than this reader (" + std::to_string(kTileFormatVersion) + ")");
    return;
  }
  tile.address = {meta.at("tile").at(0).get<int>(), meta.at("tile").at(1).get<int>()};
  tile.bakeId = meta.value("bake_id", std::string{});

  const auto& prim = doc.at("meshes").at(0).at("primitives").at(0);
  const auto& draco = prim.at("extensions").at("KHR_draco_mesh_compression");
  const auto compressed =
      bufferViewBytes(doc, draco.at("bufferView").get<std::size_t>(), glb.value->bin, result.errors);
  if (result.errors.hasErrors()) return;

  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(compressed.data()), compressed.size());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok()) {
    result.errors.addError(std::string("tile: Draco decode failed: ") + decoded.status().error_msg());
    return;
  }
  const std::unique_ptr<draco::Mesh> mesh = std::move(decoded).value();
  const auto& ids = draco.at("attributes");
  if (!copyAttribute(*mesh, ids.at("POSITION").get<int>(), 3, tile.positions, result.errors, "POSITION") ||
      !copyAttribute(*mesh, ids.at("NORMAL").get<int>(), 3, tile.normals, result.errors, "NORMAL") ||
      !copyAttribute(*mesh, ids.at("TEXCOORD_0").get<int>(), 2, tile.texcoords, result.errors, "TEXCOORD_0"))
    return;
  yUpToEnu(tile.positions);
  yUpToEnu(tile.normals);

  const std::uint32_t points = mesh->num_points();
  tile.indices.resize(static_cast<std::size_t>(mesh->num_faces()) * 3);
  for (draco::FaceIndex f(0); f < mesh->num_faces(); ++f) {
    const auto& face = mesh->face(f);
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = face[k].value();
      if (v >= points) {
        result.errors.addError("tile: triangle index out of range");
        return;
      }
      tile.indices[f.value() * 3 + static_cast<std::size_t>(k)] = v;
    }
  }

  if (doc.contains("images") && !doc["images"].empty()) {
    const auto png = bufferViewBytes(doc, doc["images"][0].at("bufferView").get<std::size_t>(),
                                     glb.value->bin, result.errors);
    if (result.errors.hasErrors()) return;
    tile.texturePng.assign(png.begin(), png.end());
  }
  result.value = std::move(tile);
}

}  // namespace

std::string tileName(TileAddress a) { return std::to_string(a.x) + "_" + std::to_string(a.y); }

Result<TileMesh> decodeTile(std::span<const std::uint8_t> glb) {
  Result<TileMesh> result;
  try {
    decodeInto(glb, result);
  } catch (const std::exception& e) {
    // nlohmann::json reports missing keys and wrong types by throwing; we turn that into data.
    result.value.reset();
    result.errors.addError(std::string("tile: malformed glTF JSON: ") + e.what());
  }
  if (result.errors.hasErrors()) result.value.reset();
  return result;
}

}  // namespace clearroute
