// Benchmark: the reference renderer on the real Andorra drive (route 1 of routes.json, Encamp ->
// Port d'Envalira, CG-2), one core. Prints numbers; not a test.
//   The bake is opened through the runtime as clearroute-drive does (TileStream, synchronous
//   loading; routing_graph.bin, findRoute, simulateDrive at 50 km/h and 10 frames/s, the
//   navigation camera, tiles within 8 km of the car and in the view frustum). Every
//   kFrameStride-th frame of the drive is prepared once (tiles, textures, lines); the benchmarks
//   then render those frames in turn.
//   RenderTerrainDrive/1 (with buildMeshClusters per tile, as the drive should), /0 (without):
//     renderTerrain per frame; counters median_ms (wall, target <= 8 ms),
//     p90_ms, cpu_median_ms (this thread's CPU time: the number to read on a loaded machine).
//   Each benchmark runs one iteration per prepared frame.
//   DrawLinesDrive: drawLines (other roads, past route, route ahead) + drawCar; median_ms.
//   VisibilityDrive: measureRouteVisibility; median_ms.
// Run: bench_drive_render [--tiles DIR] [benchmark flags]
//   DIR defaults to $CLEARROUTE_TEST_SCRATCH/andorra (the test fixture bake); skipped with a
//   message when it is missing.
#include <clearroute/camera.h>
#include <clearroute/drive.h>
#include <clearroute/fetch.h>
#include <clearroute/render.h>
#include <clearroute/route.h>
#include <clearroute/routing_graph.h>
#include <clearroute/tile_cache.h>
#include <clearroute/visibility.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

using namespace clearroute;

namespace {

// Route 1 of /work/shared/data/andorra/routes.json (OSM node ids).
constexpr std::int64_t kFromNode = 51363250, kToNode = 206333347;
constexpr int kFrameStride = 20;
constexpr double kViewRadiusM = 8000;  // as clearroute-drive (DriveToolOptions::viewRadiusM)

struct Frame {
  CameraView camera;
  double distanceM = 0;
  Enu car;
  double headingRad = 0;
  std::vector<std::shared_ptr<const TileMesh>> tiles;
  std::vector<const Image*> textures;
  std::vector<const MeshClusters*> clusters;
  std::vector<RenderLine> lines;
};

struct Drive {
  std::string error;  // non-empty: the benchmarks skip with this message
  Route route;
  std::vector<Frame> frames;
  std::map<std::pair<int, int>, Image> textures;
  std::map<std::pair<int, int>, MeshClusters> clusters;  // built once per tile, as a drive would
  ShadingOptions shading;
  VisibilityOptions visibility;
};

std::string g_tiles = CLEARROUTE_TEST_SCRATCH "/andorra";

void load(Drive& d) {
  if (!std::filesystem::exists(g_tiles + "/tileset.json")) {
    d.error = g_tiles + "/tileset.json is missing: bake Andorra there (or pass --tiles DIR)";
    return;
  }
  TileCacheOptions cache;
  cache.synchronous = true;
  cache.budgetBytes = std::size_t{1} << 30;  // every tile of the drive stays decoded: we time rendering only
  auto opened = TileStream::open(makeFetcher(g_tiles), cache);
  if (!opened.ok()) {
    d.error = opened.errors.joinedErrors();
    return;
  }
  TileStream& stream = **opened.value;
  const TilesetInfo& tileset = stream.tileset();
  auto graphBytes = makeFetcher(g_tiles)->fetch("routing_graph.bin");
  if (!graphBytes.ok()) {
    d.error = graphBytes.errors.joinedErrors();
    return;
  }
  const auto graph = parseRoutingGraph(*graphBytes.value);
  if (!graph.ok()) {
    d.error = graph.errors.joinedErrors();
    return;
  }
  auto route = findRoute(*graph.value, kFromNode, kToNode);
  if (!route.ok()) {
    d.error = route.errors.joinedErrors();
    return;
  }
  d.route = std::move(*route.value);
  const auto drive = simulateDrive(d.route, DriveOptions{});
  if (!drive.ok()) {
    d.error = drive.errors.joinedErrors();
    return;
  }
  d.shading.ambient = 0.65;  // as clearroute-drive
  for (std::size_t fi = 0; fi < drive.value->size(); fi += kFrameStride) {
    const DriveFrame& df = (*drive.value)[fi];
    auto camera = navigationCamera(NavCameraOptions{}, df.car, df.headingRad);
    if (!camera.ok()) {
      d.error = camera.errors.joinedErrors();
      return;
    }
    Frame f;
    f.camera = *camera.value;
    f.distanceM = df.distanceM;
    f.car = df.car;
    f.headingRad = df.headingRad;
    TileRequestResult got = stream.acquire(frameTiles(tileset, f.camera, df.car, kViewRadiusM, 0).tiles);
    if (!got.missing.empty()) {
      d.error = "tiles missing from the bake: " + got.errors.joinedErrors();
      return;
    }
    f.tiles = std::move(got.tiles);
    for (const auto& tile : f.tiles) {
      auto it = d.textures.find({tile->address.x, tile->address.y});
      if (it == d.textures.end()) {
        auto image = decodePng(tile->texturePng);
        it = d.textures.emplace(std::pair{tile->address.x, tile->address.y}, image.ok() ? std::move(*image.value) : Image{})
                 .first;
      }
      f.textures.push_back(it->second.width > 0 ? &it->second : nullptr);
      auto cl = d.clusters.find({tile->address.x, tile->address.y});
      if (cl == d.clusters.end())
        cl = d.clusters.emplace(std::pair{tile->address.x, tile->address.y}, buildMeshClusters(tile->indices)).first;
      f.clusters.push_back(&cl->second);
      for (const auto& road : tile->roads) {
        std::vector<Enu> pts;
        for (const auto& p : road.points) pts.push_back({p[0], p[1], p[2]});
        f.lines.push_back({std::move(pts), {150, 150, 150}, 1.5, true, d.visibility.depthBiasM});
      }
    }
    f.lines.push_back({routeSlice(d.route, 0, df.distanceM), {150, 200, 255}, 4.0, true, d.visibility.depthBiasM});
    f.lines.push_back({routeSlice(d.route, df.distanceM, d.route.lengthM), {220, 0, 0}, 6.0, true, d.visibility.depthBiasM});
    d.frames.push_back(std::move(f));
  }
}

Drive& drive() {
  static Drive d = [] {
    Drive x;
    load(x);
    return x;
  }();
  return d;
}

std::vector<RenderMesh> meshesOf(const Frame& f, bool withClusters = true) {
  std::vector<RenderMesh> meshes;
  for (std::size_t k = 0; k < f.tiles.size(); ++k)
    meshes.push_back({f.tiles[k]->positions, f.tiles[k]->normals, f.tiles[k]->texcoords, f.tiles[k]->indices,
                      f.textures[k], withClusters ? f.clusters[k] : nullptr});
  return meshes;
}

double quantileMs(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

// CPU time of this thread, ms: on a machine shared with other jobs the wall time of a frame
// includes the time the thread waited for a core; its CPU time is what one core spends.
double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

// Every frame's terrain alone (what the lines are drawn over and the route is measured against).
std::vector<FrameBuffers> terrainOnlyFrames(const Drive& d) {
  std::vector<FrameBuffers> terrain(d.frames.size());
  for (std::size_t k = 0; k < d.frames.size(); ++k)
    renderTerrain(d.frames[k].camera, meshesOf(d.frames[k]), terrain[k], d.shading);
  return terrain;
}

// state.range(0): 1 with MeshClusters (as a drive should pass them), 0 without.
void RenderTerrainDrive(benchmark::State& state) {
  Drive& d = drive();
  if (!d.error.empty()) {
    state.SkipWithError(d.error.c_str());
    return;
  }
  std::vector<std::vector<RenderMesh>> meshes;
  for (const Frame& f : d.frames) meshes.push_back(meshesOf(f, state.range(0) != 0));
  FrameBuffers frame;
  std::vector<double> ms, cpuMs;
  std::size_t next = 0;
  for (auto _ : state) {
    const std::size_t k = next++ % d.frames.size();
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = threadCpuMs();
    renderTerrain(d.frames[k].camera, meshes[k], frame, d.shading);
    benchmark::DoNotOptimize(frame.depth.data());
    cpuMs.push_back(threadCpuMs() - c0);
    ms.push_back(msSince(t0));
  }
  state.counters["frames"] = static_cast<double>(d.frames.size());
  state.counters["median_ms"] = quantileMs(ms, 0.5);
  state.counters["p90_ms"] = quantileMs(ms, 0.9);
  state.counters["cpu_median_ms"] = quantileMs(cpuMs, 0.5);
}

void DrawLinesDrive(benchmark::State& state) {
  Drive& d = drive();
  if (!d.error.empty()) {
    state.SkipWithError(d.error.c_str());
    return;
  }
  const std::vector<FrameBuffers> terrain = terrainOnlyFrames(d);
  FrameBuffers frame;
  std::vector<double> ms;
  std::size_t next = 0;
  for (auto _ : state) {
    const std::size_t k = next++ % d.frames.size();
    state.PauseTiming();
    frame = terrain[k];
    state.ResumeTiming();
    const auto t0 = std::chrono::steady_clock::now();
    drawLines(d.frames[k].camera, d.frames[k].lines, frame);
    drawCar(d.frames[k].camera, d.frames[k].car, d.frames[k].headingRad, frame);
    benchmark::DoNotOptimize(frame.color.rgb.data());
    ms.push_back(msSince(t0));
  }
  state.counters["median_ms"] = quantileMs(ms, 0.5);
}

void VisibilityDrive(benchmark::State& state) {
  Drive& d = drive();
  if (!d.error.empty()) {
    state.SkipWithError(d.error.c_str());
    return;
  }
  const std::vector<FrameBuffers> terrain = terrainOnlyFrames(d);
  std::vector<double> ms;
  std::size_t next = 0;
  for (auto _ : state) {
    const std::size_t k = next++ % d.frames.size();
    const auto t0 = std::chrono::steady_clock::now();
    const VisibilityResult r = measureRouteVisibility(d.frames[k].camera, terrain[k], d.route, d.frames[k].distanceM, d.visibility);
    benchmark::DoNotOptimize(r);
    ms.push_back(msSince(t0));
  }
  state.counters["median_ms"] = quantileMs(ms, 0.5);
}

}  // namespace

int main(int argc, char** argv) {
  // --tiles DIR is ours; the rest goes to Google Benchmark.
  std::vector<char*> rest{argv[0]};
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--tiles") == 0 && i + 1 < argc) {
      g_tiles = argv[++i];
    } else {
      rest.push_back(argv[i]);
    }
  }
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  if (!std::filesystem::exists(g_tiles + "/tileset.json")) {
    std::printf("bench_drive_render: skipped: %s/tileset.json is missing (bake Andorra there, or pass --tiles DIR)\n",
                g_tiles.c_str());
    return 0;
  }
  // One iteration per prepared frame: each frame of the sample is timed exactly once.
  const Drive& d = drive();
  const auto frames = static_cast<benchmark::IterationCount>(std::max<std::size_t>(1, d.frames.size()));
  benchmark::RegisterBenchmark("RenderTerrainDrive", RenderTerrainDrive)->Arg(1)->Arg(0)->Iterations(frames)->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("DrawLinesDrive", DrawLinesDrive)->Iterations(frames)->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("VisibilityDrive", VisibilityDrive)->Iterations(frames)->Unit(benchmark::kMillisecond);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
