// Multilevel B-spline displacement field (mba.h) at the size of one navigation frame, one core.
//   Constraints: 2,000 points, 512 of them zeros on the domain boundary (Takahashi et al. 2006,
//     Sec. 6.2) and 1,488 scattered inside with a smooth displacement of a few tens of metres.
//   Lattice: 128 x 128 finest cells (129 x 129 knots, 131 x 131 control points) of 20 m, the
//     default 6 levels (coarsest 4 x 4 cells), affine trend on.
//   Grid: 257 x 257 samples at 10 m covering the domain (the terrain vertices of one tile).
//   FitAndGrid/C: fitMba + evaluateMbaGrid with C channels (1; 3 = dx, dy, dz), the
//     target is <= 1.5 ms; Fit/C and Grid/C alone. Counter median_ms over the iterations.
//   Churn/Cells/Reuse: one channel, 2,000 points on 128 x 128 cells and 100,000 points on 512 x 512
//     (10 m cells), fitted again and again by the allocating fitMba (Reuse 0: a new lattice and
//     scratch every call, what glibc's default malloc trims and page-faults back in) and by the
//     workspace overload (Reuse 1: OcclusionFreeView's way). Counters: median_ms and first_ms (the
//     process's first call: run each case in a fresh process, e.g.
//     --benchmark_filter='Churn/512/0$' three times, for the cold figure), minor page faults per
//     call (minflt), glibc's default malloc (no mallopt).
// Run: build/tests/bench_mba [--benchmark_min_time=2]
#include "deform/mba.h"

#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <vector>

using namespace clearroute;
using namespace clearroute::detail;  // the deformation's private steps (runtime/src/deform/)

namespace {

constexpr int kCells = 128;
constexpr double kSpacing = 20;
constexpr double kX0 = 12800, kY0 = -5120;  // multiples of the coarsest spacing (640 m)
constexpr int kGrid = 257;
constexpr int kPoints = 2000;

struct Problem {
  std::vector<MbaPoint> points;
  std::vector<double> values;  // 3 channels; channel 0 alone for the 1-channel runs
  std::vector<double> values1;
  Problem() {
    const double side = kCells * kSpacing;
    for (int k = 0; k < 128; ++k) {
      const double t = side * k / 128;
      for (const MbaPoint& p : {MbaPoint{kX0 + t, kY0}, MbaPoint{kX0 + side - t, kY0 + side}, MbaPoint{kX0, kY0 + side - t},
                                MbaPoint{kX0 + side, kY0 + t}}) {
        points.push_back(p);
        values.insert(values.end(), {0, 0, 0});
      }
    }
    std::uint64_t state = 12345;
    auto next = [&state] {  // a fixed LCG: the same points on every run
      state = state * 6364136223846793005ULL + 1442695040888963407ULL;
      return static_cast<double>(state >> 11) * 0x1.0p-53;
    };
    while (static_cast<int>(points.size()) < kPoints) {
      const double x = kX0 + side * (0.05 + 0.9 * next()), y = kY0 + side * (0.05 + 0.9 * next());
      const double u = (x - kX0) / side, v = (y - kY0) / side;
      const double bump = std::sin(3.14159 * u) * std::sin(3.14159 * v);
      points.push_back({x, y});
      values.insert(values.end(), {30 * bump * std::cos(5 * v), -20 * bump * std::sin(4 * u), 60 * bump * bump});
    }
    for (std::size_t p = 0; p < points.size(); ++p) values1.push_back(values[3 * p]);
  }
  std::span<const double> valuesFor(int channels) const {
    return channels == 1 ? std::span<const double>(values1) : std::span<const double>(values);
  }
};

const Problem& problem() {
  static const Problem p;
  return p;
}

const MbaGrid kGridSpec{kX0, kY0, kCells * kSpacing / (kGrid - 1), kCells * kSpacing / (kGrid - 1), kGrid, kGrid};

double medianMs(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void FitAndGrid(benchmark::State& state) {
  const int channels = static_cast<int>(state.range(0));
  const Problem& pr = problem();
  std::vector<double> out(static_cast<std::size_t>(kGrid) * kGrid * channels);
  std::vector<double> ms;
  double maxResidual = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto fit = fitMba(pr.points, pr.valuesFor(channels), channels, kX0, kY0, kSpacing, kCells, kCells);
    if (!fit.ok()) {
      state.SkipWithError(fit.errors.joinedErrors().c_str());
      return;
    }
    const ErrorList e = evaluateMbaGrid(fit.value->lattice, kGridSpec, out);
    benchmark::DoNotOptimize(out.data());
    ms.push_back(msSince(t0));
    if (e.hasErrors()) {
      state.SkipWithError(e.joinedErrors().c_str());
      return;
    }
    maxResidual = fit.value->stats.maxResidual;
  }
  state.counters["median_ms"] = medianMs(ms);
  state.counters["max_residual_m"] = maxResidual;
}
BENCHMARK(FitAndGrid)->Arg(1)->Arg(3)->Unit(benchmark::kMicrosecond);

void Fit(benchmark::State& state) {
  const int channels = static_cast<int>(state.range(0));
  const Problem& pr = problem();
  std::vector<double> ms;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto fit = fitMba(pr.points, pr.valuesFor(channels), channels, kX0, kY0, kSpacing, kCells, kCells);
    benchmark::DoNotOptimize(fit);
    ms.push_back(msSince(t0));
  }
  state.counters["median_ms"] = medianMs(ms);
}
BENCHMARK(Fit)->Arg(1)->Arg(3)->Unit(benchmark::kMicrosecond);

void Grid(benchmark::State& state) {
  const int channels = static_cast<int>(state.range(0));
  const Problem& pr = problem();
  const auto fit = fitMba(pr.points, pr.valuesFor(channels), channels, kX0, kY0, kSpacing, kCells, kCells);
  if (!fit.ok()) {
    state.SkipWithError(fit.errors.joinedErrors().c_str());
    return;
  }
  std::vector<double> out(static_cast<std::size_t>(kGrid) * kGrid * channels);
  std::vector<double> ms;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const ErrorList e = evaluateMbaGrid(fit.value->lattice, kGridSpec, out);
    benchmark::DoNotOptimize(out.data());
    ms.push_back(msSince(t0));
    benchmark::DoNotOptimize(e);
  }
  state.counters["median_ms"] = medianMs(ms);
}
BENCHMARK(Grid)->Arg(1)->Arg(3)->Unit(benchmark::kMicrosecond);

// Constraints for the churn cases: the boundary held at zero, the rest a smooth bump (fixed LCG).
struct ChurnProblem {
  int cells = 0;
  double spacing = 0;
  std::vector<MbaPoint> points;
  std::vector<double> values;
  ChurnProblem(int cellCount, int pointCount, double cellM) : cells(cellCount), spacing(cellM) {
    const double side = cells * spacing;
    std::uint64_t state = 987654321;
    auto next = [&state] {
      state = state * 6364136223846793005ULL + 1442695040888963407ULL;
      return static_cast<double>(state >> 11) * 0x1.0p-53;
    };
    const int boundary = std::max(64, pointCount / 16);
    for (int k = 0; k < boundary; ++k) {
      const double t = side * k / boundary;
      points.push_back({kX0 + t, kY0});
      values.push_back(0);
    }
    while (static_cast<int>(points.size()) < pointCount) {
      const double u = 0.02 + 0.96 * next(), v = 0.02 + 0.96 * next();
      points.push_back({kX0 + side * u, kY0 + side * v});
      values.push_back(40 * std::sin(3.14159 * u) * std::sin(3.14159 * v) * std::cos(4 * v));
    }
  }
};

long minorFaults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

void Churn(benchmark::State& state) {
  const int cells = static_cast<int>(state.range(0));
  const bool reuse = state.range(1) != 0;
  static const ChurnProblem small(128, 2000, 20), large(512, 100000, 10);
  const ChurnProblem& pr = cells == 128 ? small : large;
  MbaWorkspace workspace;
  MbaFit fit;
  std::vector<double> ms;
  const long faults0 = minorFaults();
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    if (reuse) {
      const ErrorList e =
          fitMba(pr.points, pr.values, 1, kX0, kY0, pr.spacing, pr.cells, pr.cells, MbaOptions{}, workspace, fit);
      benchmark::DoNotOptimize(fit.lattice.control.data());
      if (e.hasErrors()) {
        state.SkipWithError(e.joinedErrors().c_str());
        return;
      }
    } else {
      auto made = fitMba(pr.points, pr.values, 1, kX0, kY0, pr.spacing, pr.cells, pr.cells);
      benchmark::DoNotOptimize(made);
      if (!made.ok()) {
        state.SkipWithError(made.errors.joinedErrors().c_str());
        return;
      }
    }
    ms.push_back(msSince(t0));
  }
  state.counters["first_ms"] = ms.empty() ? 0 : ms.front();
  state.counters["median_ms"] = medianMs(ms);
  state.counters["minflt"] =
      ms.empty() ? 0 : static_cast<double>(minorFaults() - faults0) / static_cast<double>(ms.size());
}
BENCHMARK(Churn)->ArgNames({"cells", "reuse"})->Args({128, 0})->Args({128, 1})->Args({512, 0})->Args({512, 1})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
