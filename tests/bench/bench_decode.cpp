// Benchmark: tile decode time per vertex (target <= 150 ns), one core. Prints numbers; not a test.
//   bench_decode [DIR | TILE.glb] [benchmark flags]
//   DIR: a bake (its tiles/ folder is read) or a folder of .glb files; default: the Andorra
//   fixture bake, $CLEARROUTE_TEST_SCRATCH/andorra. Skipped with a message when nothing is found.
//   DecodeAllTiles: decodeTile over every tile (files read into memory first); s_per_vertex is
//     CPU time per decoded vertex over all of them (CPU time, so other jobs on the machine do not
//     inflate it), bytes the total tile size.
#include <clearroute/tile.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace {

std::string g_path = CLEARROUTE_TEST_SCRATCH "/andorra";
std::vector<std::vector<std::uint8_t>> g_tiles;

void loadTiles() {
  namespace fs = std::filesystem;
  std::vector<fs::path> files;
  fs::path dir = g_path;
  if (fs::is_directory(dir / "tiles" / "0")) dir /= "tiles/0";  // format 3: level 0, full detail
  else if (fs::is_directory(dir / "tiles")) dir /= "tiles";
  if (fs::is_regular_file(dir)) {
    files.push_back(dir);
  } else if (fs::is_directory(dir)) {
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().extension() == ".glb") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    g_tiles.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
}

void DecodeAllTiles(benchmark::State& state) {
  std::size_t vertices = 0, bytes = 0;
  for (const auto& t : g_tiles) bytes += t.size();
  for (auto _ : state) {
    vertices = 0;
    for (const auto& t : g_tiles) {
      auto tile = clearroute::decodeTile(t);
      if (!tile.ok()) {
        state.SkipWithError(("cannot decode a tile of " + g_path + ": " + tile.errors.joinedErrors()).c_str());
        return;
      }
      vertices += tile.value->vertexCount();
      benchmark::DoNotOptimize(tile);
    }
  }
  state.counters["tiles"] = static_cast<double>(g_tiles.size());
  state.counters["vertices"] = static_cast<double>(vertices);
  state.counters["bytes"] = static_cast<double>(bytes);
  // Seconds per vertex, shown in nanoseconds: iterations x vertices per CPU second, inverted.
  state.counters["s_per_vertex"] = benchmark::Counter(static_cast<double>(vertices),
                                                      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(DecodeAllTiles)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (argc > 1) g_path = argv[1];
  loadTiles();
  if (g_tiles.empty()) {
    std::printf("bench_decode: skipped: no tiles at %s (bake Andorra there, or pass a bake directory)\n", g_path.c_str());
    return 0;
  }
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
