// Test support: route N of routes.json (its start and end nodes), routed on the baked graph and
// written as a head unit's GeoJSON LineString, WGS84 [lon, lat, height] through the tileset's
// frame, for the example and C API tests.
//   write_route_geojson TILESET ROUTES.json N OUT.geojson      (N from 1)
#include <clearroute/fetch.h>
#include <clearroute/route.h>
#include <clearroute/routing_graph.h>
#include <clearroute/tileset.h>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

using namespace clearroute;

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: write_route_geojson TILESET ROUTES.json N OUT.geojson\n");
    return 2;
  }
  std::int64_t from = 0, to = 0;
  try {
    const nlohmann::json routes = nlohmann::json::parse(std::ifstream(argv[2]));
    const nlohmann::json& r = routes.at("routes").at(static_cast<std::size_t>(std::atoi(argv[3]) - 1));
    from = r.at("start").at("node").get<std::int64_t>();
    to = r.at("end").at("node").get<std::int64_t>();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "write_route_geojson: %s: no route %s: %s\n", argv[2], argv[3], e.what());
    return 1;
  }
  auto fetcher = makeFetcher(argv[1]);
  const auto json = fetcher->fetch("tileset.json");
  const auto bytes = fetcher->fetch("routing_graph.bin");
  if (!json.ok() || !bytes.ok()) {
    std::fprintf(stderr, "write_route_geojson: %s: no tileset or routing graph\n", argv[1]);
    return 1;
  }
  const auto tileset = parseTileset(std::string(json.value->begin(), json.value->end()));
  const auto graph = parseRoutingGraph(*bytes.value);
  if (!tileset.ok() || !graph.ok()) {
    std::fprintf(stderr, "write_route_geojson: %s: %s%s\n", argv[1], tileset.errors.joinedErrors().c_str(),
                 graph.errors.joinedErrors().c_str());
    return 1;
  }
  const auto route = findRoute(*graph.value, from, to);
  if (!route.ok()) {
    std::fprintf(stderr, "write_route_geojson: %s\n", route.errors.joinedErrors().c_str());
    return 1;
  }
  std::FILE* out = std::fopen(argv[4], "w");
  if (out == nullptr) {
    std::fprintf(stderr, "write_route_geojson: %s: cannot write\n", argv[4]);
    return 1;
  }
  std::fprintf(out, "{\"type\": \"LineString\", \"coordinates\": [");
  for (std::size_t k = 0; k < route.value->points.size(); ++k) {
    const Geodetic g = tileset.value->frame.toGeodetic(route.value->points[k]);
    std::fprintf(out, "%s\n  [%.10f, %.10f, %.3f]", k > 0 ? "," : "", g.lonDeg, g.latDeg, g.heightM);
  }
  std::fprintf(out, "\n]}\n");
  return std::fclose(out) == 0 ? 0 : 1;
}
