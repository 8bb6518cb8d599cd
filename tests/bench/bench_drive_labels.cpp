// What the drive's labels and ghost (drive_labels.h) add to a written frame, one core, CPU time:
//   ViewLabel: one view's label at scale 2 on a 640 x 480 image (three lines: name, fraction,
//     the ghost's legend); FramePosition: "frame N, X.XX km".
//   Ghost: the dashes of 90 hidden samples (900 m of route, the README's 8.1 km frame), built and
//     drawn by the reference renderer on a 640 x 480 frame.
//   MetricWithSamples/0, /1: measureRouteVisibility on a flat plane (301 samples) without and with
//     the sample list the ghost is drawn from.
// Run: build/tests/bench_drive_labels
#include "drive_labels.h"

#include <benchmark/benchmark.h>

#include <vector>

using namespace clearroute;
using namespace clearroute::tools;

namespace {

CameraView camera() {
  CameraView c;
  c.view = lookAt(Enu{0, -300, 300}, Enu{0, 600, 0}, Enu{0, 0, 1});
  c.projection = perspective(60, 640.0 / 480.0, 1, 10000);
  return c;
}

Route straightRoute() {
  Route r;
  for (double n = 0; n <= 3000; n += 10) {
    r.points.push_back({0, n, 0});
    r.distanceM.push_back(n);
    r.tunnel.push_back(0);
  }
  r.lengthM = 3000;
  return r;
}

void ViewLabel(benchmark::State& state) {
  FrameBuffers frame;
  clearFrame(camera(), frame, {});
  for (auto _ : state) {
    drawViewLabel(frame.color, {"perspective", 0.701, "", false, true}, 2);
    benchmark::DoNotOptimize(frame.color.rgb.data());
  }
}
BENCHMARK(ViewLabel);

void FramePosition(benchmark::State& state) {
  FrameBuffers frame;
  clearFrame(camera(), frame, {});
  for (auto _ : state) {
    drawFramePosition(frame.color, 1405, 8104, 2);
    benchmark::DoNotOptimize(frame.color.rgb.data());
  }
}
BENCHMARK(FramePosition);

void Ghost(benchmark::State& state) {
  const CameraView c = camera();
  FrameBuffers frame;
  clearFrame(c, frame, {});
  std::vector<RouteSample> samples;
  for (int k = 0; k <= 300; ++k) {
    RouteSample s;
    s.aheadM = 10.0 * k;
    s.point = {0, s.aheadM, 0};
    const ScreenPoint p = projectToScreen(c, s.point);
    s.x = p.x;
    s.y = p.y;
    s.state = k >= 208 && k < 298 ? SampleState::Hidden : SampleState::Visible;
    samples.push_back(s);
  }
  for (auto _ : state) {
    drawLines(c, hiddenRouteGhost(samples), frame);
    benchmark::DoNotOptimize(frame.color.rgb.data());
  }
}
BENCHMARK(Ghost);

void MetricWithSamples(benchmark::State& state) {
  const CameraView c = camera();
  std::vector<float> positions = {-5000, -5000, 0, 5000, -5000, 0, 5000, 5000, 0, -5000, 5000, 0};
  std::vector<float> normals = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
  std::vector<std::uint32_t> indices = {0, 1, 2, 0, 2, 3};
  const RenderMesh mesh{positions, normals, {}, indices, nullptr};
  FrameBuffers frame;
  renderTerrain(c, std::span(&mesh, 1), frame, {});
  const Route route = straightRoute();
  std::vector<RouteSample> samples;
  for (auto _ : state) {
    const VisibilityResult r = state.range(0) != 0 ? measureRouteVisibility(c, frame, route, 0, {}, samples)
                                                   : measureRouteVisibility(c, frame, route, 0, {});
    benchmark::DoNotOptimize(r.visible);
  }
}
BENCHMARK(MetricWithSamples)->Arg(0)->Arg(1);

}  // namespace

BENCHMARK_MAIN();
