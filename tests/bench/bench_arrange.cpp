// The 2D landmark arrangement (arrange.h, Takahashi et al. 2006, Sec. 5), one core.
//   Frame: 640 x 480 pixels. A main road winds up the screen from the car (bottom centre) to the
//     horizon band, a side road branches off it;
//     1/5 of the landmarks are road landmarks spaced along them, the rest terrain landmarks
//     scattered over the lower 3/4 of the screen (fixed seed). p is q raised by a smooth synthetic
//     relief (up to about 90 px, more with distance), plus a little sideways parallax.
//   Arrange/N: arrangeLandmarks with default options for N = 500 and 2,000 landmarks. Counters:
//     median_ms (whole call), cdt_ms and springs_ms (the result's own timings, last iteration),
//     road_it / terrain_it / approach_it / polish_it (sweeps), restored (terrain re-sampled in step two),
//     held_back (kept short of the relaxed position), fallbacks (left at q), violations (0 by
//     construction).
//   ArrangeWarm/N: the same frame started from its own previous t (initialT), a still camera.
// Run: build/tests/bench_arrange [--benchmark_min_time=2]
#include <clearroute/arrange.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

using namespace clearroute;

namespace {

constexpr double kWidth = 640, kHeight = 480;

// Screen-space lift of the terrain above the car's plane at q, pixels (y down, so p.y = q.y - lift).
double liftAt(ScreenXY q) {
  const double far = (kHeight - q.y) / kHeight;  // 0 at the bottom edge, 1 at the top
  return (20 + 45 * far) * (1.2 + std::sin(q.x / 70) * std::cos(q.y / 45) + 0.3 * std::sin((q.x + q.y) / 40));
}

ArrangeLandmark make(ScreenXY q, LandmarkKind kind) {
  const double lift = liftAt(q);
  return {{q.x + 0.08 * (q.x - kWidth / 2) * lift / kHeight, q.y - lift}, q, kind};
}

struct Frame {
  std::vector<ArrangeLandmark> landmarks;
  std::vector<RoadEdge> edges;
};

Frame makeFrame(int count) {
  Frame f;
  const int roads = count / 5;
  const int mainRoad = roads * 3 / 4;
  // Main road: from the car at (320, 460) up to y = 130, winding.
  for (int k = 0; k < mainRoad; ++k) {
    const double s = static_cast<double>(k) / (mainRoad - 1);
    const ScreenXY q{kWidth / 2 + 150 * std::sin(7 * s) * (1 - 0.4 * s), 460 - 330 * s};
    f.landmarks.push_back(make(q, LandmarkKind::Road));
    if (k > 0) f.edges.push_back({static_cast<std::uint32_t>(k - 1), static_cast<std::uint32_t>(k)});
  }
  // Side road: starts on a main-road landmark, sweeps right and back across the main road.
  const auto start = static_cast<std::uint32_t>(mainRoad / 5);
  std::uint32_t previous = start;
  const int side = roads - mainRoad;
  const ScreenXY s0 = f.landmarks[start].q;
  for (int k = 1; k <= side; ++k) {
    const double s = static_cast<double>(k) / side;
    const ScreenXY q{s0.x + 260 * std::sin(3.2 * s), s0.y - 220 * s};
    f.landmarks.push_back(make(q, LandmarkKind::Road));
    const auto index = static_cast<std::uint32_t>(f.landmarks.size() - 1);
    f.edges.push_back({previous, index});
    previous = index;
  }
  std::mt19937 rng(2006);
  std::uniform_real_distribution<double> ux(0, kWidth), uy(kHeight / 4, kHeight);
  while (static_cast<int>(f.landmarks.size()) < count) f.landmarks.push_back(make({ux(rng), uy(rng)}, LandmarkKind::Terrain));
  return f;
}

double medianMs(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void Arrange(benchmark::State& state) {
  const Frame frame = makeFrame(static_cast<int>(state.range(0)));
  std::vector<double> ms;
  Result<ArrangeResult> last;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    last = arrangeLandmarks(frame.landmarks, frame.edges);
    benchmark::DoNotOptimize(last);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  state.counters["median_ms"] = medianMs(ms);
  if (!last.ok()) {
    state.SkipWithError(last.errors.joinedErrors().c_str());
    return;
  }
  const ArrangeResult& a = *last.value;
  state.counters["cdt_ms"] = a.cdtMs;
  state.counters["springs_ms"] = a.springsMs;
  state.counters["road_it"] = a.roadIterations;
  state.counters["terrain_it"] = a.terrainIterations;
  state.counters["polish_it"] = a.polishIterations;
  state.counters["held_back"] = static_cast<double>(a.heldBack);
  state.counters["approach_it"] = a.approachSweeps;
  state.counters["fallbacks"] = static_cast<double>(a.fallbacks);
  state.counters["restored"] = static_cast<double>(a.restoredBySampling);
  state.counters["steiner"] = static_cast<double>(a.steinerVertices);
  state.counters["violations"] = static_cast<double>(a.foldOvers + a.sideViolations);
}
BENCHMARK(Arrange)->Arg(500)->Arg(2000)->Unit(benchmark::kMillisecond);

// The same frame warm-started from its own previous result (a still camera): the steady-state
// cost when the caller passes the last frame's t.
void ArrangeWarm(benchmark::State& state) {
  const Frame frame = makeFrame(static_cast<int>(state.range(0)));
  const auto first = arrangeLandmarks(frame.landmarks, frame.edges);
  if (!first.ok()) {
    state.SkipWithError(first.errors.joinedErrors().c_str());
    return;
  }
  std::vector<double> ms;
  Result<ArrangeResult> last;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    last = arrangeLandmarks(frame.landmarks, frame.edges, {}, first.value->t);
    benchmark::DoNotOptimize(last);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  state.counters["median_ms"] = medianMs(ms);
  if (last.ok()) {
    state.counters["cdt_ms"] = last.value->cdtMs;
    state.counters["springs_ms"] = last.value->springsMs;
    state.counters["road_it"] = last.value->roadIterations;
    state.counters["terrain_it"] = last.value->terrainIterations;
  }
}
BENCHMARK(ArrangeWarm)->Arg(500)->Arg(2000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
