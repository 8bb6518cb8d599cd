// The C++ API's answers for the drive test_c_api.c runs through the C API (clearroute.h): the
// same tileset, route file and defaults, TileStream + RouteMatcher + OcclusionFreeView called as
// a C++ head unit would. Writes, per frame, the camera and the car, the field, the drawn and the
// deformation's tiles deformed (deformPositions) and route points draped (deformDraped), all as
// raw native-endian numbers for the C test to compare bit for bit.
//   c_api_reference TILESET ROUTE_FILE OUT.bin
#include <clearroute/camera.h>
#include <clearroute/drive.h>
#include <clearroute/fetch.h>
#include <clearroute/occlusion_free_view.h>
#include <clearroute/route_file.h>
#include <clearroute/route_match.h>
#include <clearroute/routing_graph.h>
#include <clearroute/tile_cache.h>

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

using namespace clearroute;

namespace {

// The drive: 2 s at 10 frames per second and 50 km/h from 8 km along the route (a stretch where
// the perspective view hides part of Andorra route 1), the deformed tiles every kTileEvery frames.
constexpr double kFps = 10, kSpeedMps = 50 / 3.6, kStartM = 8000;
constexpr std::uint64_t kFrames = 20, kTileEvery = 5, kDrapedPoints = 301;  // every 10 m, 3 km ahead
// cr_view_options' defaults (clearroute.h), which the C test uses.
constexpr double kDrawRadiusM = 8000, kPrefetchAheadM = 3000, kPrefetchRadiusM = 2000;

int fail(const std::string& why) {
  std::fprintf(stderr, "c_api_reference: %s\n", why.c_str());
  return 1;
}

template <typename T>
void put(std::FILE* f, const T* v, std::size_t n) {
  std::fwrite(v, sizeof(T), n, f);
}
template <typename T>
void put(std::FILE* f, T v) {
  put(f, &v, 1);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) return fail("usage: c_api_reference TILESET ROUTE_FILE OUT.bin");
  const std::string tiles = argv[1];
  TileCacheOptions cache;
  cache.synchronous = true;
  auto stream = TileStream::open(makeFetcher(tiles), cache);
  if (!stream.ok()) return fail(stream.errors.joinedErrors());
  TileStream& s = **stream.value;
  const TilesetInfo& tileset = s.tileset();
  const auto graph = fetchRoutingGraph(tiles);
  if (!graph.ok()) return fail(graph.errors.joinedErrors());
  const auto polyline = readRouteFile(argv[2]);
  if (!polyline.ok()) return fail(polyline.errors.joinedErrors());
  const auto matched = RouteMatcher(*graph.value, tilesetExtent(tileset)).match(*polyline.value, tileset.frame);
  if (!matched.ok()) return fail(matched.errors.joinedErrors());
  const Route& route = matched.value->route;
  OcclusionFreeViewOptions options;
  options.framesPerSecond = kFps;
  auto created = OcclusionFreeView::create(options, route, tileset.viewDirections);
  if (!created.ok()) return fail(created.errors.joinedErrors());
  OcclusionFreeView& view = **created.value;

  std::FILE* out = std::fopen(argv[3], "wb");
  if (out == nullptr) return fail(std::string(argv[3]) + ": cannot write");
  put(out, "CRCAPI1", 8);
  put(out, kFps), put(out, kSpeedMps), put(out, kStartM);
  put(out, kFrames), put(out, kTileEvery), put(out, kDrapedPoints);
  put(out, static_cast<std::uint64_t>(polyline.value->size()));
  for (const Geodetic& g : *polyline.value) put(out, g.lonDeg), put(out, g.latDeg), put(out, g.heightM);
  put(out, route.lengthM);

  std::vector<float> deformed;
  for (std::uint64_t i = 0; i < kFrames; ++i) {
    const double t = static_cast<double>(i) / kFps, d = kStartM + kSpeedMps * t;
    const Enu car = pointAtDistance(route, d);
    const CameraView camera = *navigationCameraOnRoute(options.camera, route, d).value;
    const FrameTiles wanted = frameTiles(tileset, camera, car, kDrawRadiusM, view.wantedRadiusM());
    const auto ahead = routeSlice(route, d, d + kPrefetchAheadM);
    if (!ahead.empty()) s.prefetch(tilesAlong(tileset, ahead, kPrefetchRadiusM));
    const TileRequestResult got = s.acquire(wanted.tiles);
    ViewFrameInput input;
    input.timeS = t;
    input.carDistanceM = d;
    input.speedMps = kSpeedMps;
    input.camera = camera;
    input.car = car;
    input.tiles = got.tiles;
    input.tilesComplete = got.missing.empty();
    const ViewUpdate update = view.update(input);
    if (update.errors.hasErrors()) return fail(update.errors.joinedErrors());

    put(out, camera.view.data(), 16), put(out, camera.projection.data(), 16), put(out, camera.eye.data(), 3);
    put(out, static_cast<std::int32_t>(camera.width)), put(out, static_cast<std::int32_t>(camera.height));
    put(out, camera.fovyDeg);
    put(out, car.e), put(out, car.n), put(out, car.u);
    const ViewDeformation* field = update.deformation;
    put(out, static_cast<std::int32_t>(field != nullptr));
    if (field != nullptr) {
      const SampledField& f = field->flattening;
      put(out, static_cast<std::int32_t>(f.nx)), put(out, static_cast<std::int32_t>(f.ny));
      put(out, f.x0), put(out, f.y0), put(out, f.step), put(out, field->planeHeightM);
      put(out, f.v.data(), f.v.size());
    }
    put(out, static_cast<std::uint64_t>(got.tiles.size()));
    for (const auto& tile : got.tiles) {
      put(out, static_cast<std::int32_t>(tile->address.x)), put(out, static_cast<std::int32_t>(tile->address.y));
      put(out, static_cast<std::uint64_t>(tile->vertexCount()));
    }
    if (i % kTileEvery == 0)
      for (const auto& tile : got.tiles) {
        deformed = tile->positions;
        if (field != nullptr) deformPositions(*field, tile->positions, deformed);
        put(out, deformed.data(), deformed.size());
      }
    for (std::uint64_t k = 0; k < kDrapedPoints; ++k) {
      const Enu p = view.deformDraped(pointAtDistance(route, d + 10.0 * static_cast<double>(k)));
      put(out, p.e), put(out, p.n), put(out, p.u);
    }
  }
  return std::fclose(out) == 0 ? 0 : fail(std::string(argv[3]) + ": write failed");
}
