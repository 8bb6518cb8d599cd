// Benchmark: route matching (route_match.h) on the Andorra bake. Prints numbers; not a test.
//   bench_route_match [BAKE_DIR] [--tolerance M] [--sigma M] [--beta M] [--uturn M] [benchmark flags]
//   BAKE_DIR: default the Andorra fixture bake, $CLEARROUTE_TEST_SCRATCH/andorra; routes 1 to 4
//   of routes.json (node ids, through findRoute) give the polylines. Skipped with a message when
//   the bake or routes.json is missing.
//   First, in this fresh process: the first index build and the first match of route 1 (WGS84),
//   wall clock and CPU. Then a noise sweep: each route simplified to 5 m (Douglas-Peucker, as a
//   head unit hands it over), resampled every 25 m and moved by up to A metres east and north
//   (5 seeds per A): how many come back as exactly the node route, with its edges, and the
//   stretches left unmatched, with the default MatchOptions or those given. Then warm loops: BuildIndex (RouteMatcher
//   over the whole graph), MatchEnu/N and MatchWgs84/N (route N's points as a polyline, ENU or WGS84 with heights).
#include <clearroute/route.h>
#include <clearroute/route_match.h>
#include <clearroute/routing_graph.h>
#include <clearroute/tileset.h>

#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>
#include "route_polylines.h"

namespace {

using namespace clearroute;

std::string g_dir = CLEARROUTE_TEST_SCRATCH "/andorra";
TilesetInfo g_tileset;
RoutingGraph g_graph;
std::vector<Route> g_routes;
std::vector<std::vector<Geodetic>> g_wgs84;

std::string readText(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

bool load(std::string& why) {
  const std::filesystem::path dir = g_dir;
  const std::string routes = CLEARROUTE_SHARED_DIR "/data/andorra/routes.json";
  if (!std::filesystem::exists(dir / "routing_graph.bin") || !std::filesystem::exists(routes)) {
    why = "no bake at " + g_dir + " or no " + routes;
    return false;
  }
  auto ts = parseTileset(readText(dir / "tileset.json"));
  const std::string bytes = readText(dir / "routing_graph.bin");
  auto g = parseRoutingGraph(std::span(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()));
  if (!ts.ok() || !g.ok()) {
    why = "cannot read the bake: " + ts.errors.joinedErrors() + g.errors.joinedErrors();
    return false;
  }
  g_tileset = *ts.value;
  g_graph = *g.value;
  const nlohmann::json doc = nlohmann::json::parse(readText(routes));
  for (const auto& r : doc["routes"]) {
    auto route = findRoute(g_graph, r["start"]["node"].get<std::int64_t>(), r["end"]["node"].get<std::int64_t>());
    if (!route.ok()) {
      why = route.errors.joinedErrors();
      return false;
    }
    g_routes.push_back(*route.value);
    g_wgs84.emplace_back();
    for (const Enu& p : route.value->points) g_wgs84.back().push_back(g_tileset.frame.toGeodetic(p));
  }
  return true;
}

void BuildIndex(benchmark::State& state) {
  const EnuRect extent = tilesetExtent(g_tileset);
  for (auto _ : state) {
    RouteMatcher m(g_graph, extent);
    benchmark::DoNotOptimize(m);
  }
  state.counters["edges"] = static_cast<double>(g_graph.edges.size());
  state.counters["points"] = static_cast<double>(g_graph.points.size());
}
BENCHMARK(BuildIndex)->Unit(benchmark::kMillisecond);

void MatchEnu(benchmark::State& state) {
  const Route& route = g_routes.at(static_cast<std::size_t>(state.range(0)) - 1);
  const RouteMatcher m(g_graph, tilesetExtent(g_tileset));
  for (auto _ : state) {
    auto r = m.match(route.points);
    if (!r.ok()) state.SkipWithError(r.errors.joinedErrors().c_str());
    benchmark::DoNotOptimize(r);
  }
  state.counters["km"] = route.lengthM / 1000;
  state.counters["points"] = static_cast<double>(route.points.size());
}
BENCHMARK(MatchEnu)->DenseRange(1, 4)->Unit(benchmark::kMillisecond);

void MatchWgs84(benchmark::State& state) {
  const std::size_t k = static_cast<std::size_t>(state.range(0)) - 1;
  const RouteMatcher m(g_graph, tilesetExtent(g_tileset));
  for (auto _ : state) {
    auto r = m.match(g_wgs84.at(k), g_tileset.frame);
    if (!r.ok()) state.SkipWithError(r.errors.joinedErrors().c_str());
    benchmark::DoNotOptimize(r);
  }
  state.counters["km"] = g_routes[k].lengthM / 1000;
}
BENCHMARK(MatchWgs84)->DenseRange(1, 4)->Unit(benchmark::kMillisecond);

void noiseSweep(const RouteMatcher& m, const MatchOptions& o) {
  std::printf(
      "noise sweep (routes 1-4 simplified to 5 m, resampled every 25 m, 5 seeds each; tolerance %.0f m, "
      "sigma %.1f m, beta %.1f m, U-turn %.0f m):\n",
      o.toleranceM, o.noiseSigmaM, o.lengthBetaM, o.uTurnPenaltyM);
  std::printf("  A (m)  exact  same edges  unmatched stretches  unmatched km\n");
  for (const double amplitude : {0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 15.0, 20.0}) {
    int runs = 0, exact = 0, sameEdges = 0, stretches = 0;
    double unmatchedM = 0;
    for (const Route& route : g_routes) {
      const std::vector<Enu> simple = test::simplifiedPolyline(route.points, 5);
      for (std::uint64_t seed = 1; seed <= 5; ++seed) {
        auto r = m.match(test::jitteredPolyline(simple, amplitude, 25, seed), o);
        ++runs;
        if (!r.ok()) continue;
        const Route& got = r.value->route;
        sameEdges += got.edges == route.edges;
        exact += got.edges == route.edges && got.pointIds == route.pointIds && got.lengthM == route.lengthM;
        stretches += static_cast<int>(r.value->unmatched.size());
        for (const auto& u : r.value->unmatched) unmatchedM += u.lengthM;
      }
    }
    std::printf("  %5.0f  %2d/%2d  %5d/%2d  %19d  %12.3f\n", amplitude, exact, runs, sameEdges, runs, stretches,
                unmatchedM / 1000);
  }
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  MatchOptions sweep;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    double* target = a == "--tolerance" ? &sweep.toleranceM
                     : a == "--sigma"   ? &sweep.noiseSigmaM
                     : a == "--beta"    ? &sweep.lengthBetaM
                     : a == "--uturn"   ? &sweep.uTurnPenaltyM
                                        : nullptr;
    if (target != nullptr && k + 1 < argc) {
      *target = std::atof(argv[++k]);
    } else {
      g_dir = a;
    }
  }
  std::string why;
  if (!load(why)) {
    std::printf("bench_route_match: skipped: %s\n", why.c_str());
    return 0;
  }
  // The first calls in this fresh process, then a second match: what a head unit pays once per
  // route, and what of it is the first touch of the workspaces' memory (minor page faults).
  using Clock = std::chrono::steady_clock;
  auto cpuMs = [] { return 1000.0 * static_cast<double>(std::clock()) / CLOCKS_PER_SEC; };
  auto faults = [] {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_minflt;
  };
  const auto t0 = Clock::now();
  const double c0 = cpuMs();
  const auto matcher = std::make_unique<RouteMatcher>(g_graph, tilesetExtent(g_tileset));
  const auto t1 = Clock::now();
  const double c1 = cpuMs();
  const long f1 = faults();
  auto first = matcher->match(g_wgs84.at(0), g_tileset.frame);
  const auto t2 = Clock::now();
  const double c2 = cpuMs();
  const long f2 = faults();
  auto second = matcher->match(g_wgs84.at(0), g_tileset.frame);
  const double c3 = cpuMs();
  const long f3 = faults();
  if (!first.ok() || !second.ok())
    std::printf("bench_route_match: route 1 did not match: %s\n", first.errors.joinedErrors().c_str());
  std::printf(
      "fresh process: first index build %.2f ms (CPU %.2f ms), first match of route 1 (WGS84, %zu points, "
      "%.2f km) %.2f ms (CPU %.2f ms, %ld minor page faults), second match CPU %.2f ms (%ld faults)\n",
      std::chrono::duration<double, std::milli>(t1 - t0).count(), c1 - c0, g_wgs84[0].size(),
      g_routes[0].lengthM / 1000, std::chrono::duration<double, std::milli>(t2 - t1).count(), c2 - c1, f2 - f1, c3 - c2,
      f3 - f2);
  noiseSweep(*matcher, sweep);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
