// Benchmark: the navigation view to the horizon on the real Andorra drive (route 1 of
// routes.json, Encamp -> Port d'Envalira), the reference renderer on one core. Prints numbers;
// not a test.
//
// For every --stride-th frame of the drive (50 km/h, 10 frames a second, the navigation camera
// with --tilt) it selects the tiles three ways (frameTiles, tile_cache.h):
//   radius    level 0 within 8 km of the car (clearroute-drive's default, no pyramid);
//   level0    level 0 only out to --horizon-m (the same two layers as the pyramid's, every tile
//             refined to level 0: maxPixelError 0, no triangle bound);
//   pyramid   level 0 within 8 km, coarser tiles beyond by screen-space error within the
//             triangle bound (HorizonOptions' defaults: 2 px, 1,000,000 triangles), skirts drawn;
//   noskirt   the pyramid without its skirts (to count the cracks they hide).
// Per configuration: the triangles drawn a frame (surfaces and skirts), the decoded bytes of the
// frame's tiles (against TileCacheOptions' 64 MiB budget), the sky pixels a frame shows (terrain
// the configuration leaves out), the pixels where level0 shows terrain and this configuration
// sky (holes and cracks), and the render time: renderTerrain's thread CPU time per frame, in the
// first pass over the frames (fresh: this process's first render of each frame) and in --passes
// warm passes after it (the best and the median of the passes' medians). All tiles are decoded
// once before timing (TileStream, synchronous, a budget that holds them all): rendering is
// timed, not loading.
//
// Run: bench_horizon [--tiles DIR] [--tilt DEG] [--horizon-m M] [--stride K] [--passes N]
//                    [--pixel-error PX] [--max-triangles N]
//   DIR defaults to $CLEARROUTE_TEST_SCRATCH/andorra (the test fixture bake); skipped with a
//   message when it is missing. Defaults: tilt 30 (the navigation camera's), 100 km, every 200th
//   frame, 3 warm passes, the pyramid's budgets LevelSelectionOptions' (2 px, 1,000,000).
#include <clearroute/camera.h>
#include <clearroute/drive.h>
#include <clearroute/fetch.h>
#include <clearroute/render.h>
#include <clearroute/route.h>
#include <clearroute/routing_graph.h>
#include <clearroute/statistics.h>
#include <clearroute/tile_cache.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

using namespace clearroute;

namespace {

constexpr std::int64_t kFromNode = 51363250, kToNode = 206333347;  // route 1 (OSM node ids)
constexpr double kRadiusM = 8000;                                  // DriveToolOptions::viewRadiusM

double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

struct Tiles {
  std::map<std::string, std::shared_ptr<const TileMesh>> mesh;
  std::map<std::string, Image> texture;
  std::map<std::string, MeshClusters> clusters;
};

// One frame of one configuration: its two layers' meshes.
struct Scene {
  std::vector<RenderMesh> nearLayer, distantLayer;
  std::optional<CameraView> distantCamera;
  std::size_t triangles = 0, bytes = 0;
};

Scene sceneOf(const FrameTiles& f, Tiles& tiles, TileStream& stream, bool skirts) {
  Scene s;
  s.distantCamera = f.distantCamera;
  for (std::size_t k = 0; k < f.drawn; ++k) {
    const std::string name = tileName(f.tiles[k]);
    if (!tiles.mesh.contains(name)) {
      const TileAddress a = f.tiles[k];
      auto got = stream.acquire(std::span(&a, 1));
      if (got.tiles.empty()) {
        std::fprintf(stderr, "bench_horizon: tile %s: %s\n", name.c_str(), got.errors.joinedErrors().c_str());
        std::exit(1);
      }
      const auto& mesh = got.tiles.front();
      tiles.mesh[name] = mesh;
      auto image = decodePng(mesh->texturePng);
      tiles.texture[name] = image.ok() ? std::move(*image.value) : Image{};
      tiles.clusters[name] = buildMeshClusters(mesh->indices);
    }
    const TileMesh& t = *tiles.mesh[name];
    const Image* texture = tiles.texture[name].width > 0 ? &tiles.texture[name] : nullptr;
    auto& layer = k < f.nearDrawn ? s.nearLayer : s.distantLayer;
    layer.push_back({t.positions, t.normals, t.texcoords, t.indices, texture, &tiles.clusters[name]});
    s.triangles += t.triangleCount();
    if (skirts && !t.skirt.indices.empty()) {
      layer.push_back({t.skirt.positions, t.skirt.normals, t.skirt.texcoords, t.skirt.indices, texture, nullptr});
      s.triangles += t.skirt.indices.size() / 6;  // kept in both windings
    }
    s.bytes += tileByteSize(t);
  }
  return s;
}

void render(const CameraView& camera, const Scene& s, FrameBuffers& out, const ShadingOptions& shading) {
  if (s.distantCamera)
    renderTerrain(camera, s.nearLayer, DistantLayer{*s.distantCamera, s.distantLayer}, out, shading);
  else
    renderTerrain(camera, s.nearLayer, out, shading);
}

std::size_t skyPixels(const Image& image, const Rgb8& sky) {
  std::size_t n = 0;
  for (std::size_t p = 0; p + 2 < image.rgb.size(); p += 3)
    n += image.rgb[p] == sky[0] && image.rgb[p + 1] == sky[1] && image.rgb[p + 2] == sky[2] ? 1 : 0;
  return n;
}

// Pixels that are sky in `a` but terrain in `reference`.
std::size_t holes(const Image& a, const Image& reference, const Rgb8& sky) {
  std::size_t n = 0;
  for (std::size_t p = 0; p + 2 < a.rgb.size() && p + 2 < reference.rgb.size(); p += 3) {
    const bool skyA = a.rgb[p] == sky[0] && a.rgb[p + 1] == sky[1] && a.rgb[p + 2] == sky[2];
    const bool skyR = reference.rgb[p] == sky[0] && reference.rgb[p + 1] == sky[1] && reference.rgb[p + 2] == sky[2];
    n += skyA && !skyR ? 1 : 0;
  }
  return n;
}

double maxOf(const std::vector<double>& v) { return v.empty() ? 0 : *std::max_element(v.begin(), v.end()); }

}  // namespace

int main(int argc, char** argv) {
  std::string dir = CLEARROUTE_TEST_SCRATCH "/andorra";
  double tilt = kDefaultNavTiltDeg, horizonM = 100000;
  int stride = 200, passes = 3;
  LevelSelectionOptions budgets;  // the pyramid's: HorizonOptions' defaults unless given
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--tiles")
      dir = argv[i + 1];
    else if (a == "--tilt")
      tilt = std::atof(argv[i + 1]);
    else if (a == "--horizon-m")
      horizonM = std::atof(argv[i + 1]);
    else if (a == "--stride")
      stride = std::max(1, std::atoi(argv[i + 1]));
    else if (a == "--passes")
      passes = std::max(1, std::atoi(argv[i + 1]));
    else if (a == "--pixel-error")
      budgets.maxPixelError = std::atof(argv[i + 1]);
    else if (a == "--max-triangles")
      budgets.maxTriangles = static_cast<std::size_t>(std::atof(argv[i + 1]));
    else {
      std::fprintf(stderr, "bench_horizon: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (!std::filesystem::exists(dir + "/tileset.json")) {
    std::printf("bench_horizon: skipped: %s/tileset.json is missing (ctest -R andorra_bake, or pass --tiles DIR)\n",
                dir.c_str());
    return 0;
  }
  TileCacheOptions cache;
  cache.synchronous = true;
  cache.budgetBytes = std::size_t{4} << 30;  // every tile stays decoded: rendering is timed, not loading
  auto opened = TileStream::open(makeFetcher(dir), cache);
  if (!opened.ok()) {
    std::fprintf(stderr, "bench_horizon: %s\n", opened.errors.joinedErrors().c_str());
    return 1;
  }
  TileStream& stream = **opened.value;
  const TilesetInfo& tileset = stream.tileset();
  const auto graph = fetchRoutingGraph(dir);
  const auto route =
      graph.ok() ? findRoute(*graph.value, kFromNode, kToNode) : Result<Route>::failure(graph.errors.joinedErrors());
  if (!route.ok()) {
    std::fprintf(stderr, "bench_horizon: route 1: %s\n", route.errors.joinedErrors().c_str());
    return 1;
  }
  const auto drive = simulateDrive(*route.value, DriveOptions{});
  if (!drive.ok()) return 1;
  NavCameraOptions cameraOptions;
  cameraOptions.tiltDeg = tilt;

  struct Config {
    const char* name;
    bool pyramid, levelZeroOnly, skirts;
  };
  const Config configs[] = {{"radius", false, false, true},
                            {"level0", true, true, true},
                            {"pyramid", true, false, true},
                            {"noskirt", true, false, false}};
  constexpr std::size_t kConfigs = std::size(configs);
  Tiles tiles;
  std::vector<CameraView> cameras;
  std::vector<std::array<Scene, kConfigs>> scenes;
  for (std::size_t fi = 0; fi < drive.value->size(); fi += static_cast<std::size_t>(stride)) {
    const DriveFrame& df = (*drive.value)[fi];
    const auto camera = navigationCamera(cameraOptions, df.car, df.headingRad);
    if (!camera.ok()) continue;
    cameras.push_back(*camera.value);
    std::array<Scene, kConfigs> frame;
    for (std::size_t c = 0; c < kConfigs; ++c) {
      HorizonOptions horizon;
      horizon.levels = budgets;
      if (configs[c].pyramid) horizon.horizonM = horizonM;
      if (configs[c].levelZeroOnly) {
        horizon.levels.maxPixelError = 0;
        horizon.levels.maxTriangles = std::numeric_limits<std::size_t>::max();
      }
      frame[c] =
          sceneOf(frameTiles(tileset, *camera.value, df.car, kRadiusM, 0, horizon), tiles, stream, configs[c].skirts);
    }
    scenes.push_back(std::move(frame));
  }
  const std::size_t frames = cameras.size();
  ShadingOptions shading;
  shading.ambient = 0.65;  // as clearroute-drive

  // Images and sky: one render per frame and configuration (also the fresh pass's timing).
  std::array<std::vector<double>, kConfigs> freshMs, triangles, megabytes, sky, holesVsLevel0;
  std::vector<std::array<Image, kConfigs>> images(frames);
  FrameBuffers buffers;
  for (std::size_t k = 0; k < frames; ++k)
    for (std::size_t c = 0; c < kConfigs; ++c) {
      const double t0 = threadCpuMs();
      render(cameras[k], scenes[k][c], buffers, shading);
      freshMs[c].push_back(threadCpuMs() - t0);
      images[k][c] = buffers.color;
      triangles[c].push_back(static_cast<double>(scenes[k][c].triangles));
      megabytes[c].push_back(static_cast<double>(scenes[k][c].bytes) / 1048576.0);
      sky[c].push_back(static_cast<double>(skyPixels(buffers.color, shading.sky)));
    }
  for (std::size_t k = 0; k < frames; ++k)
    for (std::size_t c = 0; c < kConfigs; ++c)
      holesVsLevel0[c].push_back(static_cast<double>(holes(images[k][c], images[k][1], shading.sky)));
  // Warm passes: each configuration over every frame, the passes' medians.
  std::array<std::vector<double>, kConfigs> passMedians;
  for (int p = 0; p < passes; ++p)
    for (std::size_t c = 0; c < kConfigs; ++c) {
      std::vector<double> ms;
      for (std::size_t k = 0; k < frames; ++k) {
        const double t0 = threadCpuMs();
        render(cameras[k], scenes[k][c], buffers, shading);
        ms.push_back(threadCpuMs() - t0);
      }
      passMedians[c].push_back(median(ms));
    }

  std::printf(
      "bench_horizon: route 1, %zu frames (every %d-th at 10 fps), tilt %.0f deg, %d x %d px, horizon %.0f km, "
      "pyramid %.1f px within %zu triangles, reference renderer, thread CPU ms\n",
      frames, stride, tilt, cameraOptions.width, cameraOptions.height, horizonM / 1000, budgets.maxPixelError,
      budgets.maxTriangles);
  std::printf("%-8s %12s %12s %9s %9s %10s %10s %10s %10s %10s %10s\n", "config", "tri_median", "tri_max", "MB_max",
              "sky_mean", "holes_mean", "holes_max", "fresh_med", "fresh_best", "warm_best", "warm_med");
  for (std::size_t c = 0; c < kConfigs; ++c) {
    std::printf("%-8s %12.0f %12.0f %9.1f %9.0f %10.1f %10.0f %10.1f %10.1f %10.1f %10.1f\n", configs[c].name,
                median(triangles[c]), maxOf(triangles[c]), maxOf(megabytes[c]), mean(sky[c]),
                mean(holesVsLevel0[c]), maxOf(holesVsLevel0[c]), median(freshMs[c]),
                *std::min_element(freshMs[c].begin(), freshMs[c].end()),
                *std::min_element(passMedians[c].begin(), passMedians[c].end()), median(passMedians[c]));
  }
  std::printf(
      "(sky: pixels of the sky colour per frame; holes: pixels that are sky here and terrain in level0; "
      "fresh: this process's first render of each frame, median and best over frames; warm: the best and "
      "the median of %d passes' medians)\n",
      passes);
  return 0;
}
