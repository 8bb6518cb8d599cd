// The 2D landmark arrangement (arrange_landmarks.h, Takahashi et al. 2006, Sec. 5) and its constrained
// Delaunay triangulation, ours against CGAL's, one core.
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
//   CdtOurs/N, CdtCgal/N: the triangulation alone (what arrangeLandmarks triangulates: the q with
//     the road edges as constraints), ours (runtime/src/deform/cdt.h) and CGAL's
//     (tests/support/cdt_cgal.h, the tests' oracle), on the same frames. Counters: median_ms,
//     best_ms, first_ms (the first call in this process: run one benchmark per process with
//     --benchmark_filter for a fresh-process figure), steiner.
//   CdtOursKeyframes, CdtCgalKeyframes: the same on the real keyframes of Andorra route 1 (every
//     kKeyframeStride-th keyframe of clearroute-drive's default drive, route_keyframes.h), one
//     keyframe per iteration in turn; skipped with a message when the bake is missing.
//     ArrangeKeyframes: arrangeLandmarks on them (its cdt_ms: the CDT plus the neighbour lists).
// Run: build/tests/bench_arrange [--benchmark_min_time=2] [--tiles DIR]
//   DIR defaults to the Andorra test bake ($CLEARROUTE_ANDORRA_OUT, else the test scratch).
#include "deform/arrange_landmarks.h"

#include "deform/arrangement_input.h"
#include "deform/cdt.h"

#include "cdt_cgal.h"
#include "route_keyframes.h"
#include "test_support.h"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

using namespace clearroute;
using namespace clearroute::detail;  // the deformation's private steps (runtime/src/deform/)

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
  while (static_cast<int>(f.landmarks.size()) < count)
    f.landmarks.push_back(make({ux(rng), uy(rng)}, LandmarkKind::Terrain));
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

// ---- the triangulation alone, ours and CGAL's ----

using CdtBuilder = Result<detail::CdtMesh> (*)(std::span<const detail::CdtPoint>, std::span<const RoadEdge>);

struct CdtInput {
  std::vector<detail::CdtPoint> points;
  std::vector<RoadEdge> edges;
};

CdtInput cdtInputOf(std::span<const ArrangeLandmark> landmarks, std::vector<RoadEdge> edges) {
  return {detail::arrangementCdtPoints(landmarks), std::move(edges)};
}

// Runs call(i) for i = 0, 1, ... (mod count) in turn, one per iteration, and returns the wall
// time of each, ms. `call` returns "" or an error, which skips the benchmark.
template <typename Call>
std::vector<double> timeInTurn(benchmark::State& state, std::size_t count, Call call) {
  std::vector<double> ms;
  std::size_t next = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::string error = call(next);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    next = (next + 1) % count;
    if (!error.empty()) {
      state.SkipWithError(error.c_str());
      break;
    }
  }
  return ms;
}

// Times `build` on the inputs in turn.
void timeCdt(benchmark::State& state, CdtBuilder build, const std::vector<CdtInput>& inputs) {
  std::size_t steiner = 0;
  const std::vector<double> ms = timeInTurn(state, inputs.size(), [&](std::size_t i) {
    auto mesh = build(inputs[i].points, inputs[i].edges);
    benchmark::DoNotOptimize(mesh);
    if (!mesh.ok()) return mesh.errors.joinedErrors();
    steiner = mesh.value->vertexCount() - mesh.value->pointVertexCount;
    return std::string();
  });
  state.counters["first_ms"] = ms.empty() ? 0 : ms.front();
  state.counters["median_ms"] = medianMs(ms);
  state.counters["best_ms"] = ms.empty() ? 0 : *std::min_element(ms.begin(), ms.end());
  state.counters["steiner"] = static_cast<double>(steiner);
}

void CdtOurs(benchmark::State& state) {
  const Frame frame = makeFrame(static_cast<int>(state.range(0)));
  timeCdt(state, detail::buildConstrainedDelaunay, {cdtInputOf(frame.landmarks, frame.edges)});
}
BENCHMARK(CdtOurs)->Arg(500)->Arg(2000)->Unit(benchmark::kMillisecond);

void CdtCgal(benchmark::State& state) {
  const Frame frame = makeFrame(static_cast<int>(state.range(0)));
  timeCdt(state, test::cgalConstrainedDelaunay, {cdtInputOf(frame.landmarks, frame.edges)});
}
BENCHMARK(CdtCgal)->Arg(500)->Arg(2000)->Unit(benchmark::kMillisecond);

// ---- real keyframes (Andorra route 1) ----

constexpr int kKeyframeStride = 5;
std::filesystem::path g_tiles;

struct Keyframes {
  std::string error;  // non-empty: the benchmarks skip with this message
  std::vector<detail::ArrangementInput> inputs;
};

const Keyframes& routeKeyframes() {
  static const Keyframes keyframes = [] {
    Keyframes k;
    const auto routes = test::sharedDir() / "data" / "andorra" / "routes.json";
    if (!std::filesystem::exists(g_tiles / "tileset.json") || !std::filesystem::exists(routes)) {
      k.error = (g_tiles / "tileset.json").string() + " or " + routes.string() +
                " is missing: bake Andorra there (ctest -R andorra_bake) or pass --tiles DIR";
      return k;
    }
    k.error = test::forEachRouteKeyframe(g_tiles, routes, 0, kKeyframeStride,
                                         [&](const test::RouteKeyframe& key) { k.inputs.push_back(key.input); });
    if (k.error.empty() && k.inputs.empty()) k.error = "no keyframes";
    return k;
  }();
  return keyframes;
}

void timeKeyframes(benchmark::State& state, CdtBuilder build) {
  const Keyframes& k = routeKeyframes();
  if (!k.error.empty()) {
    state.SkipWithError(k.error.c_str());
    return;
  }
  std::vector<CdtInput> inputs;
  double landmarks = 0;
  for (const auto& in : k.inputs) {
    inputs.push_back(cdtInputOf(in.landmarks, in.edges));
    landmarks += static_cast<double>(in.landmarks.size());
  }
  timeCdt(state, build, inputs);
  state.counters["keyframes"] = static_cast<double>(inputs.size());
  state.counters["landmarks"] = landmarks / static_cast<double>(inputs.size());
}

void CdtOursKeyframes(benchmark::State& state) {
  timeKeyframes(state, detail::buildConstrainedDelaunay);
}
BENCHMARK(CdtOursKeyframes)->Unit(benchmark::kMillisecond)->Iterations(2000);

void CdtCgalKeyframes(benchmark::State& state) {
  timeKeyframes(state, test::cgalConstrainedDelaunay);
}
BENCHMARK(CdtCgalKeyframes)->Unit(benchmark::kMillisecond)->Iterations(2000);

void ArrangeKeyframes(benchmark::State& state) {
  const Keyframes& k = routeKeyframes();
  if (!k.error.empty()) {
    state.SkipWithError(k.error.c_str());
    return;
  }
  std::vector<double> cdtMs;
  const std::vector<double> ms = timeInTurn(state, k.inputs.size(), [&](std::size_t i) {
    auto a = arrangeLandmarks(k.inputs[i].landmarks, k.inputs[i].edges);
    benchmark::DoNotOptimize(a);
    if (!a.ok()) return a.errors.joinedErrors();
    cdtMs.push_back(a.value->cdtMs);
    return std::string();
  });
  state.counters["median_ms"] = medianMs(ms);
  state.counters["cdt_median_ms"] = medianMs(cdtMs);
}
BENCHMARK(ArrangeKeyframes)->Unit(benchmark::kMillisecond)->Iterations(1000);

}  // namespace

int main(int argc, char** argv) {
  g_tiles = test::andorraBakeDir();
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--tiles") == 0 && i + 1 < argc) {
      g_tiles = argv[++i];
      continue;
    }
    rest.push_back(argv[i]);
  }
  int count = static_cast<int>(rest.size());
  benchmark::Initialize(&count, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
