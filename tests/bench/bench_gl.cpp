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
// Run: bench_gl [--tiles DIR] [--routes routes.json] [--start-m M] [--frames N] [--runs R]
//   DIR defaults to $CLEARROUTE_TEST_SCRATCH/andorra (the test fixture bake); without it the
//   benchmark says so and exits 0. Defaults: from 8000 m, 100 frames (10 s of driving), 3 runs.
#include <clearroute/gl_renderer.h>
#include <clearroute/statistics.h>

#include "test_gl_drive.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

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
};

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

}  // namespace

int main(int argc, char** argv) {
  Options o;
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
      std::printf("usage: bench_gl [--tiles DIR] [--routes routes.json] [--start-m M] [--frames N] [--runs R]\n");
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
  std::printf("bench_gl: route 1, %d frames from %.0f m, %d runs; wall time per frame\n", o.frames, o.startM, o.runs);
  for (const auto& [w, h] : {std::pair{640, 480}, std::pair{1280, 720}})
    if (benchResolution(o, w, h) != 0) return 1;
  return 0;
}
