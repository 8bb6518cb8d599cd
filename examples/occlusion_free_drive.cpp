// clearroute example: the occlusion-free view (occlusion_free_view.h) embedded as a head unit
// would, against the installed package. It opens a tileset, reads the head unit's route (a GeoJSON
// LineString or a GPX track), matches it to the baked roads, drives it at 50 km/h and, every
// frame, updates the view, deforms the drawn tiles and the route, renders the terrain's depth with
// the CPU reference renderer and measures how much of the route ahead it hides (visibility.h).
//   occlusion_free_drive TILESET ROUTE_FILE [FPS=1]
// prints the frames, and the mean and worst fraction of the route visible 3 km ahead.
#include <clearroute/camera.h>
#include <clearroute/drive.h>
#include <clearroute/fetch.h>
#include <clearroute/occlusion_free_view.h>
#include <clearroute/render.h>
#include <clearroute/route_file.h>
#include <clearroute/route_match.h>
#include <clearroute/routing_graph.h>
#include <clearroute/tile_cache.h>
#include <clearroute/visibility.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

using namespace clearroute;

static int fail(const std::string& why) {
  std::fprintf(stderr, "occlusion_free_drive: %s\n", why.c_str());
  return 1;
}

int main(int argc, char** argv) {
  if (argc < 3) return fail("usage: occlusion_free_drive TILESET ROUTE_FILE [FPS]");
  const std::string tiles = argv[1];
  TileCacheOptions cache;
  cache.synchronous = true;  // every tile a frame asks for is there: a reproducible drive
  auto stream = TileStream::open(makeFetcher(tiles), cache);
  if (!stream.ok()) return fail(tiles + ": " + stream.errors.joinedErrors());
  const TilesetInfo& tileset = (*stream.value)->tileset();
  const auto graph = fetchRoutingGraph(tiles);
  if (!graph.ok()) return fail(graph.errors.joinedErrors());

  // The head unit's route: a polyline in WGS84, matched to the baked roads and their landmarks.
  const auto polyline = readRouteFile(argv[2]);
  if (!polyline.ok()) return fail(polyline.errors.joinedErrors());
  const auto matched = RouteMatcher(*graph.value, tilesetExtent(tileset)).match(*polyline.value, tileset.frame);
  if (!matched.ok()) return fail(matched.errors.joinedErrors());
  const Route& route = matched.value->route;
  DriveOptions drive;  // 50 km/h
  drive.framesPerSecond = argc > 3 ? std::atof(argv[3]) : 1;
  const auto frames = simulateDrive(route, drive);
  if (!frames.ok()) return fail(frames.errors.joinedErrors());

  OcclusionFreeViewOptions options;  // the paper's navigation camera and our defaults
  options.framesPerSecond = drive.framesPerSecond;
  auto created = OcclusionFreeView::create(options, route, tileset.viewDirections);
  if (!created.ok()) return fail(created.errors.joinedErrors());
  OcclusionFreeView& view = **created.value;

  FrameBuffers buffers;
  std::vector<std::vector<float>> deformed;
  double sum = 0, worst = 1;
  for (const DriveFrame& f : *frames.value) {
    const CameraView camera = *navigationCamera(options.camera, f.car, f.headingRad).value;
    // The tiles drawn (in view within 8 km), then those of the deformation's area.
    const FrameTiles wanted = frameTiles(tileset, camera, f.car, 8000, view.wantedRadiusM());
    const TileRequestResult got = (*stream.value)->acquire(wanted.tiles);
    ViewFrameInput input;
    input.timeS = f.timeS;
    input.carDistanceM = f.distanceM;
    input.speedMps = drive.speedKmh / 3.6;
    input.camera = camera;
    input.car = f.car;
    input.tiles = got.tiles;
    input.tilesComplete = got.missing.empty();
    const ViewUpdate update = view.update(input);

    // The CPU path: the drawn tiles' vertices and the route draped on them, deformed.
    std::vector<RenderMesh> meshes;
    deformed.resize(got.tiles.size());
    for (std::size_t k = 0; k < got.tiles.size(); ++k) {
      const TileMesh& tile = *got.tiles[k];
      const auto drawn = wanted.tiles.begin() + static_cast<std::ptrdiff_t>(wanted.drawn);
      if (std::find(wanted.tiles.begin(), drawn, tile.address) == drawn) continue;
      deformed[k] = tile.positions;
      if (update.deformation != nullptr) deformPositions(*update.deformation, tile.positions, deformed[k]);
      meshes.push_back({deformed[k], tile.normals, tile.texcoords, tile.indices});
    }
    Route draped = route;
    for (Enu& p : draped.points) p = view.deformDraped(p);
    renderTerrain(camera, meshes, buffers, ShadingOptions{});
    const VisibilityResult seen = measureRouteVisibility(camera, buffers, draped, f.distanceM);
    const double fraction = seen.samples > 0 ? seen.visibleFraction : 1.0;
    sum += fraction;
    worst = std::min(worst, fraction);
  }
  std::printf("frames %zu\nroute_visible_fraction_mean %.17g\nroute_visible_fraction_min %.17g\n",
              frames.value->size(), sum / static_cast<double>(frames.value->size()), worst);
  return 0;
}
