// clearroute-panorama: a panoramic map of a terrain region from one viewpoint (Degener & Klein
// 2009): the chosen features (a route, roads, ski pistes, lifts, any GeoJSON) are rasterised into
// the feature map f, the variational solver (clearroute/panorama.h) deforms the region, and the
// tool writes before.png / after.png (reference renderer, original texture and normals on the
// deformed positions), panorama.glb (the deformed region, its features and the camera) and
// metrics.json. The library half of the tool (panorama_main.cpp is the command line).
//
// The region's edges never show: the solver tapers the deformation to zero towards the region's
// border (PanoramaOptions::borderTaperFraction), and the images draw the region inside a larger
// undeformed context, the ground the camera sees out to the region's far distance (the rays
// through the viewport's border pixels), so neither sky below the region's near edge nor a step at
// its border shows. panorama.glb holds the deformed region only.
//
// Errors: every failure comes back as one message naming the input and the problem, with the
// class of its exit code (cli/exit_codes.h); nothing is written to the output directory unless
// everything succeeded (the files are made in a sibling "<out>.partial" directory and moved into
// place at the end).
//
// Thread-safety: runPanorama keeps no state between calls; concurrent calls need distinct
// output directories.
#pragma once

#include "exit_codes.h"
#include "panorama_features.h"
#include "panorama_region.h"

#include <clearroute/panorama.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace clearroute::panorama {

struct PanoramaToolOptions {
  // --- terrain: a baked tileset, or a DEM (+ a road file).
  std::filesystem::path tiles;     ///< tileset directory (tileset.json, tiles/, routing_graph.bin)
  std::filesystem::path dem;       ///< a raster GDAL reads (used when `tiles` is empty)
  std::filesystem::path roads;     ///< with `dem`: OSM or OGR roads (roads; pistes and lifts if OSM)
  std::filesystem::path osm;       ///< OSM file for pistes / lifts (default with `dem`: `roads`)
  double gridSpacingM = 50;        ///< with `dem`: the grid spacing, metres (the bake's default)

  // --- camera.
  Geodetic eye;                    ///< WGS84 degrees; height in metres in the terrain's datum
  double lookAtLatDeg = 0, lookAtLonDeg = 0;  ///< the camera aims at the terrain here
  std::optional<std::array<double, 2>> regionCentreLatLon;  ///< default: the look-at point
  double fovDeg = 45;              ///< vertical full angle, degrees (orthographic: sets the frame height at the look-at)
  bool orthographic = false;
  int width = 1024, height = 768;  ///< images, pixels

  // --- features.
  std::vector<std::string> features;  ///< route | roads | pistes | lifts | a vector file path
  std::int64_t routeFromNode = 0, routeToNode = 0;  ///< route ends as graph node ids, or:
  std::optional<Geodetic> routeFrom, routeTo;       ///< route ends as points, snapped to the nearest node
  FeatureWeights weights;
  double falloffCells = kDefaultFalloffCells;

  // --- region and solver.
  int regionVertices = 256;        ///< region side, vertices (default 256 x 256 at the grid spacing)
  PanoramaOptions solver;
  double depthBiasM = 2.0;         ///< visibility tolerance along the line of sight (as visibility.h)

  std::filesystem::path outDir;
};

/// Visible share of the feature samples (see runPanorama).
struct VisibleCount {
  int samples = 0, visible = 0;
  [[nodiscard]] double fraction() const { return samples > 0 ? double(visible) / samples : 1.0; }
};

struct PanoramaToolSummary {
  VisibleCount before, after;
  PanoramaEnergies energiesBefore, energiesAfter;
  double solverSeconds = 0, totalSeconds = 0;
  int iterations = 0;
  std::vector<std::string> warnings;
  std::filesystem::path metrics;
  std::array<int, 2> contextVertices{};  ///< the undeformed terrain drawn around the region, vertices
  double borderDisplacementMaxM = 0;     ///< the largest displacement of a region border vertex (0 by the taper)
};

/// The feature kinds --features names (besides vector file paths).
inline const std::vector<std::string> kFeatureKinds{"route", "roads", "pistes", "lifts"};

/// Runs the whole tool. Visible fraction: features are sampled every quarter grid cell; the
/// samples that project inside the undeformed view's viewport (in front of the near plane) are
/// counted, before and after (a sample the deformation pushes off screen counts as hidden). A
/// sample is visible when its triangle faces the camera and it passes the depth test
/// (biasedDepth01 <= terrainDepthAt) against the terrain-only depth buffer of the same geometry
/// (the region and its context). On failure `*failureClass` (when given) receives the exit class:
/// Usage (option values), InputMissing (tileset, DEM, OSM or vector file, routing graph), the DEM's
/// own classes, EmptyIntersection (the camera does not see the region or its features, no
/// features of the requested kinds in the region), BadData (unusable data, no route),
/// OutputUnwritable, Internal (the solver failed).
Result<PanoramaToolSummary> runPanorama(const PanoramaToolOptions& options, cli::ExitCode* failureClass = nullptr);

}  // namespace clearroute::panorama
