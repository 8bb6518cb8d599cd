// Reference renderer and route-visibility metric on a navigation view, one core.
//   Terrain: 4 tiles of 257 x 257 vertices at 50 m (2 x 2, 25.6 km square, 524k triangles),
//     each with a 256 x 256 texture, rough synthetic relief; 640 x 480, 60 deg vertical fov,
//     camera 1 km behind the car at 30 deg tilt (Takahashi et al. 2006, Sec. 3.1).
//   RenderTerrain/1 (with MeshClusters), /0 (without): renderTerrain per frame; counter median_ms
//     over the iterations.
//   DrawLines: a 3 km route (10 m points, 6 px) plus 20 km of other roads (4 px) and 100 past
//     positions; counter median_ms.
//   MeasureRouteVisibility: 301 samples over 3 km; counter median_ms.
// Run: build/tests/bench_render [--benchmark_min_time=2]
#include <clearroute/render.h>
#include <clearroute/visibility.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <vector>

using namespace clearroute;

namespace {

constexpr int kVerts = 257;
constexpr double kSpacing = 50;

double heightAt(double x, double y) {
  return 600 * std::sin(x / 1900) * std::cos(y / 1300) + 250 * std::sin((x + 2 * y) / 520) +
         90 * std::cos((3 * x - y) / 260) + 35 * std::sin((x - 4 * y) / 110) + 800;
}

struct Tile {
  std::vector<float> positions, normals, texcoords;
  std::vector<std::uint32_t> indices;
  Image texture;
};

Tile makeTile(int tx, int ty) {
  Tile t;
  const double x0 = tx * (kVerts - 1) * kSpacing, y0 = ty * (kVerts - 1) * kSpacing;
  for (int j = 0; j < kVerts; ++j)
    for (int i = 0; i < kVerts; ++i) {
      const double x = x0 + i * kSpacing, y = y0 + j * kSpacing;
      const double h = heightAt(x, y);
      const double gx = (heightAt(x + 1, y) - heightAt(x - 1, y)) / 2, gy = (heightAt(x, y + 1) - heightAt(x, y - 1)) / 2;
      const double l = std::sqrt(gx * gx + gy * gy + 1);
      t.positions.insert(t.positions.end(), {static_cast<float>(x), static_cast<float>(y), static_cast<float>(h)});
      t.normals.insert(t.normals.end(),
                       {static_cast<float>(-gx / l), static_cast<float>(-gy / l), static_cast<float>(1 / l)});
      t.texcoords.insert(t.texcoords.end(), {static_cast<float>(i / (kVerts - 1.0)),
                                             static_cast<float>(1 - j / (kVerts - 1.0))});
    }
  for (int j = 0; j + 1 < kVerts; ++j)
    for (int i = 0; i + 1 < kVerts; ++i) {
      const auto v = static_cast<std::uint32_t>(j * kVerts + i);
      t.indices.insert(t.indices.end(), {v, v + 1, v + kVerts + 1, v, v + kVerts + 1, v + kVerts});
    }
  t.texture.width = t.texture.height = 256;
  t.texture.rgb.resize(256 * 256 * 3);
  for (int y = 0; y < 256; ++y)
    for (int x = 0; x < 256; ++x)
      for (int k = 0; k < 3; ++k)
        t.texture.rgb[static_cast<std::size_t>((y * 256 + x) * 3 + k)] =
            static_cast<std::uint8_t>((x * (k + 1) + y * (3 - k) + tx * 40 + ty * 80) & 0xff);
  return t;
}

constexpr double kHeading = 0.97;  // radians from east towards north: north-east

struct World {
  std::vector<Tile> tiles;
  std::vector<MeshClusters> clusters;
  std::vector<RenderMesh> meshes, clusteredMeshes;
  CameraView camera;
  Route route;
  std::vector<RenderLine> lines;
  World() {
    for (int ty = 0; ty < 2; ++ty)
      for (int tx = 0; tx < 2; ++tx) tiles.push_back(makeTile(tx, ty));
    for (const Tile& t : tiles) meshes.push_back({t.positions, t.normals, t.texcoords, t.indices, &t.texture});
    for (const Tile& t : tiles) clusters.push_back(buildMeshClusters(t.indices));
    for (std::size_t k = 0; k < tiles.size(); ++k)
      clusteredMeshes.push_back({tiles[k].positions, tiles[k].normals, tiles[k].texcoords, tiles[k].indices,
                                 &tiles[k].texture, &clusters[k]});
    // The car near the middle heading north-east; the camera 1 km behind at 30 deg tilt.
    const double cx = 11000, cy = 11000;
    const Enu car{cx, cy, heightAt(cx, cy) + 1};
    const double fe = std::cos(kHeading), fn = std::sin(kHeading);  // heading from east (camera.h)
    const Enu eye{car.e - fe * 1000 * std::cos(M_PI / 6), car.n - fn * 1000 * std::cos(M_PI / 6),
                  car.u + 1000 * std::sin(M_PI / 6)};
    camera.view = lookAt(eye, car, {0, 0, 1});
    camera.projection = perspective(60, 640.0 / 480.0, 5, 40000);
    // The route: 3 km ahead, gently curving, draped (+1 m), a point per 10 m.
    RenderLine routeLine;
    double d = 0;
    Enu prev = car;
    for (int k = 0; k <= 300; ++k) {
      const double s = k * 10.0, a = kHeading + 0.3 * std::sin(s / 700);
      const Enu p = k == 0 ? car : Enu{prev.e + 10 * std::cos(a), prev.n + 10 * std::sin(a), 0};
      const Enu q{p.e, p.n, heightAt(p.e, p.n) + 1};
      if (k > 0) d += std::hypot(q.e - prev.e, q.n - prev.n, q.u - prev.u);
      route.points.push_back(q);
      route.distanceM.push_back(d);
      route.tunnel.push_back(0);
      routeLine.points.push_back(q);
      prev = q;
    }
    route.lengthM = d;
    routeLine.widthPx = 6;
    // Other roads: a grid of straight draped roads, 20 km in all, grey.
    std::vector<RenderLine> roads;
    for (int r = 0; r < 10; ++r) {
      RenderLine road;
      road.rgb = {128, 128, 128};
      road.widthPx = 4;
      for (int k = 0; k <= 200; ++k) {
        const double e = 8000 + r * 600, n = 9000 + k * 10;
        road.points.push_back({e, n, heightAt(e, n) + 1});
      }
      lines.push_back(road);
    }
    RenderLine past;
    past.rgb = {140, 200, 255};
    past.widthPx = 5;
    past.depthTested = false;
    for (int k = 1; k <= 100; ++k) {
      const double e = car.e - fe * 10 * k, n = car.n - fn * 10 * k;
      past.points = {{e, n, heightAt(e, n) + 1}};
      lines.push_back(past);
    }
    lines.push_back(routeLine);
  }
};

World& world() {
  static World w;
  return w;
}

double medianMs(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// state.range(0): 1 with buildMeshClusters per tile (what a drive passes), 0 without.
void RenderTerrain(benchmark::State& state) {
  World& w = world();
  FrameBuffers frame;
  std::vector<double> ms;
  const std::vector<RenderMesh>& meshes = state.range(0) != 0 ? w.clusteredMeshes : w.meshes;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    renderTerrain(w.camera, meshes, frame, {});
    benchmark::DoNotOptimize(frame.depth.data());
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  state.counters["median_ms"] = medianMs(ms);
  int covered = 0;
  for (float d : frame.depth) covered += d < 1.0f;
  state.counters["terrain_px"] = covered;
}
BENCHMARK(RenderTerrain)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

void DrawLines(benchmark::State& state) {
  World& w = world();
  FrameBuffers terrain;
  renderTerrain(w.camera, w.meshes, terrain, {});
  FrameBuffers frame = terrain;
  std::vector<double> ms;
  for (auto _ : state) {
    state.PauseTiming();
    frame.color.rgb = terrain.color.rgb;
    state.ResumeTiming();
    const auto t0 = std::chrono::steady_clock::now();
    drawLines(w.camera, w.lines, frame);
    drawCar(w.camera, w.route.points.front(), kHeading, frame);
    benchmark::DoNotOptimize(frame.color.rgb.data());
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  state.counters["median_ms"] = medianMs(ms);
}
BENCHMARK(DrawLines)->Unit(benchmark::kMillisecond);

void MeasureRouteVisibility(benchmark::State& state) {
  World& w = world();
  FrameBuffers terrain;
  renderTerrain(w.camera, w.meshes, terrain, {});
  VisibilityResult r;
  std::vector<double> ms;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    r = measureRouteVisibility(w.camera, terrain, w.route, 0, {});
    benchmark::DoNotOptimize(r);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  state.counters["median_ms"] = medianMs(ms);
  state.counters["samples"] = r.samples;
  state.counters["visible_fraction"] = r.visibleFraction;
}
BENCHMARK(MeasureRouteVisibility)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
