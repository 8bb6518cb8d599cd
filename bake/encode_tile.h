// Stage "encode_tile": compress the tile mesh (Draco, or meshopt through encode_meshopt.h) and
// wrap it, with its texture, in a GLB (schemas/tile-format.md). Positions are lattice points of
// the tile's frame, so a border vertex decodes to the same floats in both of its tiles,
// whichever the codec. Viewers draw the default scene, the terrain and the roads (lifted for
// display); the landmarks are a second scene, for the runtime (docs/design/viewer-display.md).
#pragma once

#include "bake.h"
#include "build_mesh.h"
#include "plan_grid.h"

#include <clearroute/tile.h>

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace clearroute::bake {

// Draco settings, measured on the Andorra bake (63 tiles, 3.54 M vertices) with
// tests/bench/bench_decode on a shared 2-core machine, the same session for all rows (minimum and
// median of 24 runs). MB: the Draco data of all tiles together (the tiles hold ~30 MB besides).
//                                                                 MB    ns/vertex min / median
//   edgebreaker, speed 7 (parallelogram positions, delta normals)  15.2   172 / 191  (old)
//     decoding speed 10 (= difference-coded positions)            18.8   165 / 183
//     constrained multi-parallelogram positions                   14.9   230 / 248
//     normals without prediction                                  17.8   168 / 180
//     difference positions, normals without prediction            21.4   166 / 185
//     10-bit normals                                              13.3   179 / 192
//     no entropy coding (use_built_in_attribute_compression off)  46.1   140 / 150
//   sequential, uncompressed indices (3-byte varints)             71.4   119 / 127
//   sequential, compressed indices (+ padding, encode_tile.cpp)   21.6   146 / 151
//     normals without prediction (the default)                    23.8   135 / 140
//     same with 11-bit normals                                    22.8   113 / 116
// Edgebreaker decoding pays for its corner table and a point-to-value permutation; delta-coded
// normals pay for the octahedral canonicalisation of every residual (~10 % of decoding).
struct TileEncoding {
  /// Draco (the settings below) or meshopt (positions exact on the lattice, normals through the
  /// OCTAHEDRAL filter with normalBits, texture coordinates and indices as they are).
  TileCodec codec = TileCodec::Draco;
  int normalBits = 12;
  /// Only format 1 tiles quantised TEXCOORD_0 in Draco; format 2 writes it as a 16-bit plain
  /// accessor and ignores this (the tileset still records the setting).
  int texcoordBits = 12;
  /// Sequential: order-preserving, delta + entropy coded indices ("compress_connectivity");
  /// positions are then difference-coded along the grid rows. With normalPrediction off: 27 %
  /// less decoding time than edgebreaker (medians above) for +8.6 MB (+57 % Draco bytes, +19 %
  /// tile bytes); Draco encodes ~45 % faster.
  DracoConnectivity connectivity = DracoConnectivity::Sequential;
  /// Draco's delta prediction of octahedral normals. Off (PREDICTION_NONE, a standard bitstream
  /// option that every decoder reads) saves 8 % of decoding for +10 % Draco bytes.
  bool normalPrediction = false;
  /// Depth of the skirt below the tile's edges, metres along its up (0: none); see
  /// BakeSettings::skirtCells.
  double skirtDepthM = 0;
  /// 0 (smallest) .. 10 (fastest). Measured on Andorra: 7 is 25 % faster than 5 at the same size;
  /// 9 and 10 switch off prediction schemes and grow tiles by 25 %. With sequential connectivity
  /// 7 and 10 give identical bytes.
  int dracoEncodingSpeed = 7;
  /// Metres the road nodes are raised for display (a node translation; their points stay exact
  /// on the terrain, which is what the runtime reads). Viewers draw a draped line at the
  /// terrain's own depth and it z-fights; a line pixel also lies up to half a pixel off the road,
  /// where a slope is higher. 2 m keeps over 90 % of the road pixels visible from straight above
  /// at up to 13.5 m a pixel (1 m: 80 %) and is far below the DEM's own vertical error:
  /// docs/design/viewer-display.md.
  double roadDisplayLiftM = 2.0;
};

/// What a tile records about itself, so that --resume can rebuild the tileset from the tiles.
struct TileMetadata {
  TileAddress address;
  std::string bakeId;
  std::int64_t filledVertices = 0;  ///< vertices of this tile whose height was interpolated into a void
  double geometricErrorM = 0;       ///< measured vertical distance from level 0 (build_pyramid.h)
  bool partial = false;             ///< plan_grid.h, build_pyramid.h
};

/// Everything a tile carries besides its terrain mesh, positions in the tile's frame (ECEF-axis
/// offsets from its lattice origin, metres; runtime tile.h types, so the writer and the reader
/// share one definition).
struct TileOverlay {
  std::vector<TerrainLandmarkPoint> terrainLandmarks;
  std::vector<RoadLandmarkPoint> roadLandmarks;
  std::vector<std::array<std::uint32_t, 2>> landmarkLinks;
  std::vector<TileRoad> roads;
};

/// Bounds of a tile's decoded positions in its own ENU frame (TileLattice::enu, metres, relative
/// to the lattice origin): what its 3D Tiles box is made from.
struct TileBounds {
  std::array<double, 3> min{}, max{};  ///< east, north, up
};

/// The bounds of positions given as ECEF-axis offsets, in `enu`'s axes. Pure.
TileBounds tileBounds(std::span<const float> positions, const LocalFrame& enu);

struct EncodedTile {
  std::vector<std::uint8_t> glb;
  TileBounds bounds;  ///< of the decoded positions
  std::size_t vertices = 0, triangles = 0;
  std::size_t skirtVertices = 0, skirtTriangles = 0;  ///< its skirt's (primitive 1), 0 without one
};

/// The format_version a tile of `codec` is written with: 4 for Draco (readers of version 4 read
/// these tiles), 5 for meshopt (older readers refuse them with a clear error).
int tileFormatVersion(TileCodec codec);

/// Builds the tile's GLB, positions on `lattice`. Throws BakeError(Internal) if the codec fails or
/// does not give the lattice points back exactly.
EncodedTile encodeTile(const TileGeometry& geometry, std::span<const std::uint8_t> png, const TileLattice& lattice,
                       const TileEncoding& encoding, const TileMetadata& meta, const TileOverlay& overlay = {});

}  // namespace clearroute::bake
