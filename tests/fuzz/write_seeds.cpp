// Writes the crafted seeds committed under tests/fuzz/seeds/ (run it again after a format
// change): `fuzz_write_seeds DIR` writes DIR/{tile_reader,tileset_reader,routing_graph_reader}/.
// `fuzz_write_seeds --large DIR` writes the large crafted seeds scripts/fuzz generates at run time
// instead of committing them (a tileset nested 20,000 deep, 313 KB). Real-data seeds
// (Andorra tiles, tileset and graph) are made by scripts/fuzz too.
#include "build_road_network.h"
#include "road_fixtures.h"
#include "tile_builder.h"
#include "write_routing_graph.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

using namespace clearroute;
namespace fs = std::filesystem;

namespace {

void write(const fs::path& path, const void* data, std::size_t size) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary).write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  std::printf("%s: %zu bytes\n", path.c_str(), size);
}
void write(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  write(path, bytes.data(), bytes.size());
}
void write(const fs::path& path, const std::string& text) {
  write(path, text.data(), text.size());
}

// A little road graph: a square with a diagonal, a oneway and a tunnel, and a separate road.
std::vector<std::uint8_t> squareGraph() {
  test::RoadSetBuilder b;
  for (const auto& [id, e, n] : std::vector<std::tuple<std::int64_t, double, double>>{
           {1, 0, 0}, {2, 1000, 0}, {3, 1000, 1000}, {4, 0, 1200}, {5, 5000, 0}, {6, 6000, 0}})
    b.node(id, e, n);
  b.way(100, {1, 2});
  b.way(101, {2, 3}, true);
  b.way(102, {4, 3});
  b.way(103, {4, 1}, false, true);
  b.way(104, {3, 1});
  b.way(105, {5, 6});
  bake::RoadNetwork net = bake::buildRoadNetwork(b.set, test::identityProjection, bake::ClipRect{-1e5, -1e5, 1e5, 1e5});
  return bake::encodeRoutingGraph(
      net,
      [](double e, double n, double h) {
        return Enu{e, n, h};
      },
      Geodetic{42.5, 1.5, 0});
}

}  // namespace

int main(int argc, char** argv) {
  const bool large = argc == 3 && std::string(argv[1]) == "--large";
  if (argc != 2 && !large) {
    std::fprintf(stderr, "usage: fuzz_write_seeds [--large] DIR\n");
    return 2;
  }
  const fs::path dir = argv[argc - 1];
  if (large) {
    write(dir / "tileset_reader" / "nested_20000.json", test::nestedTilesetJson(20000));
    return 0;
  }
  const fs::path tiles = dir / "tile_reader", tilesets = dir / "tileset_reader", graphs = dir / "routing_graph_reader";

  const auto grid = test::flatGridTile(5, 10.0, 100.0, -50.0, 1000.0);
  write(tiles / "crafted_grid.glb", test::craftTileGlb(grid));
  auto t = grid;
  t.positions[7 * 3 + 2] = INFINITY;  // the +inf vertex that once aborted --mode both
  write(tiles / "crafted_inf_vertex.glb", test::craftTileGlb(t));
  t = grid;
  t.positions[3 * 3] = 1e30f;
  write(tiles / "crafted_1e30_vertex.glb", test::craftTileGlb(t));
  t = grid;
  t.terrainLandmarks = {{100.0f, -50.0f, std::nanf("")}};
  write(tiles / "crafted_nan_landmark.glb", test::craftTileGlb(t));
  t = grid;
  t.formatVersion = 1;
  write(tiles / "crafted_format1.glb", test::craftTileGlb(t));

  write(tilesets / "minimal.json", test::minimalTilesetJson(3, 2));
  write(tilesets / "nested_65.json", test::nestedTilesetJson(65));  // one past the depth cap
  auto implausible = nlohmann::json::parse(test::minimalTilesetJson(2, 1));
  implausible["root"]["children"][1]["boundingVolume"]["box"][3] = 1e308;
  write(tilesets / "box_1e308.json", implausible.dump());

  const auto graph = squareGraph();
  for (const std::uint8_t mode :
       {std::uint8_t{0}, std::uint8_t{1}}) {  // the harness's first byte: 1 fixes the checksum
    std::vector<std::uint8_t> seed = {mode};
    seed.insert(seed.end(), graph.begin(), graph.end());
    write(graphs / ("square_mode" + std::to_string(mode) + ".bin"), seed);
  }
  return 0;
}
