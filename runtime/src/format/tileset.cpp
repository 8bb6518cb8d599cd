// Reader of tileset.json (3D Tiles 1.1) with clearroute's extras
// (schemas/tileset-extras.schema.json). Never throws.
//
// The tile tree is walked iteratively with an explicit stack: a loop over nodes, each handled by
// readNode(). Anything implausible (tileset.h, TilesetLimits) is an error, not a crash or a cost.
#include "format/json_read.h"

#include <clearroute/sha256.h>
#include <clearroute/tileset.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <exception>
#include <stdexcept>

namespace clearroute {
namespace {

using nlohmann::json;

using TilesetError = std::runtime_error;  // malformed or implausible; caught by parseTileset
namespace jr = json_read;

template <std::size_t N>
std::array<double, N> readArray(const json& j, const std::string& what) {
  std::array<double, N> out{};
  if (!j.is_array() || j.size() != N) throw TilesetError(what + ": expected " + std::to_string(N) + " numbers");
  for (std::size_t i = 0; i < N; ++i) out[i] = jr::finite(j[i], what);
  return out;
}

// A bounding box is plausible when its numbers are finite (readArray), every half-axis is at most
// maxHalfAxisM long and its centre lies within maxCentreDistanceM of the frame origin.
void checkBox(const TileBox& b, const TilesetLimits& limits, const std::string& tile) {
  for (int axis = 0; axis < 3; ++axis) {
    const double* h = &b[static_cast<std::size_t>(3 + 3 * axis)];
    if (std::hypot(h[0], h[1], h[2]) > limits.maxHalfAxisM)
      throw TilesetError(tile + ": bounding box half-axis longer than " + std::to_string(limits.maxHalfAxisM / 1000) +
                         " km (implausible)");
  }
  if (std::hypot(b[0], b[1], b[2]) > limits.maxCentreDistanceM)
    throw TilesetError(tile + ": bounding box centre more than " + std::to_string(limits.maxCentreDistanceM / 1000) +
                       " km from the tileset frame's origin (implausible)");
}

// Integrity fields of a content tile (content.extras.clearroute), all optional.
void readIntegrity(const json& content, TilesetTile& t, const std::string& tile) {
  if (!content.contains("extras") || !content["extras"].contains("clearroute")) return;
  const json& x = content["extras"]["clearroute"];
  if (x.contains("sha256")) {
    t.sha256 = x["sha256"].get<std::string>();
    if (!isSha256Hex(t.sha256)) throw TilesetError(tile + ": sha256 is not 64 lower-case hex digits");
  }
  if (x.contains("bake_id")) {
    t.bakeId = x["bake_id"].get<std::string>();
    if (!isSha256Hex(t.bakeId)) throw TilesetError(tile + ": bake_id is not 64 lower-case hex digits");
  }
  if (x.contains("bytes")) {
    t.bytes = jr::count(x["bytes"], std::size_t{1} << 40, tile + " bytes");
    if (t.bytes == 0) throw TilesetError(tile + ": bytes must be positive");
  }
}

// One node of the tile tree: its content tile, if any (the walk handles the children).
void readNode(const json& node, const TilesetInfo& info, const TilesetLimits& limits, std::vector<TilesetTile>& out) {
  if (!node.is_object()) throw TilesetError("a tile of the tree is not a JSON object");
  if (!node.contains("content")) return;
  TilesetTile t;
  const json& content = node["content"];
  t.uri = content.at("uri").get<std::string>();
  const auto& at = node.at("extras").at("clearroute").at("tile");
  if (!at.is_array() || at.size() != 2) throw TilesetError("tile " + t.uri + ": extras.clearroute.tile is not [x, y]");
  t.address = {jr::small(at[0], 0, info.tileCount[0] - 1, "tile " + t.uri + ": x"),
               jr::small(at[1], 0, info.tileCount[1] - 1, "tile " + t.uri + ": y")};
  const std::string name = "tile " + tileName(t.address);
  t.box = readArray<12>(node.at("boundingVolume").at("box"), name + " bounding box");
  checkBox(t.box, limits, name);
  readIntegrity(content, t, name);
  out.push_back(std::move(t));
}

// The tile tree, depth first in document order, without recursion.
void readTree(const json& root, TilesetInfo& info, const TilesetLimits& limits) {
  struct Pending {
    const json* node;
    int depth;
  };
  std::vector<Pending> stack = {{&root, 0}};
  std::size_t nodes = 0;
  while (!stack.empty()) {
    const Pending p = stack.back();
    stack.pop_back();
    if (++nodes > limits.maxTiles)
      throw TilesetError("the tile tree has more than " + std::to_string(limits.maxTiles) + " tiles");
    readNode(*p.node, info, limits, info.tiles);
    if (!p.node->contains("children")) continue;
    const json& children = (*p.node)["children"];
    if (!children.is_array()) throw TilesetError("children is not an array");
    if (children.empty()) continue;
    if (p.depth + 1 > limits.maxDepth)
      throw TilesetError("the tile tree is deeper than " + std::to_string(limits.maxDepth) + " levels");
    for (auto it = children.rbegin(); it != children.rend(); ++it) stack.push_back({&*it, p.depth + 1});
  }
  std::vector<std::uint8_t> seen(
      static_cast<std::size_t>(info.tileCount[0]) * static_cast<std::size_t>(info.tileCount[1]), 0);
  for (const TilesetTile& t : info.tiles) {
    auto& s = seen[static_cast<std::size_t>(t.address.y) * static_cast<std::size_t>(info.tileCount[0]) +
                   static_cast<std::size_t>(t.address.x)];
    if (s) throw TilesetError("tile " + tileName(t.address) + " is listed twice");
    s = 1;
  }
}

void parseInto(std::string_view text, const TilesetLimits& limits, Result<TilesetInfo>& result) {
  if (text.size() > limits.maxBytes)
    throw TilesetError(std::to_string(text.size()) + " bytes, more than the limit of " +
                       std::to_string(limits.maxBytes));
  const json doc = json::parse(text);  // iterative parser; the DOM frees itself iteratively too
  if (doc.at("asset").at("version").get<std::string>() != "1.1")
    result.errors.addWarning("tileset: asset.version is not 1.1");
  const auto& meta = doc.at("extras").at("clearroute");
  TilesetInfo info;
  info.formatVersion = jr::small(meta.at("format_version"), 0, 1 << 30, "format_version");
  if (info.formatVersion < 1 || info.formatVersion > kTileFormatVersion)
    throw TilesetError("format version " + std::to_string(info.formatVersion) + " is not readable by this build");
  const auto& origin = meta.at("frame").at("origin");
  const double lat = jr::finite(origin.at("lat_deg"), "frame origin latitude");
  const double lon = jr::finite(origin.at("lon_deg"), "frame origin longitude");
  const double height = jr::finite(origin.at("height_m"), "frame origin height");
  if (std::abs(lat) > 90 || std::abs(lon) > 180 || std::abs(height) > 1e5)
    throw TilesetError("frame origin outside the WGS84 range");
  info.frame = LocalFrame(Geodetic{lat, lon, height});
  info.rootTransform = readArray<16>(doc.at("root").at("transform"), "root.transform");
  info.crsName = meta.at("crs").at("name").get<std::string>();
  info.crsWkt = meta.at("crs").at("wkt").get<std::string>();
  info.bakeId = meta.value("bake_id", std::string{});
  const auto& grid = meta.at("grid");
  info.gridSpacingM = jr::finite(grid.at("spacing_m"), "grid spacing");
  if (!(info.gridSpacingM > 0)) throw TilesetError("grid spacing must be positive");
  info.tileCells = jr::small(grid.at("tile_cells"), 1, 1 << 30, "grid tile_cells");
  info.gridOriginM = readArray<2>(grid.at("origin_m"), "grid origin");
  info.gridVertices = {jr::small(grid.at("vertices").at(0), 2, 1 << 30, "grid vertices x"),
                       jr::small(grid.at("vertices").at(1), 2, 1 << 30, "grid vertices y")};
  const int maxCount = static_cast<int>(std::min<std::size_t>(limits.maxTiles, std::size_t{1} << 30));
  info.tileCount = {jr::small(grid.at("tiles").at(0), 1, maxCount, "grid tiles x"),
                    jr::small(grid.at("tiles").at(1), 1, maxCount, "grid tiles y")};
  if (static_cast<std::size_t>(info.tileCount[0]) * static_cast<std::size_t>(info.tileCount[1]) > limits.maxTiles)
    throw TilesetError("the grid has more than " + std::to_string(limits.maxTiles) + " tiles");
  if (meta.contains("view_directions"))
    for (const auto& d : meta.at("view_directions")) {
      if (info.viewDirections.size() >= static_cast<std::size_t>(kViewMaskWords) * 32)
        throw TilesetError("more view directions than a landmark mask holds");
      info.viewDirections.push_back(readArray<3>(d, "view direction"));
    }
  readTree(doc.at("root"), info, limits);
  indexTiles(info);
  result.value = std::move(info);
}

}  // namespace

Result<TilesetInfo> parseTileset(std::string_view text, const TilesetLimits& limits) {
  Result<TilesetInfo> result;
  try {
    parseInto(text, limits, result);
  } catch (const json::exception& e) {  // syntax, missing keys, wrong types
    result.errors.addError(std::string("tileset: malformed tileset.json: ") + e.what());
  } catch (const std::exception& e) {  // implausible values (TilesetError), bad_alloc
    result.errors.addError(std::string("tileset: ") + e.what());
  }
  if (result.errors.hasErrors()) result.value.reset();
  return result;
}

Result<TileMesh> decodeTilesetTile(std::span<const std::uint8_t> bytes, const TilesetTile& entry,
                                   const std::string& tilesetBakeId) {
  using R = Result<TileMesh>;
  if (entry.bytes != 0 && bytes.size() != entry.bytes)
    return R::failure(std::to_string(bytes.size()) + " bytes, the tileset records " + std::to_string(entry.bytes) +
                      " (truncated, or from another bake)");
  if (!entry.sha256.empty() && sha256Hex(bytes) != entry.sha256)
    return R::failure("SHA-256 differs from the tileset's (tampered, or from another bake)");
  auto tile = decodeTile(bytes, entry.box);
  if (!tile.ok()) return tile;
  if (!(tile.value->address == entry.address)) return R::failure("holds tile " + tileName(tile.value->address));
  const std::string& expected = entry.bakeId.empty() ? tilesetBakeId : entry.bakeId;
  if (!expected.empty() && tile.value->bakeId != expected)
    return R::failure("bake_id " + tile.value->bakeId.substr(0, 12) + "... is not the tileset's " +
                      expected.substr(0, 12) + "... (a tile from another bake)");
  return tile;
}

std::size_t maxTileFileBytes(const TilesetInfo& tileset) {
  std::uint64_t largest = 0;
  for (const TilesetTile& t : tileset.tiles) largest = std::max(largest, t.bytes);
  return largest > 0 ? static_cast<std::size_t>(2 * largest) : kDefaultMaxTileBytes;
}

void indexTiles(TilesetInfo& tileset) {
  std::vector<TileAddress> addresses;
  std::vector<PlanRect> rects;
  addresses.reserve(tileset.tiles.size());
  rects.reserve(tileset.tiles.size());
  for (const TilesetTile& t : tileset.tiles) {
    addresses.push_back(t.address);
    rects.push_back(planRectOfBox(t.box));
  }
  tileset.index = buildTileIndex(addresses, rects, tileset.tileCount);
}

}  // namespace clearroute
