// Reader of tileset.json (3D Tiles 1.1) with clearroute's extras
// (schemas/tileset-extras.schema.json). Never throws.
#include <clearroute/tileset.h>

#include <nlohmann/json.hpp>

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

void collectTiles(const json& node, TilesetInfo& info) {
  if (node.contains("content")) {
    TilesetTile t;
    t.uri = node.at("content").at("uri").get<std::string>();
    const auto& at = node.at("extras").at("clearroute").at("tile");
    t.address = {at.at(0).get<int>(), at.at(1).get<int>()};
    t.box = readArray<12>(node.at("boundingVolume").at("box"));
    info.tiles.push_back(std::move(t));
  }
  if (node.contains("children"))
    for (const auto& child : node["children"]) collectTiles(child, info);
}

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
    info.rootTransform = readArray<16>(doc.at("root").at("transform"));
    info.crsName = meta.at("crs").at("name").get<std::string>();
    info.crsWkt = meta.at("crs").at("wkt").get<std::string>();
    const auto& grid = meta.at("grid");
    info.gridSpacingM = grid.at("spacing_m").get<double>();
    info.tileCells = grid.at("tile_cells").get<int>();
    info.gridOriginM = readArray<2>(grid.at("origin_m"));
    info.gridVertices = {grid.at("vertices").at(0).get<int>(), grid.at("vertices").at(1).get<int>()};
    info.tileCount = {grid.at("tiles").at(0).get<int>(), grid.at("tiles").at(1).get<int>()};
    if (meta.contains("view_directions"))
      for (const auto& d : meta.at("view_directions")) info.viewDirections.push_back(readArray<3>(d));
    if (info.viewDirections.size() > static_cast<std::size_t>(kViewMaskWords) * 32) {
      result.errors.addError("tileset: more view directions than a landmark mask holds");
      return result;
    }
    collectTiles(doc.at("root"), info);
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

}  // namespace clearroute
