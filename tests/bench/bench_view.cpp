// Benchmark: OcclusionFreeView::update over a real Andorra drive (route 1 of routes.json, Encamp ->
// Port d'Envalira), one core, as a head unit calls it: 50 km/h, 10 frames a second, tiles through
// TileStream (synchronous), the drawn tiles and those within the deformation radius. Prints numbers;
// not a test.
//
// Per frame it measures this thread's CPU time (the number to read on a loaded machine) and the
// wall time of
//   update   OcclusionFreeView::update (keyframes when due, the blend, the repair);
//   apply    the CPU path: deformPositions on the drawn tiles and the route draped (deformDraped);
// and, once the drive is warm (after the first kWarmFrames frames), the heap allocations (operator
// new and malloc calls, counted by this binary) and the minor page faults of each update: a steady
// frame should make none, so glibc's default malloc neither trims nor re-grows the heap under it.
// It reports medians, the 90th percentile, the per-frame cost with the keyframes amortised (total
// over frames), the keyframes' own median, the view's memory (memoryBytes) and the peak RSS.
//
// Run: bench_view [--tiles DIR] [--frames N] [--start-m M]
//   DIR defaults to $CLEARROUTE_TEST_SCRATCH/andorra (the test fixture bake); skipped with a
//   message when it is missing. N defaults to 3000 (5 minutes of driving); 0: the whole route.
#include <clearroute/camera.h>
#include <clearroute/deform.h>
#include <clearroute/drive.h>
#include <clearroute/fetch.h>
#include <clearroute/occlusion_free_view.h>
#include <clearroute/render.h>
#include <clearroute/route.h>
#include <clearroute/routing_graph.h>
#include <clearroute/statistics.h>
#include <clearroute/tile_cache.h>

#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <new>
#include <set>
#include <string>
#include <vector>

// Every heap allocation of this process, counted (operator new and the C allocator's entry points
// C++ code reaches through it; libraries calling malloc directly are counted by the malloc hook
// below only when they go through operator new, which is what our code does).
static std::atomic<long> g_allocations{0};
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

using namespace clearroute;

namespace {

constexpr std::int64_t kFromNode = 51363250, kToNode = 206333347;  // routes.json route 1
constexpr double kViewRadiusM = 8000;  // as clearroute-drive
constexpr int kWarmFrames = 200;

double cpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}
double wallMs() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
long minorFaults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

}  // namespace

int main(int argc, char** argv) {
  std::string tiles = CLEARROUTE_TEST_SCRATCH "/andorra";
  int frameLimit = 3000;
  double startM = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--tiles") == 0) tiles = argv[i + 1];
    else if (std::strcmp(argv[i], "--frames") == 0) frameLimit = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--start-m") == 0) startM = std::atof(argv[i + 1]);
  }
  if (!std::filesystem::exists(tiles + "/tileset.json")) {
    std::printf("bench_view: skipped: %s/tileset.json is missing (bake Andorra there, or pass --tiles DIR)\n",
                tiles.c_str());
    return 0;
  }
  TileCacheOptions cache;
  cache.synchronous = true;
  auto opened = TileStream::open(makeFetcher(tiles), cache);
  if (!opened.ok()) {
    std::fprintf(stderr, "bench_view: %s\n", opened.errors.joinedErrors().c_str());
    return 1;
  }
  TileStream& stream = **opened.value;
  const TilesetInfo& tileset = stream.tileset();
  auto graphBytes = makeFetcher(tiles)->fetch("routing_graph.bin");
  const auto graph = graphBytes.ok() ? parseRoutingGraph(*graphBytes.value) : Result<RoutingGraph>::failure("no graph");
  const auto route = graph.ok() ? findRoute(*graph.value, kFromNode, kToNode) : Result<Route>::failure("no graph");
  if (!route.ok()) {
    std::fprintf(stderr, "bench_view: %s\n", route.errors.joinedErrors().c_str());
    return 1;
  }
  DriveOptions drive;
  drive.startM = startM;
  const auto frames = simulateDrive(*route.value, drive);
  if (!frames.ok()) return 1;
  OcclusionFreeViewOptions vo;
  vo.framesPerSecond = drive.framesPerSecond;
  auto created = OcclusionFreeView::create(vo, *route.value, tileset.viewDirections);
  if (!created.ok()) {
    std::fprintf(stderr, "bench_view: %s\n", created.errors.joinedErrors().c_str());
    return 1;
  }
  OcclusionFreeView& view = **created.value;
  std::map<std::pair<int, int>, const std::array<double, 12>*> boxes;
  for (const TilesetTile& t : tileset.tiles) boxes[{t.address.x, t.address.y}] = &t.box;

  const int count = frameLimit > 0 ? std::min<int>(frameLimit, static_cast<int>(frames.value->size()))
                                   : static_cast<int>(frames.value->size());
  std::vector<double> updateCpu, updateWall, applyCpu, keyframeCpu, frameCpu, blendWall, repairWall, keyStepsWall, kSelect, kCdt,
      kSprings, kFit, kFloor;
  long steadyAllocs = 0, steadyFaults = 0, steadyFrames = 0, framesWithAllocs = 0;
  std::map<std::pair<int, int>, std::vector<float>> deformed;
  Route draped = *route.value;
  std::size_t viewBytesMax = 0;
  int errors = 0;
  for (int fi = 0; fi < count; ++fi) {
    const DriveFrame& f = (*frames.value)[static_cast<std::size_t>(fi)];
    const auto camera = navigationCamera(vo.camera, f.car, f.headingRad);
    if (!camera.ok()) return 1;
    const FrameTiles wanted = frameTiles(tileset, *camera.value, f.car, kViewRadiusM, view.wantedRadiusM());
    std::set<std::pair<int, int>> drawn;
    for (std::size_t k = 0; k < wanted.drawn; ++k) drawn.insert({wanted.tiles[k].x, wanted.tiles[k].y});
    const TileRequestResult got = stream.acquire(wanted.tiles);
    ViewFrameInput in;
    in.timeS = f.timeS;
    in.carDistanceM = f.distanceM;
    in.speedMps = drive.speedKmh / 3.6;
    in.camera = *camera.value;
    in.car = f.car;
    in.tiles = got.tiles;
    in.tilesComplete = got.missing.empty();

    const long allocs0 = g_allocations.load(), faults0 = minorFaults();
    const double c0 = cpuMs(), w0 = wallMs();
    const ViewUpdate u = view.update(in);
    const double c1 = cpuMs(), w1 = wallMs();
    const long allocs = g_allocations.load() - allocs0, faults = minorFaults() - faults0;
    errors += static_cast<int>(u.errors.errors.size());
    updateCpu.push_back(c1 - c0);
    updateWall.push_back(w1 - w0);
    if (u.keyframesMade > 0) keyframeCpu.push_back(c1 - c0);
    if (u.keyframesMade > 0) {
      keyStepsWall.push_back(u.timings.keyframes());
      kSelect.push_back(u.timings.select), kCdt.push_back(u.timings.cdt), kSprings.push_back(u.timings.springs);
      kFit.push_back(u.timings.mbaFit), kFloor.push_back(u.timings.floor);
    }
    blendWall.push_back(u.timings.blend);
    repairWall.push_back(u.timings.repair);
    if (fi >= kWarmFrames) {
      steadyAllocs += allocs;
      steadyFaults += faults;
      ++steadyFrames;
      framesWithAllocs += allocs > 0 ? 1 : 0;
    }

    // The CPU path: the drawn tiles' vertices and the route draped on them.
    const double a0 = cpuMs();
    if (u.deformation != nullptr) {
      for (const auto& tile : got.tiles) {
        if (drawn.count({tile->address.x, tile->address.y}) == 0) continue;
        std::vector<float>& out = deformed[{tile->address.x, tile->address.y}];
        out.resize(tile->positions.size());
        const auto box = boxes.find({tile->address.x, tile->address.y});
        if (box != boxes.end() && boxTouchesField(*box->second, u.deformation->flattening))
          deformPositions(*u.deformation, tile->positions, out);
      }
      for (std::size_t k = 0; k < draped.points.size(); ++k) draped.points[k] = view.deformDraped(route.value->points[k]);
    }
    applyCpu.push_back(cpuMs() - a0);
    frameCpu.push_back(updateCpu.back() + applyCpu.back());
    viewBytesMax = std::max(viewBytesMax, view.memoryBytes());
  }
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  std::printf("bench_view: Andorra route 1, %d frames at 10 fps from %.0f m (%.1f km), one core; CPU ms per frame "
              "(wall in brackets)\n",
              count, startM, (*frames.value)[static_cast<std::size_t>(count - 1)].distanceM / 1000 - startM / 1000);
  std::printf("  update:  median %.3f (%.3f), p90 %.3f, amortised (mean) %.3f ms; keyframe frames (%zu): median %.3f ms\n",
              median(updateCpu), median(updateWall), percentile(updateCpu, 0.9), mean(updateCpu), keyframeCpu.size(),
              median(keyframeCpu));
  std::printf("  stages (wall): blend median %.3f, repair median %.3f (p90 %.3f), keyframe steps median %.3f ms\n",
              median(blendWall), median(repairWall), percentile(repairWall, 0.9), median(keyStepsWall));
  std::printf("  keyframe steps (wall, medians): select %.3f, cdt %.3f, springs %.3f, fit %.3f, floor %.3f ms\n",
              median(kSelect), median(kCdt), median(kSprings), median(kFit), median(kFloor));
  std::printf("  apply:   median %.3f ms (deformPositions on the drawn tiles, the route draped)\n", median(applyCpu));
  std::printf("  update + apply: median %.3f, amortised %.3f ms\n", median(frameCpu), mean(frameCpu));
  std::printf("  steady state (frames %d..%d): %.2f heap allocations and %.2f minor page faults per update; %ld of %ld "
              "updates allocated\n",
              kWarmFrames, count - 1, steadyFrames > 0 ? static_cast<double>(steadyAllocs) / static_cast<double>(steadyFrames) : 0.0,
              steadyFrames > 0 ? static_cast<double>(steadyFaults) / static_cast<double>(steadyFrames) : 0.0, framesWithAllocs, steadyFrames);
  std::printf("  view memory (memoryBytes) at most %.1f MB; peak RSS of this process %.0f MB; %d errors\n",
              static_cast<double>(viewBytesMax) / 1048576.0, static_cast<double>(ru.ru_maxrss) / 1024.0, errors);
  return 0;
}
