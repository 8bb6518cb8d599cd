// Benchmark: the cost of one frame's tile culling (tile_cache.h) against the size of the tileset.
// Prints numbers; not a test.
//
//   bench_cull [--frames K] [--tiles N ...]
//
// One region the size of the Andorra bake (9 x 7 tiles of 12.8 km), cut into 63, 3,519 (69 x 51:
// Andorra with --tile-cells 34) or 200,000 (500 x 400) tiles, as tileset.json text parsed by
// parseTileset (tests/support/tile_builder.h). A car drives a diagonal across it; each frame does what clearroute-drive
// does: tilesAround(car, 8 km) for the view, tilesAround(car, 5 km) for the deformation, and tilesAlong(the next 3 km
// of route, a point every 20 m, 2 km) for the prefetch. Prints, per tileset: the parse time, the first frame, the best
// and the median of K frames (wall clock, ms), and the tiles the three calls return per frame (which grows with the
// tile density whatever the method).
#include "tile_builder.h"

#include <clearroute/tile_cache.h>
#include <clearroute/tileset.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kRegionE = 9 * 12800.0, kRegionN = 7 * 12800.0;

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// tileset.json of tx x ty equal tiles over the region, centred on the frame origin.
std::string tilesetText(int tx, int ty) {
  return clearroute::test::minimalTilesetJson(tx, ty, kRegionE / tx, kRegionN / ty);
}

struct Frame {
  std::size_t view = 0, deform = 0, along = 0;
};

// One frame's culling at distance d along the diagonal.
Frame cullFrame(const clearroute::TilesetInfo& ts, double d) {
  const double length = std::hypot(kRegionE, kRegionN) * 0.8;
  const double ue = kRegionE / std::hypot(kRegionE, kRegionN), un = kRegionN / std::hypot(kRegionE, kRegionN);
  auto at = [&](double s) { return clearroute::Enu{-0.4 * kRegionE + s * ue, -0.4 * kRegionN + s * un, 0}; };
  const double s = std::fmod(d, length - 3000);
  std::vector<clearroute::Enu> ahead;
  for (double t = s; t <= s + 3000; t += 20) ahead.push_back(at(t));
  Frame f;
  f.view = clearroute::tilesAround(ts, at(s), 8000).size();
  f.deform = clearroute::tilesAround(ts, at(s), 5000).size();
  f.along = clearroute::tilesAlong(ts, ahead, 2000).size();
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 50;
  std::vector<int> counts;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--frames") == 0 && i + 1 < argc)
      frames = std::max(1, std::atoi(argv[++i]));
    else if (std::strcmp(argv[i], "--tiles") == 0 && i + 1 < argc)
      counts.push_back(std::atoi(argv[++i]));
    else {
      std::fprintf(stderr, "usage: bench_cull [--frames K] [--tiles 63|3519|200000 ...]\n");
      return 2;
    }
  }
  if (counts.empty()) counts = {63, 3519, 200000};
  std::printf("%8s %10s %10s %10s %10s %8s %8s %8s\n", "tiles", "parse_ms", "first_ms", "best_ms", "median_ms", "view",
              "deform", "along");
  for (const int n : counts) {
    const int tx = n == 63       ? 9
                   : n == 3519   ? 69
                   : n == 200000 ? 500
                                 : static_cast<int>(std::ceil(std::sqrt(n * 9.0 / 7)));
    const int ty = n == 63 ? 7 : n == 3519 ? 51 : n == 200000 ? 400 : (n + tx - 1) / tx;
    const std::string text = tilesetText(tx, ty);
    auto t0 = Clock::now();
    const auto ts = clearroute::parseTileset(text);
    const double parseMs = msSince(t0);
    if (!ts.ok()) {
      std::fprintf(stderr, "bench_cull: %s\n", ts.errors.joinedErrors().c_str());
      return 1;
    }
    std::vector<double> times;
    Frame f;
    for (int k = 0; k < frames; ++k) {
      t0 = Clock::now();
      f = cullFrame(*ts.value, 1000.0 * k);
      times.push_back(msSince(t0));
    }
    const double first = times.front();
    std::sort(times.begin(), times.end());
    std::printf("%8zu %10.1f %10.3f %10.3f %10.3f %8zu %8zu %8zu\n", ts.value->tiles.size(), parseMs, first,
                times.front(), times[times.size() / 2], f.view, f.deform, f.along);
  }
  return 0;
}
