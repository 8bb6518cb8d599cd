// Terrain landmark extraction (Takahashi et al. 2006, Sec. 4.2) on one 256 x 256-cell tile of
// rough synthetic terrain at the default 50 m grid, 128 view directions, single thread.
//   SilhouetteEdgeMasks: the edges x directions facing tests alone, on the tile's 257 x 257
//     vertices; counter edge_dir_tests = interior edges x directions per second.
//   ExtractTerrainLandmarks: the whole extraction of the tile from its window (tile + margin):
//     smoothing, masks, candidates, thinning.
// Run: build/tests/bench_terrain_landmarks [--benchmark_min_time=2]
#include "extract_terrain_landmarks.h"

#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

using namespace clearroute::bake;

namespace {

constexpr int kTileCells = 256;
constexpr double kSpacing = 50;

// Ridges and valleys of several scales, slopes up to ~1.5 (steep Pyrenees-like terrain).
struct Terrain {
  int width, height;
  std::vector<double> heightM, enu;
};

Terrain roughTerrain(int width, int height) {
  Terrain t{width, height, {}, {}};
  for (int j = 0; j < height; ++j)
    for (int i = 0; i < width; ++i) {
      const double x = i * kSpacing, y = j * kSpacing;
      const double h = 600 * std::sin(x / 1900) * std::cos(y / 1300) + 250 * std::sin((x + 2 * y) / 520) +
                       90 * std::cos((3 * x - y) / 260) + 35 * std::sin((x - 4 * y) / 110) +
                       12 * std::sin(x / 37) * std::cos(y / 41);
      t.heightM.push_back(h);
      t.enu.insert(t.enu.end(), {x, y, h});
    }
  return t;
}

void SilhouetteEdgeMasks(benchmark::State& state) {
  const Terrain t = roughTerrain(kTileCells + 1, kTileCells + 1);
  const SilhouetteOptions o;
  const auto smoothed = smoothHeights(t.heightM, t.width, t.height, o.smoothingSigmaM, kSpacing);
  std::vector<double> pos = t.enu;
  for (std::size_t v = 0; v < smoothed.size(); ++v) pos[3 * v + 2] += smoothed[v] - t.heightM[v];
  const auto dirs = sampleViewDirections(o);
  std::int64_t edges = 0, silhouette = 0;
  for (auto _ : state) {
    const EdgeSilhouetteMasks m = silhouetteEdgeMasks(pos, t.width, t.height, dirs);
    benchmark::DoNotOptimize(m.lo.data());
    edges = m.interiorEdges;
    silhouette = 0;
    for (std::size_t k = 0; k < m.lo.size(); ++k) silhouette += (m.lo[k] | m.hi[k]) != 0;
  }
  const double tests = static_cast<double>(edges) * static_cast<double>(dirs.size());
  state.counters["edges"] = static_cast<double>(edges);
  state.counters["directions"] = static_cast<double>(dirs.size());
  state.counters["silhouette_edges"] = static_cast<double>(silhouette);
  state.counters["edge_dir_tests"] = benchmark::Counter(tests, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(SilhouetteEdgeMasks)->Unit(benchmark::kMillisecond);

void ExtractTerrainLandmarks(benchmark::State& state) {
  const SilhouetteOptions o;
  const int m = terrainLandmarkMarginCells(o, kSpacing);
  const Terrain t = roughTerrain(kTileCells + 1 + 2 * m, kTileCells + 1 + 2 * m);
  const TerrainWindow w{t.width, t.height, 0, 0, kSpacing, t.heightM, t.enu};
  std::size_t landmarks = 0;
  for (auto _ : state) {
    const auto l = extractTerrainLandmarks(w, m, m, m + kTileCells, m + kTileCells, o);
    benchmark::DoNotOptimize(l.data());
    landmarks = l.size();
  }
  state.counters["window_vertices"] = static_cast<double>(t.width) * t.height;
  state.counters["landmarks"] = static_cast<double>(landmarks);
  state.counters["tiles"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(ExtractTerrainLandmarks)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
