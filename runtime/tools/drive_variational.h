// clearroute-drive's `--solver variational`: one frame of the drive rendered with the variational
// panorama solver of Degener & Klein 2009 (panorama.h) instead of the landmark deformation of
// Takahashi et al. 2006, so a few frames of the same drive can be compared with it.
//
// Per frame: the drawn tiles are stitched into one regular grid region around the route ahead
// (terrain_grid.h), the route's next lookAheadM becomes the feature map (f = 1 on the route with
// the default two-cell falloff, tunnels left out: they are meant to be hidden), solvePanorama
// deforms the region for the frame's camera, and the frame is rendered by the reference renderer
// (render.h): the deformed region with its ORIGINAL normals and texture (so the shading shows the
// original relief, as the paper's maps do), the rest of the drawn tiles undeformed (their
// triangles inside the region left out, so the region replaces them; its border is pinned, so the
// seam is closed), then the route, the other roads and the car moved with the region's
// displacement and drawn as clearroute-drive draws them. Route visibility is measured
// (visibility.h) on the terrain-only depth buffer, before and after the deformation. For that
// the route is densified to half a grid cell and its points are draped back onto the deformed
// surface when they lay under the rest surface (a DEM-draped road lies up to ~2 m under the
// mesh's flat triangles; once the solver turns the terrain to a more grazing angle, the metric's
// 2 m line-of-sight bias no longer covers that, and long chords cut under the curved surface:
// both made the route beside the car count as hidden on the Andorra drive).
//
// Departure from the drive's landmark solver: there is no temporal blending; each variational
// frame is solved from the undeformed terrain on its own (the solver is far too slow for every
// frame, so the drive runs it every K frames for comparison).
//
// Frames and units: ENU metres of the tileset (geodesy.h), z up; screen pixels x right, y down.
// Thread-safety: solveVariationalFrame is a pure function of its input (no I/O, no hidden state;
// the renderer keeps per-thread scratch only); it may run on several threads at once.
#pragma once

#include <clearroute/camera.h>
#include <clearroute/panorama.h>
#include <clearroute/render.h>
#include <clearroute/result.h>
#include <clearroute/route.h>
#include <clearroute/terrain_grid.h>
#include <clearroute/tile.h>
#include <clearroute/tileset.h>
#include <clearroute/visibility.h>

#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace clearroute::tools {

/// The settings of a variational frame. Plain struct; defaults documented per field.
struct VariationalFrameOptions {
  /// Region vertices per side (>= 8). 160: at Andorra's 50 m grid the region is 8 km across,
  /// so centred 1.5 km ahead it holds the route's next 3 km (VisibilityOptions::lookAheadM) and
  /// the ridges between it and the camera, at (160 / 256)^2 = 0.39 of the vertices of
  /// panorama.h's 256 x 256 case: measured on Andorra's route 1, 0.2 to 1.1 s per frame on an
  /// idle core (3 to 4 s while other jobs compiled). It also fits inside one 257-vertex Andorra
  /// tile, so a covered window (all its vertices in drawn tiles) exists near the wanted one.
  int regionVertices = 160;
  /// The region's centre: the route point this many metres ahead of the car (clamped to the
  /// route's end). 1500 m: half the default look-ahead, so the route ahead is in the middle.
  double centreAheadM = 1500;
  /// The feature map's falloff around the route, grid cells (> 0): terrain_grid.h's default.
  double falloffCells = kDefaultFalloffCells;
  /// When no window of regionVertices lies wholly in the drawn tiles, the size is multiplied by
  /// this (in (0, 1)) until one does, down to minRegionVertices (then the frame fails).
  double shrinkFactor = 0.75;
  int minRegionVertices = 32;
};

/// What one variational frame needs. The pointers are borrowed for the call and must not be null.
struct VariationalFrameInput {
  CameraView view;                    ///< the frame's camera (drive.h's placement)
  Enu car;                            ///< displayed car position, ENU metres
  double headingRad = 0;              ///< car heading, radians from east counter-clockwise
  const Route* route = nullptr;       ///< the drive's route
  double carDistanceM = 0;            ///< the car's distance along the route, metres
  /// The frame's drawn tiles; the region is stitched from them only.
  std::span<const std::shared_ptr<const TileMesh>> tiles;
  /// Decoded textures by tileName(address); a tile without one is drawn untextured.
  const std::map<std::string, Image>* textures = nullptr;
  const TilesetInfo* tileset = nullptr;
  VisibilityOptions visibility;
  ShadingOptions shading;
  PanoramaOptions panorama;
  VariationalFrameOptions frame;
};

/// One variational frame.
struct VariationalFrame {
  Image image;                        ///< the rendered frame (camera viewport size)
  VisibilityResult visibility;        ///< the route ahead in the deformed frame
  /// The same drawn tiles undeformed, the route densified and draped as in `visibility`, so the
  /// two differ by the deformation alone.
  VisibilityResult visibilityBefore;
  /// The undeformed view with the route as given, exactly what clearroute-drive's perspective view
  /// measures (a draped route's long chords may dip under the mesh there).
  VisibilityResult visibilityOrdinary;
  PanoramaEnergies energiesBefore;    ///< at the identity
  PanoramaEnergies energiesAfter;     ///< at the solution
  int iterations = 0;                 ///< L-BFGS iterations, all levels
  std::vector<int> iterationsPerLevel;
  double solveMs = 0;                 ///< solvePanorama wall time, milliseconds
  double totalMs = 0;                 ///< the whole frame (stitch, solve, two renders), milliseconds
  GridWindow window;                  ///< the region used (bake-grid vertices)
  std::vector<std::string> warnings;  ///< the region shifted or shrunk, solver warnings
};

/// Solves and renders one variational frame (see the header comment). Errors (never throws):
/// null pointers, an empty route, no drawn tile with grid vertices, no covered region window, a
/// route ahead with no point in the region, and solvePanorama's errors (a camera that does not
/// see the region or its features).
Result<VariationalFrame> solveVariationalFrame(const VariationalFrameInput& in);

}  // namespace clearroute::tools
