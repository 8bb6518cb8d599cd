// Reader of tileset.json (3D Tiles 1.1) with clearroute's extras
// (schemas/tileset-extras.schema.json). Never throws.
#include <clearroute/tileset.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <exception>

namespace clearroute {
namespace {

using nlohmann::json;

template <std::size_t N>
std::array<double, N> readArray(const json& j) {
  std::array<double, N> out{};
  if (j.size() != N) throw std::runtime_error("expected " + std::to_string(N) + " numbers");
  for (std::size_t i = 0; i < N; ++i) out[i] = j.at(i).get<double>();
  return out;
}

using Matrix = ColumnMajor4;

constexpr Matrix kIdentity = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};

// The axis-aligned box, in `frame`, of a 3D Tiles box given in a frame that `transform` maps to ECEF.
std::array<double, 12> boxInFrame(const std::array<double, 12>& b, const Matrix& transform, const LocalFrame& frame) {
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (int corner = 0; corner < 8; ++corner) {
    double p[3];
    for (int a = 0; a < 3; ++a)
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

// Formats 1 and 2: one level, boxes in the tileset's ENU frame, no tile transforms.
void collectTiles(const json& node, TilesetInfo& info) {
  if (node.contains("content")) {
    TilesetTile t;
    t.uri = node.at("content").at("uri").get<std::string>();
    const auto& at = node.at("extras").at("clearroute").at("tile");
    t.address = {at.at(0).get<int>(), at.at(1).get<int>()};
    t.box = readArray<12>(node.at("boundingVolume").at("box"));
    t.localBox = t.box;
    t.transform = info.frame.enuToEcefColumnMajor();
    info.tiles.push_back(std::move(t));
  }
  if (node.contains("children"))
    for (const auto& child : node["children"]) collectTiles(child, info);
}

// Format 3: the pyramid, each tile with its own transform (relative to its parent's, as 3D
// Tiles nests them) and its level in extras.clearroute.
void collectLevelTiles(const json& node, const Matrix& parent, TilesetInfo& info) {
  const Matrix transform = node.contains("transform") ? multiply(parent, readArray<16>(node.at("transform"))) : parent;
  if (node.contains("content")) {
    TilesetTile t;
    t.uri = node.at("content").at("uri").get<std::string>();
    const auto& meta = node.at("extras").at("clearroute");
    t.address = {meta.at("tile").at(0).get<int>(), meta.at("tile").at(1).get<int>(), meta.at("level").get<int>()};
    if (t.address.level < 0 || t.address.level > kMaxTileLevel)
      throw std::runtime_error("tile " + t.uri + " has level " + std::to_string(t.address.level));
    t.partial = meta.value("partial", false);
    t.triangles = meta.value("triangles", std::int64_t{0});
    t.geometricError = node.at("geometricError").get<double>();
    t.localBox = readArray<12>(node.at("boundingVolume").at("box"));
    t.transform = transform;
    t.box = boxInFrame(t.localBox, transform, info.frame);
    (t.address.level == 0 ? info.tiles : info.coarseTiles).push_back(std::move(t));
  }
  if (node.contains("children"))
    for (const auto& child : node["children"]) collectLevelTiles(child, transform, info);
}

// Format 3 grid extras: spacing, tile size, the vertex range with terrain and the levels.
void readLevelGrid(const json& grid, TilesetInfo& info) {
  info.gridOriginM = {0, 0};
  const auto& r = grid.at("vertex_range");
  info.gridRange = {r.at(0).get<int>(), r.at(1).get<int>(), r.at(2).get<int>(), r.at(3).get<int>()};
  info.levels = grid.at("levels").get<int>();
  if (info.levels < 1 || info.levels > kMaxTileLevel + 1 || info.gridRange[2] < info.gridRange[0] ||
      info.gridRange[3] < info.gridRange[1])
    throw std::runtime_error("grid.vertex_range or grid.levels out of range");
}

// floor(a / 2^level) and ceil(a / 2^level) for any sign.
int floorShift(int a, int level) { return a >> level; }
int ceilShift(int a, int level) { return -((-a) >> level); }

}  // namespace

Result<TilesetInfo> parseTileset(std::string_view text) {
  Result<TilesetInfo> result;
  try {
    const json doc = json::parse(text);
    if (doc.at("asset").at("version").get<std::string>() != "1.1")
      result.errors.addWarning("tileset: asset.version is not 1.1");
    const auto& meta = doc.at("extras").at("clearroute");
    TilesetInfo info;
    info.formatVersion = meta.at("format_version").get<int>();
    if (info.formatVersion < 1 || info.formatVersion > kTileFormatVersion) {
      result.errors.addError("tileset: format version " + std::to_string(info.formatVersion) +
                             " is not readable by this build");
      return result;
    }
    const auto& origin = meta.at("frame").at("origin");
    info.frame = LocalFrame(Geodetic{origin.at("lat_deg").get<double>(), origin.at("lon_deg").get<double>(),
                                     origin.at("height_m").get<double>()});
    info.crsName = meta.at("crs").at("name").get<std::string>();
    info.crsWkt = meta.at("crs").at("wkt").get<std::string>();
    const auto& grid = meta.at("grid");
    info.gridSpacingM = grid.at("spacing_m").get<double>();
    info.tileCells = grid.at("tile_cells").get<int>();
    if (info.formatVersion >= 3) {
      readLevelGrid(grid, info);
    } else {
      info.gridOriginM = readArray<2>(grid.at("origin_m"));
      info.gridRange = {0, 0, grid.at("vertices").at(0).get<int>() - 1, grid.at("vertices").at(1).get<int>() - 1};
    }
    if (meta.contains("view_directions"))
      for (const auto& d : meta.at("view_directions")) info.viewDirections.push_back(readArray<3>(d));
    if (info.viewDirections.size() > static_cast<std::size_t>(kViewMaskWords) * 32) {
      result.errors.addError("tileset: more view directions than a landmark mask holds");
      return result;
    }
    if (info.formatVersion >= 3) collectLevelTiles(doc.at("root"), kIdentity, info);
    else collectTiles(doc.at("root"), info);
    if (info.gridSpacingM <= 0 || info.tileCells <= 0) {
      result.errors.addError("tileset: grid spacing and tile size must be positive");
      return result;
    }
    result.value = std::move(info);
  } catch (const std::exception& e) {
    result.errors.addError(std::string("tileset: malformed tileset.json: ") + e.what());
  }
  return result;
}

TilesetInfo inFrame(const TilesetInfo& tileset, const LocalFrame& frame) {
  TilesetInfo out = tileset;
  out.frame = frame;
  for (auto* list : {&out.tiles, &out.coarseTiles})
    for (TilesetTile& t : *list) t.box = boxInFrame(t.localBox, t.transform, frame);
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
