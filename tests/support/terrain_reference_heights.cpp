// terrain_reference_heights: the bake's own heights at seeded random points, the oracle of the
// CesiumJS terrain test (tests/js/cesium_terrain.mjs).
//
//   terrain_reference_heights LEVEL0_TILES_DIR --box W,S,E,N [--count N] [--seed S]
//
// Reads every level-0 tile of an ordinary bake (tiles/0/*.glb) through the runtime's reader,
// takes N points uniformly in the WGS84 box (a 64-bit Mersenne twister with seed S, its bits
// mapped to [0, 1) by hand so that every platform draws the same points) and, for each, finds the
// decoded triangle holding it in longitude/latitude and interpolates its vertices' ellipsoidal
// heights linearly. This is written apart from the bake's cut_terrain on purpose (brute force
// over the triangles, no welding, no clipping), so the two do not share a mistake. Prints a
// JSON array of [lonDeg, latDeg, heightM]; exits 1 if a point lies on no tile.
#include <clearroute/geodesy.h>
#include <clearroute/tile.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <random>
#include <string>
#include <vector>

namespace {

struct Mesh {
  std::vector<std::array<double, 3>> lonLatH;
  std::vector<std::uint32_t> indices;
  double west = 1e9, south = 1e9, east = -1e9, north = -1e9;
};

std::optional<double> heightIn(const Mesh& m, double lon, double lat) {
  if (lon < m.west || lon > m.east || lat < m.south || lat > m.north) return std::nullopt;
  for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    const auto& a = m.lonLatH[m.indices[t]];
    const auto& b = m.lonLatH[m.indices[t + 1]];
    const auto& c = m.lonLatH[m.indices[t + 2]];
    const double d = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1]);
    if (d == 0) continue;
    const double wa = ((b[1] - c[1]) * (lon - c[0]) + (c[0] - b[0]) * (lat - c[1])) / d;
    const double wb = ((c[1] - a[1]) * (lon - c[0]) + (a[0] - c[0]) * (lat - c[1])) / d;
    const double wc = 1 - wa - wb;
    if (wa >= 0 && wb >= 0 && wc >= 0) return wa * a[2] + wb * b[2] + wc * c[2];
  }
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  std::array<double, 4> box{};
  int count = 200;
  unsigned long long seed = 1;
  std::string dir;
  bool haveBox = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--box" && i + 1 < args.size()) {
      haveBox = std::sscanf(args[++i].c_str(), "%lf,%lf,%lf,%lf", &box[0], &box[1], &box[2], &box[3]) == 4;
    } else if (args[i] == "--count" && i + 1 < args.size()) {
      count = std::stoi(args[++i]);
    } else if (args[i] == "--seed" && i + 1 < args.size()) {
      seed = std::stoull(args[++i]);
    } else {
      dir = args[i];
    }
  }
  if (dir.empty() || !haveBox || count <= 0) {
    std::fprintf(stderr, "usage: terrain_reference_heights LEVEL0_TILES_DIR --box W,S,E,N [--count N] [--seed S]\n");
    return 2;
  }
  std::vector<Mesh> meshes;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".glb") continue;
    std::ifstream in(entry.path(), std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto tile = clearroute::decodeTile(bytes);
    if (!tile.ok()) {
      std::fprintf(stderr, "%s: %s\n", entry.path().c_str(), tile.errors.joinedErrors().c_str());
      return 1;
    }
    Mesh m;
    const clearroute::Ecef o = tile.value->frame.ecefOrigin;
    const auto& p = tile.value->positions;
    for (std::size_t v = 0; v + 2 < p.size(); v += 3) {
      const clearroute::Geodetic g = clearroute::ecefToGeodetic({o.x + p[v], o.y + p[v + 1], o.z + p[v + 2]});
      m.lonLatH.push_back({g.lonDeg, g.latDeg, g.heightM});
      m.west = std::min(m.west, g.lonDeg), m.east = std::max(m.east, g.lonDeg);
      m.south = std::min(m.south, g.latDeg), m.north = std::max(m.north, g.latDeg);
    }
    m.indices = tile.value->indices;
    meshes.push_back(std::move(m));
  }
  std::mt19937_64 rng(seed);
  auto unit = [&] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  std::string out = "[";
  for (int k = 0; k < count; ++k) {
    const double lon = box[0] + unit() * (box[2] - box[0]);
    const double lat = box[1] + unit() * (box[3] - box[1]);
    std::optional<double> h;
    for (const Mesh& m : meshes)
      if ((h = heightIn(m, lon, lat))) break;
    if (!h) {
      std::fprintf(stderr, "point %.9f, %.9f lies on no level-0 tile\n", lon, lat);
      return 1;
    }
    char line[128];
    std::snprintf(line, sizeof line, "%s[%.12f, %.12f, %.4f]", k ? ",\n " : "", lon, lat, *h);
    out += line;
  }
  std::printf("%s]\n", out.c_str());
  return 0;
}
