// Benchmark: the GL renderer (gl_renderer.h) on a stretch of the real Andorra drive. Prints
// numbers; not a test. Runs unchanged on llvmpipe and on a GPU (it says which it got).
//   Route 1 of routes.json driven as clearroute-drive drives it (tests/runtime/test_gl_drive.h).
//   Every frame of the stretch gets a field: deformFrame on the 1 Hz keyframes (every 10th
//   frame), each frame drawing its keyframe's sampled field in its own view, so a new field is
//   packed and uploaded every frame as in a drive. Preparing all that is not timed.
//   Per resolution (640 x 480, 1280 x 720): a fresh renderer (context, shaders) and its first
//   frame (every tile uploaded), then warm runs over the stretch in four modes:
//     draw         deformed view, glFinish after each frame, nothing read back;
//     colour       + the colour read back (what writing PNG frames needs);
//     metrics      + colour and depth read back and measureRouteVisibility (the drive's path);
//     perspective  no field, draw mode: the shader's baseline;
//   and the CPU reference on the same frames (deformPositions, renderTerrain, drawLines, drawCar)
//   as the baseline of the whole. Per mode: the per-frame wall time, median over the frames of a
//   run, then the best and the median of those over the runs, and the process's CPU time per frame
//   (all threads). Host time on the field per frame (packDeformation + upload) from
//   GlRenderer::lastFrameTimings.
//
//   --host: the host's CPU cost per frame on the GL path instead, as a head unit pays it: this
//   thread's CPU time (CLOCK_THREAD_CPUTIME_ID) for OcclusionFreeView::update (keyframes when due,
//   the blend, the repair) and for the field's upload (packDeformation and the R32F texture, timed
//   as a draw of an empty scene with the field, nothing read back), with the GPU applying the field;
//   and, beside it, the route draped for the placed route line (deformDraped per route point in
//   the field), which the drive also does on the host. A view object drives kHostWarmFrames frames
//   before the measured ones (its keyframe window fills), then N frames are measured: per-frame
//   median, 90th percentile and the amortised mean (total over frames, keyframes included).
//   Measured in R fresh processes (this binary run again with --child: first use of the view,
//   the allocator and the caches) and R times in one warm process; best and median over runs.
// Run: bench_gl [--tiles DIR] [--routes routes.json] [--start-m M] [--frames N] [--runs R] [--host]
//   DIR defaults to $CLEARROUTE_TEST_SCRATCH/andorra (the test fixture bake); without it the
//   benchmark says so and exits 0. Defaults: from 8000 m, 100 frames (10 s of driving), 3 runs;
//   --host: 600 frames (a minute, 60 keyframes), 5 runs.
#include <clearroute/gl_renderer.h>
#include <clearroute/occlusion_free_view.h>
#include <clearroute/statistics.h>

#include "test_gl_drive.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

using namespace clearroute;

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

volatile int g_visibleSink = 0;  // keeps the metric's result alive

// CPU time of the whole process (every thread: llvmpipe rasterises on worker threads), ms. On a
// machine shared with other jobs the wall time includes waiting for a core; this does not.
double processCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

// Per-run medians of a mode: wall and process CPU time per frame.
struct Runs {
  std::vector<double> wall, cpu;
};

struct Options {
  std::string tiles = CLEARROUTE_TEST_SCRATCH "/andorra";
  std::string routes = CLEARROUTE_SHARED_DIR "/data/andorra/routes.json";
  double startM = 8000;
  int frames = 100, runs = 3;
  bool host = false, child = false;
};

// This thread's CPU time, ms: the host's own work, whatever the other threads and jobs do.
double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

void print(const char* what, Runs r) {
  std::sort(r.wall.begin(), r.wall.end());
  const double best = r.wall.front(), med = median(r.wall);
  std::printf("  %-46s wall median %7.2f ms (%6.1f fps), best run %7.2f ms (%6.1f fps); CPU %7.2f ms\n", what, med,
              1000 / med, best, 1000 / best, median(r.cpu));
}

int benchResolution(const Options& o, int width, int height) {
  const auto t0 = Clock::now();
  test::GlDrive d = test::loadGlDrive(o.tiles, o.routes, 0);
  if (!d.error.empty()) {
    std::printf("bench_gl: %s\n", d.error.c_str());
    return 1;
  }
  NavCameraOptions camera;
  camera.width = width;
  camera.height = height;
  const int every = static_cast<int>(std::lround(DriveOptions{}.framesPerSecond / d.deform.keyframeRateHz));
  std::size_t first = 0;
  while (first + 1 < d.frames.size() && d.frames[first].distanceM < o.startM) ++first;
  first -= first % static_cast<std::size_t>(every);  // start on a keyframe
  std::vector<test::GlDriveFrame> frames;
  SampledField keyField;
  for (std::size_t fi = first; fi < d.frames.size() && frames.size() < static_cast<std::size_t>(o.frames); ++fi) {
    const bool keyframe = (fi - first) % static_cast<std::size_t>(every) == 0;
    test::GlDriveFrame f = test::prepareGlDriveFrame(d, fi, camera, keyframe);
    if (keyframe && f.field) keyField = f.field->flattening;
    if (!keyframe) test::setField(d, f, keyField);
    frames.push_back(std::move(f));
  }
  if (!d.error.empty() || frames.empty()) {
    std::printf("bench_gl: %s\n", d.error.empty() ? "no frames" : d.error.c_str());
    return 1;
  }
  std::printf("\n%d x %d: %zu frames from %.0f m (prepared in %.1f s, not timed)\n", width, height, frames.size(),
              frames.front().drive.distanceM, msSince(t0) / 1000);

  // A fresh renderer, then its first frame with every tile's upload.
  auto t = Clock::now();
  auto made = GlRenderer::create();
  if (!made.ok()) {
    std::printf("bench_gl: no GL renderer: %s\n", made.errors.joinedErrors().c_str());
    return 1;
  }
  GlRenderer& gl = **made.value;
  const double createMs = msSince(t);
  FrameBuffers out;
  t = Clock::now();
  if (const ErrorList e = test::renderGlView(gl, d, frames[0], true, out); e.hasErrors()) {
    std::printf("bench_gl: %s\n", e.joinedErrors().c_str());
    return 1;
  }
  const double firstMs = msSince(t);
  const GlDeviceInfo& info = gl.device();
  std::printf("  GL: %s, %s (EGL %s, %s)\n", info.renderer.c_str(), info.version.c_str(), info.platform.c_str(),
              info.software ? "software" : "hardware");
  std::printf(
      "  fresh renderer: create %.1f ms (EGL display, context, shaders); first frame %.1f ms (mesh uploads "
      "%.1f ms)\n",
      createMs, firstMs, gl.lastFrameTimings().uploadMs);
  for (const auto& f : frames) (void)test::renderGlView(gl, d, f, true, out, {false, false});  // every tile uploaded

  enum class Mode { Draw, Colour, Metrics, Perspective };
  std::vector<double> fieldMs;
  auto run = [&](Mode mode) {
    Runs runs;
    for (int r = 0; r < o.runs; ++r) {
      std::vector<double> ms, cpuMs;
      for (const auto& f : frames) {
        const auto start = Clock::now();
        const double cpuStart = processCpuMs();
        const GlReadback readback{mode == Mode::Colour || mode == Mode::Metrics, mode == Mode::Metrics};
        (void)test::renderGlView(gl, d, f, mode != Mode::Perspective, out, readback);
        if (mode == Mode::Draw || mode == Mode::Perspective) gl.finish();
        if (mode == Mode::Metrics)
          g_visibleSink =
              measureRouteVisibility(f.camera, out, f.deformedRoute, f.drive.distanceM, d.visibility).visible;
        ms.push_back(msSince(start));
        cpuMs.push_back(processCpuMs() - cpuStart);
        if (mode == Mode::Draw) fieldMs.push_back(gl.lastFrameTimings().fieldMs);
      }
      runs.wall.push_back(median(ms));
      runs.cpu.push_back(median(cpuMs));
    }
    return runs;
  };
  print("GL deformed, draw (glFinish every frame)", run(Mode::Draw));
  print("GL deformed, draw + colour read back", run(Mode::Colour));
  print("GL deformed, draw + colour, depth + metric", run(Mode::Metrics));
  print("GL perspective (no field), draw", run(Mode::Perspective));
  std::sort(fieldMs.begin(), fieldMs.end());
  std::printf(
      "  host time on the field per frame (packDeformation + %d x %d R32F upload): median %.3f ms, p90 %.3f ms\n",
      frames[0].field->flattening.nx, frames[0].field->flattening.ny, median(fieldMs),
      fieldMs[std::min(fieldMs.size() - 1, fieldMs.size() * 9 / 10)]);

  Runs cpu;
  std::vector<std::vector<float>> xyz;
  for (int r = 0; r < o.runs; ++r) {
    std::vector<double> ms, cpuMs;
    for (const auto& f : frames) {
      const auto start = Clock::now();
      const double cpuStart = processCpuMs();
      g_visibleSink = test::renderCpuView(d, f, true, out, xyz).visible;
      ms.push_back(msSince(start));
      cpuMs.push_back(processCpuMs() - cpuStart);
    }
    cpu.wall.push_back(median(ms));
    cpu.cpu.push_back(median(cpuMs));
  }
  print("CPU reference: deformPositions + render + metric", cpu);
  return 0;
}

// --host: frames driven before the measured ones, so the view's keyframe window is full.
constexpr int kHostWarmFrames = 60;

// What one pass over the stretch cost per frame, thread CPU ms.
struct HostPass {
  std::vector<double> update, upload, drape;
  double firstUpdate = 0;  // the view's first update: its whole window of keyframes at once
  int keyframes = 0, errors = 0;
};

double p90(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[std::min(v.size() - 1, v.size() * 9 / 10)];
}

// One pass: a new OcclusionFreeView driven from kHostWarmFrames frames before the stretch.
HostPass hostPass(test::GlDrive& d, GlRenderer& gl, std::size_t first, int frames) {
  HostPass pass;
  OcclusionFreeViewOptions vo;
  vo.deform = d.deform;
  vo.framesPerSecond = DriveOptions{}.framesPerSecond;
  auto made = OcclusionFreeView::create(vo, d.route, d.stream->tileset().viewDirections);
  if (!made.ok()) {
    ++pass.errors;
    return pass;
  }
  OcclusionFreeView& view = **made.value;
  const TilesetInfo& tileset = d.stream->tileset();
  Route placed = d.route;
  FrameBuffers none;
  GlScene empty;
  empty.drawCar = false;
  const std::size_t start = first >= kHostWarmFrames ? first - kHostWarmFrames : 0;
  for (std::size_t fi = start; fi < first + static_cast<std::size_t>(frames) && fi < d.frames.size(); ++fi) {
    const DriveFrame& f = d.frames[fi];
    const CameraView camera = *navigationCamera(NavCameraOptions{}, f.car, f.headingRad).value;
    const FrameTiles wanted = frameTiles(tileset, camera, f.car, test::kGlDriveViewRadiusM, view.wantedRadiusM());
    const TileRequestResult got = d.stream->acquire(wanted.tiles);
    ViewFrameInput in;
    in.timeS = f.timeS;
    in.carDistanceM = f.distanceM;
    in.speedMps = DriveOptions{}.speedKmh / 3.6;
    in.camera = camera;
    in.car = f.car;
    in.tiles = got.tiles;
    in.tilesComplete = got.missing.empty();

    const double c0 = threadCpuMs();
    const ViewUpdate u = view.update(in);
    const double c1 = threadCpuMs();
    pass.errors += static_cast<int>(u.errors.errors.size());
    if (fi == start) pass.firstUpdate = c1 - c0;
    // The field's upload: an empty scene, the field packed and uploaded, nothing read back.
    const double c2 = threadCpuMs();
    if (const ErrorList e = gl.draw(camera, empty, d.shading, u.deformation, none, {false, false}); e.hasErrors())
      ++pass.errors;
    const double c3 = threadCpuMs();
    gl.finish();  // the GPU's work is not the host's
    const double c4 = threadCpuMs();
    if (u.deformation != nullptr)
      for (std::size_t k = 0; k < placed.points.size(); ++k) placed.points[k] = view.deformDraped(d.route.points[k]);
    const double c5 = threadCpuMs();
    if (fi < first) continue;
    pass.update.push_back(c1 - c0);
    pass.upload.push_back(c3 - c2);
    pass.drape.push_back(c5 - c4);
    pass.keyframes += u.keyframesMade;
  }
  return pass;
}

// The per-pass figures as one line ("host ..."), parsed back from the fresh processes.
struct HostFigures {
  double updateMean = 0, updateMedian = 0, updateP90 = 0, uploadMean = 0, uploadMedian = 0, drapeMean = 0,
         firstUpdate = 0;
  int keyframes = 0, frames = 0;
  double totalMean = 0;  // update + upload, amortised
};

HostFigures figuresOf(const HostPass& p) {
  HostFigures f{mean(p.update), median(p.update), p90(p.update),
                mean(p.upload), median(p.upload), mean(p.drape),
                p.firstUpdate,  p.keyframes,      static_cast<int>(p.update.size())};
  f.totalMean = f.updateMean + f.uploadMean;
  return f;
}

void printFigures(const char* label, std::vector<HostFigures> runs) {
  auto column = [&](double HostFigures::*field) {
    std::vector<double> v;
    for (const HostFigures& r : runs) v.push_back(r.*field);
    std::sort(v.begin(), v.end());
    return std::pair{v.front(), median(v)};
  };
  auto show = [&](const char* what, double HostFigures::*field) {
    const auto [best, med] = column(field);
    std::printf("    %-52s best %.3f, median %.3f ms\n", what, best, med);
  };
  std::printf("  %s (%zu runs, %d frames each, %d keyframes among them):\n", label, runs.size(), runs[0].frames,
              runs[0].keyframes);
  show("update + field upload, amortised (mean per frame)", &HostFigures::totalMean);
  show("  OcclusionFreeView::update, amortised", &HostFigures::updateMean);
  show("  OcclusionFreeView::update, median frame", &HostFigures::updateMedian);
  show("  OcclusionFreeView::update, 90th percentile frame", &HostFigures::updateP90);
  show("  field upload (packDeformation + R32F), amortised", &HostFigures::uploadMean);
  show("  field upload, median frame", &HostFigures::uploadMedian);
  show("route draped for its line (deformDraped), amortised", &HostFigures::drapeMean);
  show("the view's first update (its window of keyframes)", &HostFigures::firstUpdate);
}

int benchHost(const Options& o, const char* self) {
  test::GlDrive d = test::loadGlDrive(o.tiles, o.routes, 0);
  if (!d.error.empty()) {
    std::printf("bench_gl: %s\n", d.error.c_str());
    return 1;
  }
  std::size_t first = 0;
  while (first + 1 < d.frames.size() && d.frames[first].distanceM < o.startM) ++first;
  auto made = GlRenderer::create();
  if (!made.ok()) {
    std::printf("bench_gl: no GL renderer: %s\n", made.errors.joinedErrors().c_str());
    return 1;
  }
  GlRenderer& gl = **made.value;
  if (o.child) {  // one fresh pass, one line for the parent
    const HostPass pass = hostPass(d, gl, first, o.frames);
    const HostFigures f = figuresOf(pass);
    std::printf("host %.6f %.6f %.6f %.6f %.6f %.6f %.6f %d %d %d\n", f.updateMean, f.updateMedian, f.updateP90,
                f.uploadMean, f.uploadMedian, f.drapeMean, f.firstUpdate, f.keyframes, f.frames, pass.errors);
    return pass.errors == 0 ? 0 : 1;
  }
  std::printf(
      "bench_gl --host: route 1, %d frames from %.0f m at 10 fps after %d warm-up frames; GL: %s, %s; "
      "this thread's CPU time\n",
      o.frames, o.startM, kHostWarmFrames, gl.device().renderer.c_str(), gl.device().version.c_str());
  std::vector<HostFigures> fresh, warm;
  for (int r = 0; r < o.runs; ++r) {
    const std::string frames = std::to_string(o.frames), start = std::to_string(o.startM);
    const char* argv[] = {self,          "--host",         "--child",  "--tiles",      o.tiles.c_str(),
                          "--routes",    o.routes.c_str(), "--frames", frames.c_str(), "--start-m",
                          start.c_str(), nullptr};
    int pipeFd[2];
    if (pipe(pipeFd) != 0) return 1;
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, pipeFd[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, pipeFd[0]);
    pid_t pid = 0;
    const int spawned = posix_spawn(&pid, self, &actions, nullptr, const_cast<char* const*>(argv), environ);
    posix_spawn_file_actions_destroy(&actions);
    close(pipeFd[1]);
    std::string text;
    char buffer[512];
    for (ssize_t n; spawned == 0 && (n = read(pipeFd[0], buffer, sizeof buffer)) > 0;)
      text.append(buffer, static_cast<std::size_t>(n));
    close(pipeFd[0]);
    int status = 1;
    if (spawned == 0) waitpid(pid, &status, 0);
    HostFigures f;
    int errors = 0;
    if (spawned != 0 || status != 0 ||
        std::sscanf(text.c_str(), "host %lf %lf %lf %lf %lf %lf %lf %d %d %d", &f.updateMean, &f.updateMedian,
                    &f.updateP90, &f.uploadMean, &f.uploadMedian, &f.drapeMean, &f.firstUpdate, &f.keyframes, &f.frames,
                    &errors) != 10) {
      std::printf("bench_gl: the fresh process failed: %s\n", text.c_str());
      return 1;
    }
    f.totalMean = f.updateMean + f.uploadMean;
    fresh.push_back(f);
  }
  for (int r = 0; r < o.runs; ++r) warm.push_back(figuresOf(hostPass(d, gl, first, o.frames)));
  printFigures("fresh process (a new process per run)", fresh);
  printFigures("warm loop (one process, a new view per run)", warm);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  std::vector<char*> args(argv, argv + argc);
  for (const char* flag : {"--host", "--child"}) {
    const auto it = std::find_if(args.begin(), args.end(), [&](const char* a) { return std::strcmp(a, flag) == 0; });
    if (it == args.end()) continue;
    (std::strcmp(flag, "--host") == 0 ? o.host : o.child) = true;
    args.erase(it);
  }
  if (o.host) o.frames = 600, o.runs = 5;
  argc = static_cast<int>(args.size());
  argv = args.data();
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--tiles") == 0)
      o.tiles = argv[i + 1];
    else if (std::strcmp(argv[i], "--routes") == 0)
      o.routes = argv[i + 1];
    else if (std::strcmp(argv[i], "--start-m") == 0)
      o.startM = std::atof(argv[i + 1]);
    else if (std::strcmp(argv[i], "--frames") == 0)
      o.frames = std::max(1, std::atoi(argv[i + 1]));
    else if (std::strcmp(argv[i], "--runs") == 0)
      o.runs = std::max(1, std::atoi(argv[i + 1]));
    else {
      std::printf(
          "usage: bench_gl [--tiles DIR] [--routes routes.json] [--start-m M] [--frames N] [--runs R] [--host]\n");
      return 2;
    }
  }
  if (argc % 2 == 0) {
    std::printf("usage: bench_gl [--tiles DIR] [--routes routes.json] [--start-m M] [--frames N] [--runs R]\n");
    return 2;
  }
  if (!std::filesystem::exists(o.tiles + "/tileset.json") || !std::filesystem::exists(o.routes)) {
    std::printf("bench_gl: skipped: %s/tileset.json or %s is missing (bake Andorra there, or pass --tiles, --routes)\n",
                o.tiles.c_str(), o.routes.c_str());
    return 0;
  }
  if (o.host) return benchHost(o, "/proc/self/exe");
  std::printf("bench_gl: route 1, %d frames from %.0f m, %d runs; wall time per frame\n", o.frames, o.startM, o.runs);
  for (const auto& [w, h] : {std::pair{640, 480}, std::pair{1280, 720}})
    if (benchResolution(o, w, h) != 0) return 1;
  return 0;
}
