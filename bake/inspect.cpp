#include "inspect.h"

#include "bake_error.h"
#include "write_file.h"
#include "write_routing_graph.h"

#include <clearroute/fetch.h>
#include <clearroute/routing_graph.h>
#include <clearroute/tile.h>
#include <clearroute/tileset.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>

namespace clearroute::bake {
namespace {

void add(TileCounts& into, const TileCounts& t) {
  into.bytes += t.bytes;
  into.vertices += t.vertices;
  into.triangles += t.triangles;
  into.terrainLandmarks += t.terrainLandmarks;
  for (int k = 0; k < 5; ++k) into.roadLandmarks[k] += t.roadLandmarks[k];
  into.landmarkLinks += t.landmarkLinks;
  into.roadLengthM += t.roadLengthM;
}

}  // namespace

InspectReport inspectTileset(const std::filesystem::path& dir) {
  const std::filesystem::path tilesetPath = dir / "tileset.json";
  std::error_code ec;
  if (!std::filesystem::is_regular_file(tilesetPath, ec))
    throw BakeError(ExitCode::InputMissing, "inspect", tilesetPath.string(), "no such file (not a baked tileset)");
  // The runtime's own file reader and checks: paths confined to DIR, sizes bounded, every tile
  // verified against the tileset's record (size, SHA-256, bake_id) as a head unit would.
  FileFetcher files(dir);
  const auto text = files.fetch("tileset.json", TilesetLimits{}.maxBytes);
  if (!text.ok()) throw BakeError(ExitCode::BadData, "inspect", tilesetPath.string(), text.errors.joinedErrors());
  const auto tileset =
      parseTileset(std::string_view(reinterpret_cast<const char*>(text.value->data()), text.value->size()));
  if (!tileset.ok()) throw BakeError(ExitCode::BadData, "inspect", tilesetPath.string(), tileset.errors.joinedErrors());
  const std::size_t maxTileBytes = maxTileFileBytes(*tileset.value);

  InspectReport report;
  report.total.name = "total";
  for (const TilesetTile& entry : tileset.value->tiles) {
    TileCounts t;
    t.name = tileName(entry.address);
    const auto bytes = files.fetch(entry.uri, maxTileBytes);
    const auto tile = bytes.ok() ? decodeTilesetTile(*bytes.value, entry, tileset.value->bakeId) : Result<TileMesh>{};
    t.bytes = bytes.ok() ? bytes.value->size() : 0;
    if (!tile.ok()) {
      t.error = bytes.ok() ? tile.errors.joinedErrors() : bytes.errors.joinedErrors();
      ++report.unreadableTiles;
    } else {
      const TileMesh& m = *tile.value;
      t.vertices = m.vertexCount();
      t.triangles = m.triangleCount();
      t.terrainLandmarks = m.terrainLandmarks.size();
      for (const auto& l : m.roadLandmarks)
        if (l.owned) ++t.roadLandmarks[static_cast<int>(l.kind)];
      t.landmarkLinks = m.landmarkLinks.size();
      for (const auto& road : m.roads)
        for (std::size_t k = 1; k < road.points.size(); ++k) {
          const auto& a = road.points[k - 1];
          const auto& b = road.points[k];
          t.roadLengthM += std::sqrt(double(a[0] - b[0]) * (a[0] - b[0]) + double(a[1] - b[1]) * (a[1] - b[1]) +
                                     double(a[2] - b[2]) * (a[2] - b[2]));
        }
    }
    add(report.total, t);
    report.tiles.push_back(std::move(t));
  }
  const std::filesystem::path graphPath = dir / kRoutingGraphFileName;
  if (std::filesystem::is_regular_file(graphPath, ec)) {
    const auto bytes = readFileBytes(graphPath);
    report.routingGraphBytes = bytes.size();
    const auto graph = parseRoutingGraph(bytes);
    if (graph.ok()) {
      report.routingGraphNodes = static_cast<std::int64_t>(graph.value->nodes.size());
      report.routingGraphEdges = static_cast<std::int64_t>(graph.value->edges.size());
    } else {
      report.routingGraphNodes = report.routingGraphEdges = -1;
    }
  }
  return report;
}

std::string formatInspectText(const InspectReport& r) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "%-8s %10s %9s %10s %9s %8s %8s %8s %8s %7s %10s\n", "tile", "bytes", "vertices",
                "triangles", "terrainLM", "extrema", "inflect", "deadends", "junction", "links", "road_m");
  out += line;
  auto row = [&](const TileCounts& t) {
    if (!t.error.empty()) {
      std::snprintf(line, sizeof line, "%-8s %10llu  unreadable: %s\n", t.name.c_str(),
                    static_cast<unsigned long long>(t.bytes), t.error.c_str());
    } else {
      std::snprintf(line, sizeof line, "%-8s %10llu %9llu %10llu %9llu %8llu %8llu %8llu %8llu %7llu %10.0f\n",
                    t.name.c_str(), static_cast<unsigned long long>(t.bytes), static_cast<unsigned long long>(t.vertices),
                    static_cast<unsigned long long>(t.triangles), static_cast<unsigned long long>(t.terrainLandmarks),
                    static_cast<unsigned long long>(t.roadLandmarks[1]), static_cast<unsigned long long>(t.roadLandmarks[2]),
                    static_cast<unsigned long long>(t.roadLandmarks[3]), static_cast<unsigned long long>(t.roadLandmarks[4]),
                    static_cast<unsigned long long>(t.landmarkLinks), t.roadLengthM);
    }
    out += line;
  };
  for (const auto& t : r.tiles) row(t);
  row(r.total);
  if (r.routingGraphBytes > 0) {
    std::snprintf(line, sizeof line, "routing graph: %llu bytes, %lld nodes, %lld directed edges\n",
                  static_cast<unsigned long long>(r.routingGraphBytes), static_cast<long long>(r.routingGraphNodes),
                  static_cast<long long>(r.routingGraphEdges));
    out += line;
  }
  return out;
}

std::string formatInspectJson(const InspectReport& r) {
  using nlohmann::json;
  auto counts = [](const TileCounts& t) {
    json j = {{"tile", t.name},
              {"bytes", t.bytes},
              {"vertices", t.vertices},
              {"triangles", t.triangles},
              {"terrain_landmarks", t.terrainLandmarks},
              {"road_landmarks",
               {{"curvature_extremum", t.roadLandmarks[1]},
                {"inflection", t.roadLandmarks[2]},
                {"dead_end", t.roadLandmarks[3]},
                {"junction", t.roadLandmarks[4]}}},
              {"landmark_links", t.landmarkLinks},
              {"road_length_m", t.roadLengthM}};
    if (!t.error.empty()) j["error"] = t.error;
    return j;
  };
  json tiles = json::array();
  for (const auto& t : r.tiles) tiles.push_back(counts(t));
  json doc = {{"tiles", tiles}, {"total", counts(r.total)}, {"unreadable_tiles", r.unreadableTiles}};
  if (r.routingGraphBytes > 0)
    doc["routing_graph"] = {{"bytes", r.routingGraphBytes}, {"nodes", r.routingGraphNodes}, {"directed_edges", r.routingGraphEdges}};
  return doc.dump(1) + "\n";
}

}  // namespace clearroute::bake
