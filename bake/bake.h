// clearroute-bake: settings and the top-level driver.
#pragma once

#include "extract_road_landmarks.h"
#include "extract_terrain_landmarks.h"
#include "open_dem.h"
#include "read_roads.h"
#include "simplify_mesh.h"

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace clearroute::bake {

/// How Draco codes a tile's triangles (both are standard KHR_draco_mesh_compression bitstreams).
/// TileEncoding (encode_tile.h) records the measurements behind the default.
enum class DracoConnectivity {
  Sequential,   ///< faces as delta- and entropy-coded point indices, point order kept (default)
  Edgebreaker,  ///< Draco's edgebreaker: smallest tiles, slowest to decode
};

/// What the bake writes (README "--layout").
enum class BakeLayout {
  Tileset,        ///< tileset.json over tiles/L/X_Y.glb (schemas/tile-format.md), routing_graph.bin
  CesiumTerrain,  ///< CesiumJS globe terrain (write_cesium_terrain.h, docs/design/cesium-terrain.md)
};

/// How a tile's terrain geometry is compressed (schemas/tile-format.md, "Codecs";
/// docs/design/codec.md measures both).
enum class TileCodec {
  Draco,    ///< KHR_draco_mesh_compression (default): the smallest tiles; format 4
  Meshopt,  ///< EXT_meshopt_compression + KHR_mesh_quantization: decodes several times faster; format 5
};

/// Everything that controls a bake. Defaults are the documented product defaults.
struct BakeSettings {
  BakeLayout layout = BakeLayout::Tileset;
  std::vector<std::filesystem::path> demPaths;  ///< one or more rasters; several form a mosaic
  std::filesystem::path outDir;                 ///< receives tileset.json and tiles/
  double gridSpacingM = 50.0;     ///< grid step in the bake CRS, metres (the paper's 50 m DEMs)
  std::string crs;                ///< "EPSG:n" of a projected metric CRS; empty: UTM zone of the DEM centre
  int tileCells = 256;            ///< cells per tile side
  /// West, south, east, north (WGS84 degrees): bake only the tiles that meet it. It selects
  /// whole tiles and changes nothing inside them (plan_grid.h).
  std::optional<std::array<double, 4>> bboxDeg;
  /// Level-0 position lattice step, metres: a power of two <= 0.5. 2^-7 (7.8 mm) keeps every
  /// decoded vertex within 6.8 mm of its exact point (half a step along each axis).
  double positionStepM = 0.0078125;
  TileCodec codec = TileCodec::Draco;  ///< --codec draco|meshopt
  int normalBits = 12;                 ///< octahedral normal quantisation bits (Draco, and meshopt's OCTAHEDRAL filter)
  int texcoordBits = 12;          ///< Draco texture coordinate bits (4096 steps over 257 texels)
  DracoConnectivity dracoConnectivity = DracoConnectivity::Sequential;  ///< see TileEncoding
  bool dracoNormalPrediction = false;  ///< Draco delta prediction of normals; see TileEncoding
  /// Voids are filled from valid cells found along 8 rays of at most this many cells. It also
  /// sets each tile's read margin, so that a filled height never depends on which tile asked.
  /// 32 cells (1.6 km at 50 m) is twice what the SRTM voids of Andorra need.
  int voidSearchCells = 32;
  std::filesystem::path roadsPath;  ///< OSM PBF/XML or any OGR vector file; empty: terrain only
  RoadReadOptions roadOptions;      ///< which highway classes are kept
  RoadLandmarkOptions roadLandmarks;  ///< curvature landmarks (Takahashi et al. 2006, Sec. 4.3)
  /// Terrain silhouette landmarks (Takahashi et al. 2006, Sec. 4.2); see SilhouetteOptions.
  SilhouetteOptions silhouettes;
  /// A tile whose decoded size (the runtime's tileByteSize) exceeds this many MiB gets a warning:
  /// a head unit with that tile cache budget cannot draw it. 64: clearroute-drive's default budget.
  double tileBudgetMb = 64;
  int threads = 0;                ///< worker threads; 0: all cores
  bool resume = false;            ///< keep tiles already complete and valid for these settings
  /// Levels of the pyramid (build_pyramid.h): 0 up to the level whose one tile holds every baked
  /// tile; 1 level 0 only; N at most N levels.
  int levels = 0;
  /// How coarse levels are simplified (simplify_mesh.h; docs/design/lod.md measures why).
  SimplifyMethod simplify = SimplifyMethod::Meshopt;
  /// The stated maximum vertical error simplification may add to a coarse level, in cells of that
  /// level's grid (0.5: 50 m at level 1 of a 50 m grid, doubling with each level).
  double lodMaxErrorCells = 0.5;
  /// Depth of every tile's skirt below its edges (hiding cracks between neighbours of different
  /// levels), in cells of the tile's level: 4 (200 m at level 0 of a 50 m grid).
  double skirtCells = 4;
  bool progressBar = true;        ///< a progress bar on stderr when it is a terminal (else log lines)
  bool quiet = false;             ///< no progress output at all (errors only, --quiet)
  HeightChecks heights;           ///< plausible heights: warn outside, fail when most are outside
  /// The bake refuses grids of more cells than this (--max-cells): a slip in --grid or --bbox
  /// fails at once instead of running for days. 400 M cells, a 1,000 km square at 50 m: four
  /// times the benchmark's largest DEM, about 6 minutes at its 1.2 M cells/s.
  std::int64_t maxGridCells = 400'000'000;
};

/// What the cesium-terrain layout adds to the report.
struct TerrainLayoutReport {
  int finestLevel = 0;           ///< quadtree level of the re-cut level-0 surface
  int tiles = 0, subtrees = 0;   ///< files written
  std::vector<std::pair<int, int>> tilesByLevel;  ///< (level, tiles)
  std::vector<std::pair<int, double>> geometricErrorByLevel;  ///< (level, largest measured error, metres)
  double finestQuantizationErrorM = 0;  ///< the largest position quantisation error at the finest level, metres
  std::uint64_t bytes = 0;
};

/// What a finished bake reports (also recorded in tileset.json extras).
struct BakeReport {
  int tilesTotal = 0;
  int tilesWritten = 0;
  int tilesResumed = 0;
  int tilesPartial = 0;              ///< level-0 tiles on the DEM's edge (plan_grid.h): not all of their margin has data
  int levels = 1;                    ///< levels of the pyramid
  int levelZeroTiles = 0;
  std::uint64_t levelZeroBytes = 0, coarseBytes = 0;  ///< tile bytes of level 0 and of levels 1 and up
  std::int64_t gridVertices = 0;     ///< level-0 grid vertices of the baked tiles (each counted once)
  std::int64_t sourcePosts = 0;      ///< DEM posts (pixels) under the baked area (the grid and --bbox)
  std::int64_t sourceVoidPosts = 0;  ///< of which nodata
  std::int64_t sourceFilePosts = 0;  ///< posts of the whole DEM (the mosaic's)
  std::int64_t implausiblePosts = 0; ///< valid posts under the baked area outside BakeSettings::heights
  std::int64_t filledVertices = 0;   ///< grid vertices whose height was filled by interpolation
  std::int64_t terrainLandmarks = 0;
  std::int64_t roadLandmarksByKind[5] = {0, 0, 0, 0, 0};  ///< indexed by RoadLandmarkKind
  std::int64_t roadWays = 0, junctions = 0, deadEnds = 0, tunnelEdges = 0, roadWaysClipped = 0;
  double roadKm = 0, roadKmClipped = 0;
  std::vector<std::string> warnings;   ///< problems that did not stop the bake
  /// A road input that could not be used: the terrain is baked without roads, and the tool exits
  /// with this error's code.
  std::optional<BakeError> roadsError;
  RoadReadStats roadStats;           ///< what read_roads saw (duplicates and bad nodes included)
  double heightMinM = 0, heightMaxM = 0;  ///< valid heights under the baked area, metres
  std::string crsName;
  double seconds = 0;
  std::uint64_t bytesWritten = 0;      ///< everything this bake wrote: tiles, routing graph, tileset.json
  std::uint64_t tileBytesWritten = 0;  ///< of which the tiles written (kept tiles are not counted)
  std::uint64_t routingGraphBytes = 0; ///< of which routing_graph.bin
  std::optional<TerrainLayoutReport> terrain;  ///< --layout cesium-terrain only
};

/// Runs the whole bake. Throws BakeError (bake_error.h) on any failure.
BakeReport runBake(const BakeSettings& settings);

}  // namespace clearroute::bake
