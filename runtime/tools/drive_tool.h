// clearroute-drive: drives a route over a baked tileset like a head unit would, renders every
// frame with the reference renderer and measures how much of the route ahead the terrain hides.
// The library half of the tool (drive_main.cpp is the command line), so tests can call it.
#pragma once

#include <clearroute/camera.h>
#include <clearroute/drive.h>
#include <clearroute/tile_cache.h>
#include <clearroute/visibility.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace clearroute::tools {

/// Where the route starts and ends: WGS84 points snapped to the nearest graph node, or node ids.
struct RouteEnds {
  std::optional<Geodetic> fromPoint, toPoint;
  std::int64_t fromNode = 0, toNode = 0;
};

struct DriveToolOptions {
  std::string tiles;                 ///< a tileset directory, or an http(s) URL of one
  RouteEnds ends;
  std::filesystem::path outDir;
  NavCameraOptions camera;           ///< Takahashi 2006 Sec. 3.1 navigation camera, 640 x 480
  DriveOptions drive;                ///< 50 km/h, 10 frames per second
  VisibilityOptions visibility;      ///< every 10 m up to 3 km ahead
  TileCacheOptions cache;            ///< 64 MB head-unit budget
  double viewRadiusM = 8000;         ///< tiles within this distance of the car (and in the frustum) are drawn
  /// Tiles within prefetchRadiusM of the next prefetchAheadM of route are loaded in the background:
  /// the stretch the car reaches in ~4 minutes at 50 km/h, about one tile ahead.
  double prefetchAheadM = 3000, prefetchRadiusM = 2000;
  int maxFrames = -1;                ///< stop after this many frames (-1: the whole route)
  bool writeFrames = true;           ///< frames/NNNNN.png
  bool writeVideo = true;            ///< drive.mp4 when ffmpeg is installed
};

struct DriveSummary {
  int frames = 0;
  double routeLengthM = 0;
  double visibleMean = 0, visibleMin = 0;
  int framesWithMissingTiles = 0;
  int errors = 0;
  std::filesystem::path metrics, report, video;
};

/// Runs the drive and writes frames/, metrics.json, report.html (and drive.mp4). Never throws
/// for bad data: a route or tileset that cannot be used comes back as errors.
Result<DriveSummary> runDrive(const DriveToolOptions& options);

}  // namespace clearroute::tools
