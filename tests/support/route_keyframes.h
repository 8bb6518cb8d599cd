// Test support: the landmark arrangement inputs of a real drive's keyframes, as clearroute-drive
// makes them, for tests and benchmarks of the triangulation on real configurations.
//
// Thread-safety: none needed (one caller at a time; it opens its own tile stream).
#pragma once

#include "deform/arrangement_input.h"

#include <filesystem>
#include <functional>
#include <string>

namespace clearroute::test {

struct RouteKeyframe {
  int keyframe = 0;                ///< keyframe number k (drive frame k * framesPerKeyframe)
  int frame = 0;                   ///< the drive frame
  detail::ArrangementInput input;  ///< what deformFrame hands arrangeLandmarks for it
};

/// Opens the baked tileset `tiles` (a directory with routing_graph.bin), routes route
/// `routeIndex` (0-based) of `routesJson` (the shared data's routes.json: start and end OSM node
/// ids), drives it with clearroute-drive's defaults (DriveToolOptions: 50 km/h, 10 frames per
/// second, keyframes at 1 Hz, the navigation camera, tiles within viewRadiusM in the view and
/// within the deformation radius), loading tiles synchronously so every tile is there, and calls
/// `visit` for every `stride`-th keyframe with the arrangement input deformFrame builds for it:
/// the keyframe's own camera and car, the tiles the drive holds when it deforms that keyframe
/// (temporalM + 1 keyframes ahead of the frame shown). Returns "" or an error message.
std::string forEachRouteKeyframe(const std::filesystem::path& tiles, const std::filesystem::path& routesJson,
                                 int routeIndex, int stride, const std::function<void(const RouteKeyframe&)>& visit);

/// The Andorra bake the tests use: $CLEARROUTE_ANDORRA_OUT, else the test scratch's andorra/.
std::filesystem::path andorraBakeDir();

}  // namespace clearroute::test
