// Writes the crafted seeds committed under tests/fuzz/seeds/ (run it again after a format
// change): `fuzz_write_seeds DIR` writes DIR/{tile_reader,tileset_reader,routing_graph_reader}/.
// `fuzz_write_seeds --large DIR` writes the large crafted seeds scripts/fuzz generates at run time
// instead of committing them (a tileset nested 20,000 deep, 313 KB). Real-data seeds
// (Andorra tiles, tileset and graph) are made by scripts/fuzz too.
#include "build_road_network.h"
#include "c_api_input.h"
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

// Calls for the C API harness, in its input's encoding (fuzz_c_api.cpp): op bytes and their
// arguments, little-endian.
struct CallStream {
  std::vector<std::uint8_t> bytes = {1};  // first byte: the view's options unspoilt
  CallStream& u8(int v) {
    bytes.push_back(static_cast<std::uint8_t>(v));
    return *this;
  }
  CallStream& u16(int v) { return u8(v & 0xff).u8((v >> 8) & 0xff); }
  CallStream& number(int scaled) { return u8(9).u16(scaled); }  // a plain number: scaled / 32768 * scale
  CallStream& nan() { return u8(0); }
  // A route of `count` ENU points on a line across the scene, 1,500 m up, in metres from the
  // scene's centre (the harness's scene, make_c_api_tileset.py, spans about +-800 m east and
  // +-400 m north of it).
  CallStream& routeEnu(int count, int x0, int y0, int dx, int dy) {
    u8(0).u8(count);
    for (int k = 0; k < count; ++k) u8(1).u16((x0 + k * dx) * 2).u16((y0 + k * dy) * 2).u8(0).number(16384);
    return *this;
  }
  CallStream& update(int fraction, int spoiled = 0) {
    u8(3).u8(fraction).u8(0).u8(100).u8(spoiled);
    for (int k = 0; k < spoiled; ++k) u8(k * 7).nan();  // view[0], view[7], view[14] ... NaN
    return u8(1).u8(1);
  }
  CallStream& deform(int count, int flags) { return u8(4).u16(count).u8(flags).number(1000).number(3000); }
  CallStream& tiles(int index) { return u8(5).u16(index); }
  // Null-argument sweeps (op 9, cheap) until the input is one of those that run frames.
  std::vector<std::uint8_t> withFrames() {
    while (!fuzz::mayUpdate(bytes)) bytes.push_back(9);
    return bytes;
  }
};

void writeCApiSeeds(const fs::path& dir) {
  // A drive: a route across the tileset, updates along it, the field, deformations, tiles.
  CallStream drive;
  drive.routeEnu(5, -700, -300, 350, 150);
  for (int f = 0; f < 6; ++f) drive.update(40 + f * 3);
  drive.deform(2000, 1).deform(500, 0).deform(300, 1 | 4).tiles(3).u8(2).number(2000).number(5000).u8(1).u8(1);
  write(dir / "drive.bin", drive.withFrames());
  // Non-finite and spoilt frames, null and aliased deformation arrays, nonsense indices.
  CallStream spoilt;
  spoilt.routeEnu(3, -600, 0, 600, 50).update(10, 3).update(20, 1).deform(10, 1 | 2).deform(10, 8).tiles(65535);
  spoilt.u8(9).u8(1).u8(3).u8(3).u8(0).u8(1);  // the null sweep, then a WGS84 route of NaN and inf
  write(dir / "spoilt.bin", spoilt.withFrames());
  // Views with spoilt options, and a tileset.json made of the input.
  CallStream options;
  options.u8(7).u8(1).u8(1).nan().u8(13).u16(0);             // refused: NaN tilt, zero height
  options.u8(7).u8(1).u8(3).number(32767).u8(12).u16(8192);  // accepted: a 180-degree fovy?
  options.routeEnu(2, -300, 0, 600, 0).update(128);
  const std::string tileset = test::minimalTilesetJson(3, 2);
  options.u8(8).u16(static_cast<int>(tileset.size()));
  options.bytes.insert(options.bytes.end(), tileset.begin(), tileset.end());
  options.number(100).number(100).number(0).u8(6).number(100).number(200).number(0);
  write(dir / "options_and_tileset.bin", options.withFrames());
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
  writeCApiSeeds(dir / "c_api");
  return 0;
}
