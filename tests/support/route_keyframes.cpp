// Test support: real keyframes' arrangement inputs (route_keyframes.h). The drive's keyframe
// schedule and tile choice follow runDrive in runtime/tools/drive_tool.cpp.
#include "route_keyframes.h"

#include <clearroute/camera.h>
#include <clearroute/drive.h>
#include <clearroute/fetch.h>
#include "deform/select_landmarks.h"
#include <clearroute/render.h>
#include <clearroute/route.h>
#include <clearroute/routing_graph.h>
#include <clearroute/tile_cache.h>

#include "drive_tool.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <vector>

namespace clearroute::test {

std::filesystem::path andorraBakeDir() {
  const char* d = std::getenv("CLEARROUTE_ANDORRA_OUT");
  return d ? std::filesystem::path(d) : std::filesystem::path(CLEARROUTE_TEST_SCRATCH) / "andorra";
}

std::string forEachRouteKeyframe(const std::filesystem::path& tiles, const std::filesystem::path& routesJson,
                                 int routeIndex, int stride, const std::function<void(const RouteKeyframe&)>& visit) {
  const tools::DriveToolOptions o;  // clearroute-drive's defaults
  std::ifstream routesFile(routesJson);
  const nlohmann::json routes = nlohmann::json::parse(routesFile, nullptr, false);
  if (routes.is_discarded() || !routes.contains("routes") || routeIndex < 0 ||
      routeIndex >= static_cast<int>(routes["routes"].size())) {
    return routesJson.string() + ": no route " + std::to_string(routeIndex);
  }
  const nlohmann::json& r = routes["routes"][static_cast<std::size_t>(routeIndex)];
  const std::int64_t fromNode = r["start"]["node"].get<std::int64_t>(), toNode = r["end"]["node"].get<std::int64_t>();

  TileCacheOptions cache;
  cache.synchronous = true;
  cache.budgetBytes = std::size_t{1} << 30;  // keep every tile of the drive decoded
  auto opened = TileStream::open(makeFetcher(tiles.string()), cache);
  if (!opened.ok()) return tiles.string() + ": " + opened.errors.joinedErrors();
  TileStream& stream = **opened.value;
  const TilesetInfo& tileset = stream.tileset();
  const auto graph = fetchRoutingGraph(tiles.string());
  if (!graph.ok()) return graph.errors.joinedErrors();
  const auto route = findRoute(*graph.value, fromNode, toNode);
  if (!route.ok()) return route.errors.joinedErrors();
  const auto drive = simulateDrive(*route.value, o.drive);
  if (!drive.ok()) return drive.errors.joinedErrors();
  const std::vector<DriveFrame>& frames = *drive.value;

  const int every = std::max(1, static_cast<int>(std::lround(o.drive.framesPerSecond / o.deform.keyframeRateHz)));
  const int m = o.deform.temporalM;
  const int frameCount = static_cast<int>(frames.size());
  for (int k = 0; k * every < frameCount; k += std::max(1, stride)) {
    // runDrive deforms keyframe k at frame (k - M - 1) * every (the first M + 2 at frame 0), with
    // the tiles that frame acquires: those in view within viewRadiusM, then the rest within the
    // deformation radius.
    const DriveFrame& shown = frames[static_cast<std::size_t>(std::max(0, k - m - 1) * every)];
    auto shownCamera = navigationCamera(o.camera, shown.car, shown.headingRad);
    if (!shownCamera.ok()) return shownCamera.errors.joinedErrors();
    const TileRequestResult got = stream.acquire(
        frameTiles(tileset, *shownCamera.value, shown.car, o.viewRadiusM, o.deform.selection.region.radiusM).tiles);
    if (!got.missing.empty()) return "tiles missing from the bake: " + got.errors.joinedErrors();
    std::vector<const TileMesh*> all;
    for (const auto& tile : got.tiles) all.push_back(tile.get());

    RouteKeyframe key;
    key.keyframe = k;
    key.frame = k * every;
    const DriveFrame& f = frames[static_cast<std::size_t>(key.frame)];
    auto camera = navigationCamera(o.camera, f.car, f.headingRad);
    if (!camera.ok()) return camera.errors.joinedErrors();
    const detail::SelectedLandmarks sel = detail::selectLandmarks(o.deform.selection, *camera.value, f.car, all, tileset.viewDirections,
                                                  *route.value, f.distanceM);
    key.input = detail::arrangementInput(*camera.value, f.car, sel);
    visit(key);
  }
  return "";
}

}  // namespace clearroute::test
