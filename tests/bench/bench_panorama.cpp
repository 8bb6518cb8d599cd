// The variational panorama solver (panorama.h) on a 256 x 256-vertex region.
//   Terrain: 256 x 256 vertices at 50 m (12.75 km square), rough synthetic relief (a range of
//     ridges 400-800 m high across the view plus smaller hills), one core.
//   Features: a winding valley road behind the main ridge and a straight road across the far
//     half, rasterised with a linear falloff over two cells (f = 1 on the road).
//   Camera: perspective 640 x 480, 45 deg vertical fov, 1 km south of the region and 900 m up,
//     looking at its centre.
//   SolveDefaults: solvePanorama with the default options (control spacing 32 vertices, 3 levels,
//     100 L-BFGS iterations per level); counters: wall_s (the solver's own wall time), the
//     energies before/after, iterations per level and summed, evaluations, solver warnings
//     (printed to stderr).
//   EvaluateTotal: one total energy + gradient evaluation of all terms at the identity
//     (evaluatePanoramaTerm for each term); counter ms.
// The budget is <= 60 s for SolveDefaults on this machine.
// Run: build/tests/bench_panorama
#include <clearroute/camera.h>
#include <clearroute/panorama.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>
#include <vector>

using namespace clearroute;

namespace {

constexpr int kN = 256;
constexpr double kSpacing = 50;

double heightAt(double x, double y) {
  const double ridge = 700 * std::exp(-std::pow((y - 4500) / 900, 2)) * (0.8 + 0.2 * std::sin(x / 1300));
  return ridge + 180 * std::sin(x / 900) * std::cos(y / 1100) + 60 * std::sin((x + 2 * y) / 420) + 1200;
}

/// Distance from (x, y) to the two roads: a winding road along y ~ 7000 m and a straight one at
/// y = 10500 m (metres; the winding one by vertical distance, close enough for a feature map).
double roadDistance(double x, double y) {
  const double winding = std::abs(y - (7000 + 600 * std::sin(x / 1500)));
  const double straight = std::abs(y - 10500);
  return std::min(winding, straight);
}

struct Scene {
  std::vector<float> positions, feature;
  CameraView camera;
  [[nodiscard]] PanoramaRegion region() const { return {kN, kN, kSpacing, positions, feature}; }
};

Scene makeScene() {
  Scene s;
  for (int j = 0; j < kN; ++j)
    for (int i = 0; i < kN; ++i) {
      const double x = i * kSpacing, y = j * kSpacing;
      s.positions.insert(s.positions.end(),
                         {static_cast<float>(x), static_cast<float>(y), static_cast<float>(heightAt(x, y))});
      s.feature.push_back(static_cast<float>(std::max(0.0, 1.0 - roadDistance(x, y) / (2 * kSpacing))));
    }
  const double c = 0.5 * (kN - 1) * kSpacing;
  const std::array<double, 3> eye{c, -1000, 2100}, target{c, c, 1200};
  s.camera.eye = eye;
  s.camera.width = 640;
  s.camera.height = 480;
  s.camera.fovyDeg = 45;
  s.camera.view = lookAt(eye, target, std::array<double, 3>{0, 0, 1});
  s.camera.projection = perspective(45, 640.0 / 480.0, 10, 40000);
  return s;
}

void SolveDefaults(benchmark::State& state) {
  const Scene scene = makeScene();
  const PanoramaOptions options;
  for (auto _ : state) {
    const auto r = solvePanorama(scene.region(), scene.camera, options);
    if (!r.ok()) {
      state.SkipWithError(r.errors.joinedErrors().c_str());
      return;
    }
    const PanoramaResult& res = *r.value;
    state.counters["wall_s"] = res.wallSeconds;
    state.counters["occ_before"] = res.before.occlusion;
    state.counters["occ_after"] = res.after.occlusion;
    state.counters["screen_before"] = res.before.screen;
    state.counters["screen_after"] = res.after.screen;
    state.counters["tang_after"] = res.after.tangential;
    state.counters["curv_after"] = res.after.curvature;
    state.counters["iterations"] = std::accumulate(res.iterationsPerLevel.begin(), res.iterationsPerLevel.end(), 0);
    state.counters["evaluations"] =
        std::accumulate(res.evaluationsPerLevel.begin(), res.evaluationsPerLevel.end(), 0);
    for (std::size_t level = 0; level < res.iterationsPerLevel.size(); ++level)
      state.counters["iterations_level" + std::to_string(level)] = res.iterationsPerLevel[level];
    state.counters["warnings"] = static_cast<double>(r.errors.warnings.size());
    for (const auto& w : r.errors.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  }
}
BENCHMARK(SolveDefaults)->Iterations(1)->Unit(benchmark::kSecond);

void EvaluateTotal(benchmark::State& state) {
  const Scene scene = makeScene();
  const PanoramaOptions options;
  const std::vector<double> rest(scene.positions.begin(), scene.positions.end());
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    double sum = 0;
    for (PanoramaTerm term : {PanoramaTerm::Curvature, PanoramaTerm::Tangential, PanoramaTerm::Screen,
                              PanoramaTerm::BackFace, PanoramaTerm::Occlusion}) {
      const auto r = evaluatePanoramaTerm(scene.region(), scene.camera, options, term, rest);
      if (r.ok()) sum += r.value->value;
    }
    benchmark::DoNotOptimize(sum);
    state.counters["ms"] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
}
BENCHMARK(EvaluateTotal)->Iterations(3)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
