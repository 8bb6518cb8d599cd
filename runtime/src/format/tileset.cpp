// Reader of tileset.json (3D Tiles 1.1) with clearroute's extras
// (schemas/tileset-extras.schema.json). Never throws.
//
// The tile tree is walked iteratively with an explicit stack: a loop over nodes, each handled by
// readNode(). Anything implausible (tileset.h, TilesetLimits) is an error, not a crash or a cost.
// Format 4 tilesets are the level-of-detail pyramid: every tile has its own transform (relative
// to its parent's, as 3D Tiles nests them) and its level (schemas/tile-format.md, "The tileset").
#include "format/json_read.h"

#include <clearroute/sha256.h>
#include <clearroute/tileset.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <exception>
#include <stdexcept>
#include <unordered_set>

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

using Matrix = ColumnMajor4;

constexpr Matrix kIdentity = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};

// The axis-aligned box, in `frame`, of a 3D Tiles box given in a frame that `transform` maps to ECEF.
TileBox boxInFrame(const TileBox& b, const Matrix& transform, const LocalFrame& frame) {
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (int corner = 0; corner < 8; ++corner) {
    double p[3];
    for (std::size_t a = 0; a < 3; ++a)
      p[a] = b[a] + ((corner & 1) ? 1 : -1) * b[3 + a] + ((corner & 2) ? 1 : -1) * b[6 + a] +
             ((corner & 4) ? 1 : -1) * b[9 + a];
    const auto x = transformPoint(transform, {p[0], p[1], p[2]});
    const Enu e = frame.fromEcef({x[0], x[1], x[2]});
    const double v[3] = {e.e, e.n, e.u};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], v[a]);
      hi[a] = std::max(hi[a], v[a]);
    }
  }
  return {(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2, (hi[0] - lo[0]) / 2, 0, 0,
          0,                   (hi[1] - lo[1]) / 2, 0, 0, 0, (hi[2] - lo[2]) / 2};
}

// A tile's placement must be rigid (orthonormal axes, no projective row) and near the earth: what
// the bake writes, and what keeps boxInFrame's arithmetic finite.
void checkTransform(const Matrix& m, const std::string& tile) {
  bool rigid = m[3] == 0 && m[7] == 0 && m[11] == 0 && m[15] == 1;
  for (std::size_t a = 0; a < 3 && rigid; ++a)
    for (std::size_t b = 0; b < 3; ++b) {
      const double dot = m[4 * a] * m[4 * b] + m[4 * a + 1] * m[4 * b + 1] + m[4 * a + 2] * m[4 * b + 2];
      if (!(std::abs(dot - (a == b ? 1.0 : 0.0)) < 1e-6)) rigid = false;
    }
  if (!rigid) throw TilesetError(tile + ": transform is not a rotation and a translation");
  if (!(std::hypot(m[12], m[13], m[14]) < 1e7))
    throw TilesetError(tile + ": transform places the tile more than 10,000 km from the earth's centre");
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

// Inclusive address bounds of the tiles of `level`: the level-0 tiles of the grid, shifted.
std::array<int, 4> levelTileBounds(const TilesetInfo& info, int level) {
  const int x1 = info.firstTile[0] + info.tileCount[0] - 1, y1 = info.firstTile[1] + info.tileCount[1] - 1;
  return {info.firstTile[0] >> level, info.firstTile[1] >> level, x1 >> level, y1 >> level};
}

// One node of the tile tree, placed by `transform` (its frame to ECEF): its content tile, if any
// (the walk handles the children).
void readNode(const json& node, const Matrix& transform, TilesetInfo& info, const TilesetLimits& limits) {
  if (!node.is_object()) throw TilesetError("a tile of the tree is not a JSON object");
  if (!node.contains("content")) return;
  TilesetTile t;
  const json& content = node["content"];
  t.uri = content.at("uri").get<std::string>();
  const json& meta = node.at("extras").at("clearroute");
  const auto& at = meta.at("tile");
  if (!at.is_array() || at.size() != 2) throw TilesetError("tile " + t.uri + ": extras.clearroute.tile is not [x, y]");
  const bool pyramid = info.formatVersion >= 4;
  const int level = pyramid ? jr::small(meta.at("level"), 0, info.levels - 1, "tile " + t.uri + ": level") : 0;
  const auto bounds = levelTileBounds(info, level);
  t.address = {jr::small(at[0], bounds[0], bounds[2], "tile " + t.uri + ": x"),
               jr::small(at[1], bounds[1], bounds[3], "tile " + t.uri + ": y"), level};
  const std::string name = "tile " + tileName(t.address);
  t.localBox = readArray<12>(node.at("boundingVolume").at("box"), name + " bounding box");
  checkBox(t.localBox, {.maxHalfAxisM = limits.maxHalfAxisM, .maxCentreDistanceM = 1e7}, name);
  t.transform = transform;
  t.box = pyramid ? boxInFrame(t.localBox, transform, info.frame) : t.localBox;
  checkBox(t.box, limits, name);
  if (pyramid) {
    t.geometricError = jr::finite(node.at("geometricError"), name + " geometricError");
    if (!(t.geometricError >= 0 && t.geometricError < limits.maxHalfAxisM))
      throw TilesetError(name + ": geometricError is not plausible");
    t.partial = meta.value("partial", false);
    t.triangles = static_cast<std::int64_t>(jr::count(meta.at("triangles"), std::size_t{1} << 40, name + " triangles"));
  }
  readIntegrity(content, t, name);
  (level == 0 ? info.tiles : info.coarseTiles).push_back(std::move(t));
}

// The tile tree, depth first in document order, without recursion.
void readTree(const json& root, TilesetInfo& info, const TilesetLimits& limits) {
  struct Pending {
    const json* node;
    int depth;
    Matrix parent;  // the parent's frame to ECEF
  };
  const Matrix top = info.formatVersion >= 4 ? kIdentity : info.frame.enuToEcefColumnMajor();
  std::vector<Pending> stack = {{&root, 0, top}};
  std::size_t nodes = 0;
  while (!stack.empty()) {
    const Pending p = stack.back();
    stack.pop_back();
    if (++nodes > limits.maxTiles)
      throw TilesetError("the tile tree has more than " + std::to_string(limits.maxTiles) + " tiles");
    if (!p.node->is_object()) throw TilesetError("a tile of the tree is not a JSON object");
    Matrix transform = p.parent;
    if (info.formatVersion >= 4 && p.node->contains("transform")) {
      transform = multiply(p.parent, readArray<16>((*p.node)["transform"], "a tile transform"));
      checkTransform(transform, "a tile of depth " + std::to_string(p.depth));
    }
    readNode(*p.node, transform, info, limits);
    if (!p.node->contains("children")) continue;
    const json& children = (*p.node)["children"];
    if (!children.is_array()) throw TilesetError("children is not an array");
    if (children.empty()) continue;
    if (p.depth + 1 > limits.maxDepth)
      throw TilesetError("the tile tree is deeper than " + std::to_string(limits.maxDepth) + " levels");
    for (auto it = children.rbegin(); it != children.rend(); ++it) stack.push_back({&*it, p.depth + 1, transform});
  }
  std::unordered_set<std::uint64_t> seen;
  for (const auto* list : {&info.tiles, &info.coarseTiles})
    for (const TilesetTile& t : *list) {
      // Addresses are bounded by the grid (readNode, checkTileRange): tileKey tells them apart.
      if (!seen.insert(tileKey(t.address)).second) throw TilesetError("tile " + tileName(t.address) + " is listed twice");
    }
}

// floor(a / 2^level) and ceil(a / 2^level) for any sign.
int floorShift(int a, int level) { return a >> level; }
int ceilShift(int a, int level) { return -((-a) >> level); }

// The grid of a format 4 tileset: anchored to the CRS origin, the level-0 vertex range with
// terrain and the pyramid's levels; the level-0 tiles follow from them.
void readLevelGrid(const json& grid, TilesetInfo& info, const TilesetLimits& limits) {
  info.gridOriginM = {0, 0};
  const auto& r = grid.at("vertex_range");
  if (!r.is_array() || r.size() != 4) throw TilesetError("grid vertex_range is not [i0, j0, i1, j1]");
  constexpr int kRange = 1 << 29;
  for (std::size_t k = 0; k < 4; ++k) info.gridRange[k] = jr::small(r[k], -kRange, kRange, "grid vertex_range");
  info.levels = jr::small(grid.at("levels"), 1, kMaxTileLevel + 1, "grid levels");
  if (info.gridRange[2] <= info.gridRange[0] || info.gridRange[3] <= info.gridRange[1])
    throw TilesetError("grid vertex_range is empty");
  const int cells = info.tileCells;
  auto floorDiv = [](int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); };
  info.firstTile = {floorDiv(info.gridRange[0], cells), floorDiv(info.gridRange[1], cells)};
  const std::array<int, 2> last = {floorDiv(info.gridRange[2] - 1, cells), floorDiv(info.gridRange[3] - 1, cells)};
  for (std::size_t k = 0; k < 2; ++k) info.tileCount[k] = last[k] - info.firstTile[k] + 1;
  for (std::size_t k = 0; k < 2; ++k)
    if (info.firstTile[k] < -kMaxTileCoordinate || last[k] >= kMaxTileCoordinate)
      throw TilesetError("grid vertex_range reaches tiles beyond +-2^28 (tile_cells " + std::to_string(cells) + ")");
  if (static_cast<double>(info.tileCount[0]) * info.tileCount[1] > static_cast<double>(limits.maxTiles))
    throw TilesetError("the grid has more than " + std::to_string(limits.maxTiles) + " tiles");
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
  info.crsName = meta.at("crs").at("name").get<std::string>();
  info.crsWkt = meta.at("crs").at("wkt").get<std::string>();
  info.bakeId = meta.value("bake_id", std::string{});
  const auto& grid = meta.at("grid");
  info.gridSpacingM = jr::finite(grid.at("spacing_m"), "grid spacing");
  if (!(info.gridSpacingM > 0)) throw TilesetError("grid spacing must be positive");
  info.tileCells = jr::small(grid.at("tile_cells"), 1, 1 << 30, "grid tile_cells");
  if (info.formatVersion >= 4) {
    readLevelGrid(grid, info, limits);
  } else {
    info.gridOriginM = readArray<2>(grid.at("origin_m"), "grid origin");
    const int vx = jr::small(grid.at("vertices").at(0), 2, 1 << 30, "grid vertices x");
    const int vy = jr::small(grid.at("vertices").at(1), 2, 1 << 30, "grid vertices y");
    info.gridRange = {0, 0, vx - 1, vy - 1};
    const int maxCount = static_cast<int>(std::min<std::size_t>(limits.maxTiles, kMaxTileCoordinate));
    info.tileCount = {jr::small(grid.at("tiles").at(0), 1, maxCount, "grid tiles x"),
                      jr::small(grid.at("tiles").at(1), 1, maxCount, "grid tiles y")};
    if (static_cast<std::size_t>(info.tileCount[0]) * static_cast<std::size_t>(info.tileCount[1]) > limits.maxTiles)
      throw TilesetError("the grid has more than " + std::to_string(limits.maxTiles) + " tiles");
  }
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
                                   const std::string& tilesetBakeId, TileDecodeWorkspace* workspace) {
  using R = Result<TileMesh>;
  if (entry.bytes != 0 && bytes.size() != entry.bytes)
    return R::failure(std::to_string(bytes.size()) + " bytes, the tileset records " + std::to_string(entry.bytes) +
                      " (truncated, or from another bake)");
  if (!entry.sha256.empty() && sha256Hex(bytes) != entry.sha256)
    return R::failure("SHA-256 differs from the tileset's (tampered, or from another bake)");
  const TileBoxInFrame bounds{entry.localBox, entry.transform};
  auto tile = workspace ? decodeTile(bytes, *workspace, bounds) : decodeTile(bytes, bounds);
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
  tileset.index = buildTileIndex(addresses, rects, tileset.firstTile, tileset.tileCount);
}

TilesetInfo inFrame(const TilesetInfo& tileset, const LocalFrame& frame) {
  TilesetInfo out = tileset;
  out.frame = frame;
  for (auto* list : {&out.tiles, &out.coarseTiles})
    for (TilesetTile& t : *list) t.box = boxInFrame(t.localBox, t.transform, frame);
  indexTiles(out);
  return out;
}

std::array<int, 4> levelGridRange(const TilesetInfo& tileset, int level) {
  const auto& r = tileset.gridRange;
  return {ceilShift(r[0], level), ceilShift(r[1], level), floorShift(r[2], level), floorShift(r[3], level)};
}

std::array<int, 4> tileGridRange(const TilesetInfo& tileset, TileAddress a) {
  const auto r = levelGridRange(tileset, a.level);
  const int cells = tileset.tileCells;
  return {std::max(a.x * cells, r[0]), std::max(a.y * cells, r[1]), std::min((a.x + 1) * cells, r[2]),
          std::min((a.y + 1) * cells, r[3])};
}

}  // namespace clearroute
