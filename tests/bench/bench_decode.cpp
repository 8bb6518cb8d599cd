// Benchmark: tile decode time per vertex (target <= 150 ns). Prints numbers; not a test.
//   bench_decode [TILE.glb]   (default: the Andorra fixture bake's tile 3_4)
#include <clearroute/tile.h>

#include <benchmark/benchmark.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace {

std::string g_path = CLEARROUTE_TEST_SCRATCH "/andorra/tiles/3_4.glb";

void DecodeTile(benchmark::State& state) {
  std::ifstream in(g_path, std::ios::binary);
  const std::vector<std::uint8_t> bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  std::size_t vertices = 0;
  for (auto _ : state) {
    auto tile = clearroute::decodeTile(bytes);
    if (!tile.ok()) {
      state.SkipWithError(("cannot decode " + g_path).c_str());
      return;
    }
    vertices = tile.value->vertexCount();
    benchmark::DoNotOptimize(tile);
  }
  state.counters["vertices"] = static_cast<double>(vertices);
  state.counters["bytes"] = static_cast<double>(bytes.size());
  // Seconds per vertex, shown in nanoseconds: iterations x vertices per second, inverted.
  state.counters["s_per_vertex"] = benchmark::Counter(static_cast<double>(vertices),
                                                      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(DecodeTile)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (argc > 1) g_path = argv[1];
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
