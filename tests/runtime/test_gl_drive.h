// The Andorra drive as the GL renderer's real-data test (test_gl_andorra.cpp) and benchmark
// (bench/bench_gl.cpp) use it: one route of routes.json driven as clearroute-drive drives it
// (TileStream loading synchronously, routing_graph.bin, findRoute, simulateDrive at 50 km/h and
// 10 frames/s, the navigation camera, tiles within 8 km and in view), a frame's field made by
// deformFrame for the frame's own camera and combined as the drive combines its blended field
// (sampleField, the floor's maximum, clampFlattening), and one view of a frame drawn by either
// renderer from the same scene: the CPU reference with deformPositions / deformPoint, the GL
// renderer with the original scene and the field.
// Header-only: shared by two executables, one of them without gtest.
#pragma once

#include <clearroute/camera.h>
#include <clearroute/deform.h>
#include <clearroute/drive.h>
#include <clearroute/fetch.h>
#include <clearroute/gl_renderer.h>
#include <clearroute/render.h>
#include <clearroute/route.h>
#include <clearroute/routing_graph.h>
#include <clearroute/tile_cache.h>
#include <clearroute/visibility.h>

#include "deform/deform_frame.h"
#include "drive_gl.h"
#include "drive_scene.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace clearroute::test {

using namespace clearroute::detail;  // deformFrame and the field's sampling (runtime/src/deform/)

inline constexpr double kGlDriveViewRadiusM = 8000;      // clearroute-drive's DriveToolOptions::viewRadiusM
inline constexpr double kGlDriveHeightRasterStepM = 25;  // clearroute-drive's rasters for the visibility floor

struct GlDrive {
  std::string error;  // non-empty: the drive could not be loaded
  std::unique_ptr<TileStream> stream;
  Route route;
  std::vector<DriveFrame> frames;
  std::map<std::pair<int, int>, Image> textures;
  std::map<std::pair<int, int>, HeightRaster> heights;
  DeformOptions deform;
  ShadingOptions shading;
  VisibilityOptions visibility;
};

/// Loads route `routeIndex` (0-based) of routes.json over the bake in `tiles`.
inline GlDrive loadGlDrive(const std::filesystem::path& tiles, const std::filesystem::path& routesJson,
                           int routeIndex) {
  GlDrive d;
  d.shading.ambient = 0.65;  // clearroute-drive's
  auto fail = [&](std::string message) {
    d.error = std::move(message);
    return std::move(d);
  };
  std::ifstream in(routesJson);
  std::stringstream text;
  text << in.rdbuf();
  const auto routes = nlohmann::json::parse(text.str(), nullptr, false);
  if (routes.is_discarded() || !routes.contains("routes") ||
      routes["routes"].size() <= static_cast<std::size_t>(routeIndex))
    return fail(routesJson.string() + ": no route " + std::to_string(routeIndex + 1));
  const auto& r = routes["routes"][static_cast<std::size_t>(routeIndex)];
  TileCacheOptions cache;
  cache.synchronous = true;
  cache.budgetBytes = std::size_t{1} << 30;
  auto opened = TileStream::open(makeFetcher(tiles.string()), cache);
  if (!opened.ok()) return fail(opened.errors.joinedErrors());
  d.stream = std::move(*opened.value);
  auto graphBytes = makeFetcher(tiles.string())->fetch("routing_graph.bin");
  if (!graphBytes.ok()) return fail(graphBytes.errors.joinedErrors());
  const auto graph = parseRoutingGraph(*graphBytes.value);
  if (!graph.ok()) return fail(graph.errors.joinedErrors());
  auto route = findRoute(*graph.value, r["start"]["node"].get<std::int64_t>(), r["end"]["node"].get<std::int64_t>());
  if (!route.ok()) return fail(route.errors.joinedErrors());
  d.route = std::move(*route.value);
  auto frames = simulateDrive(d.route, DriveOptions{});
  if (!frames.ok()) return fail(frames.errors.joinedErrors());
  d.frames = std::move(*frames.value);
  return d;
}

/// One frame: its camera, the tiles it draws, its field, and the lines of both views.
struct GlDriveFrame {
  DriveFrame drive;
  CameraView camera;
  std::vector<std::shared_ptr<const TileMesh>> visible;
  std::vector<const TileMesh*> around;       // within the deformation radius, for deformFrame
  std::vector<const HeightRaster*> rasters;  // theirs
  std::vector<LocatedTile> located;          // the visible tiles', for deformDraped
  std::optional<ViewDeformation> field;
  Route deformedRoute;                           // the route as the deformed view draws it (deformDraped)
  std::vector<RenderLine> lines, deformedLines;  // driveLines over the route / deformedRoute (roads original)
};

/// The frame's field as clearroute-drive combines one: the landmark field and the floor sampled on
/// one grid, their maximum, clamped to [0, 1].
inline SampledField combinedField(const FrameDeformation& f, const DeformOptions& o) {
  SampledField phi = sampleField(f.field, f.field.spacing * o.sampleStepKnots);
  const SampledField floor = sampleFieldOn(f.floorField, phi);
  if (floor.nx == phi.nx && floor.ny == phi.ny)
    for (std::size_t k = 0; k < phi.v.size(); ++k) phi.v[k] = std::max(phi.v[k], floor.v[k]);
  clampFlattening(phi);
  return phi;
}

/// Gives the frame a field in its own view, and the route and lines the deformed view draws.
inline void setField(const GlDrive& d, GlDriveFrame& f, SampledField phi) {
  f.field = ViewDeformation{f.camera, f.drive.car.u, std::move(phi)};
  f.deformedRoute = d.route;
  for (Enu& p : f.deformedRoute.points) p = deformDraped(*f.field, f.located, p);
  f.deformedLines = tools::driveLines(f.visible, f.deformedRoute, f.drive.distanceM, d.visibility);
}

/// Frame `index` of the drive with `camera`'s options; with makeField, its own field (deformFrame
/// for its camera). Errors go to d.error.
inline GlDriveFrame prepareGlDriveFrame(GlDrive& d, std::size_t index, const NavCameraOptions& camera, bool makeField) {
  GlDriveFrame f;
  f.drive = d.frames[index];
  f.camera = *navigationCamera(camera, f.drive.car, f.drive.headingRad).value;
  const TilesetInfo& tileset = d.stream->tileset();
  const FrameTiles wanted =
      frameTiles(tileset, f.camera, f.drive.car, kGlDriveViewRadiusM, d.deform.selection.region.radiusM);
  std::map<std::pair<int, int>, bool> drawn;
  for (std::size_t k = 0; k < wanted.drawn; ++k) drawn[{wanted.tiles[k].x, wanted.tiles[k].y}] = true;
  const TileRequestResult got = d.stream->acquire(wanted.tiles);
  if (!got.missing.empty()) d.error = "tiles missing: " + got.errors.joinedErrors();
  for (const auto& tile : got.tiles) {
    const std::pair<int, int> key{tile->address.x, tile->address.y};
    auto h = d.heights.find(key);
    if (h == d.heights.end()) h = d.heights.emplace(key, rasterizeHeights(*tile, kGlDriveHeightRasterStepM)).first;
    f.around.push_back(tile.get());
    f.rasters.push_back(&h->second);
    if (!drawn.count(key)) continue;
    f.visible.push_back(tile);
    f.located.push_back({tile.get(), &h->second});
    if (!d.textures.count(key)) {
      auto image = decodePng(tile->texturePng);
      d.textures.emplace(key, image.ok() ? std::move(*image.value) : Image{});
    }
  }
  f.lines = tools::driveLines(f.visible, d.route, f.drive.distanceM, d.visibility);
  f.deformedRoute = d.route;
  if (makeField) {
    auto made = deformFrame(d.deform, f.camera, f.drive.car, f.around, tileset.viewDirections, d.route,
                            f.drive.distanceM, f.rasters);
    if (!made.ok())
      d.error = made.errors.joinedErrors();
    else
      setField(d, f, combinedField(*made.value, d.deform));
  }
  return f;
}

inline const Image* textureOf(const GlDrive& d, const TileMesh& tile) {
  const Image& img = d.textures.at({tile.address.x, tile.address.y});
  return img.width > 0 ? &img : nullptr;
}

/// The CPU reference's view (deformed: the frame's field applied by deformPositions to the
/// vertices and deformPoint to the roads and the car, the route as deformDraped placed it). Fills
/// `terrainOnly` with the colour before the lines when given, and returns the route visibility.
/// `xyz` is scratch reused between calls.
inline VisibilityResult renderCpuView(const GlDrive& d, const GlDriveFrame& f, bool deformed, FrameBuffers& out,
                                      std::vector<std::vector<float>>& xyz, Image* terrainOnly = nullptr) {
  const ViewDeformation* field = deformed && f.field ? &*f.field : nullptr;
  xyz.resize(f.visible.size());
  std::vector<RenderMesh> meshes;
  for (std::size_t k = 0; k < f.visible.size(); ++k) {
    const TileMesh& tile = *f.visible[k];
    std::span<const float> positions = tile.positions;
    if (field != nullptr) {
      xyz[k].resize(tile.positions.size());
      deformPositions(*field, tile.positions, xyz[k]);
      positions = xyz[k];
    }
    meshes.push_back({positions, tile.normals, tile.texcoords, tile.indices, textureOf(d, tile)});
  }
  std::vector<RenderLine> lines = field != nullptr ? f.deformedLines : f.lines;
  if (field != nullptr)
    for (std::size_t k = 0; k + 2 < lines.size(); ++k)  // the roads; the route is placed already
      for (Enu& p : lines[k].points) p = deformPoint(*field, p);
  renderTerrain(f.camera, meshes, out, d.shading);
  const VisibilityResult v = measureRouteVisibility(f.camera, out, field != nullptr ? f.deformedRoute : d.route,
                                                    f.drive.distanceM, d.visibility);
  if (terrainOnly != nullptr) *terrainOnly = out.color;
  drawLines(f.camera, lines, out);
  drawCar(f.camera, field != nullptr ? deformPoint(*field, f.drive.car) : f.drive.car, f.drive.headingRad, out);
  return v;
}

/// The GL renderer's view of the same scene: the original meshes, the roads through the field in
/// the shader, the route (driveLines' last two lines) where deformDraped placed it, the car.
inline ErrorList renderGlView(GlRenderer& gl, const GlDrive& d, const GlDriveFrame& f, bool deformed, FrameBuffers& out,
                              GlReadback readback = {}) {
  const ViewDeformation* field = deformed && f.field ? &*f.field : nullptr;
  std::vector<GlMesh> meshes;
  for (const auto& tile : f.visible)
    meshes.push_back({glMeshKey(tile->address),
                      RenderMesh{tile->positions, tile->normals, tile->texcoords, tile->indices, textureOf(d, *tile)}});
  const std::vector<RenderLine>& lines = field != nullptr ? f.deformedLines : f.lines;
  return gl.draw(f.camera, tools::driveGlScene(meshes, lines, f.drive.car, f.drive.headingRad), d.shading, field, out,
                 readback);
}

}  // namespace clearroute::test
