// clearroute runtime: one baked terrain tile, decoded.
//
// Tile format (version kTileFormatVersion; full spec in schemas/tile-format.md): one GLB per
// tile. Its terrain is a triangle primitive compressed with KHR_draco_mesh_compression (POSITION,
// NORMAL, indices; TEXCOORD_0 a plain 16-bit accessor since version 2) or, since version 4, with
// EXT_meshopt_compression on KHR_mesh_quantization layouts, with an embedded PNG base-colour
// texture. Further nodes hold the
// landmarks of Takahashi et al. 2006 (Sec. 4.2 terrain silhouettes, Sec. 4.3 road landmarks) as
// POINTS, their connectivity and the roads as LINES.
//
// Frames (TileFrame): a format 4 tile stores its positions as metres along the ECEF axes, offsets
// from a lattice point of the tile (exact: a border vertex is the same ECEF point, to the bit, in
// both of its tiles); decodeTile returns them as stored, and toLocalFrame() moves a tile into the
// ENU frame the runtime works in (z up). Format 1 to 3 tiles hold glTF y-up positions in the
// tileset's ENU frame; decodeTile returns them as ENU (z up) of that frame.
//
// Tiles are untrusted data: decodeTile guarantees that every position it returns is finite and
// bounded (inside the tile's bounding box from the tileset plus a margin, see kTileBoxMarginM),
// so code downstream (rasterisation, size arithmetic) never sees NaN, infinity or 1e30
// (margins measured in docs/design/untrusted-input.md).
#pragma once

#include <clearroute/format_export.h>
#include <clearroute/geodesy.h>
#include <clearroute/result.h>
#include <clearroute/road_class.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace clearroute {

/// Newest version of the tile format. Readers accept every version up to this one.
/// 1: TEXCOORD_0 inside the Draco data. 2: TEXCOORD_0 a plain UNSIGNED_SHORT normalised accessor
/// beside it (Draco's texture-coordinate decoding was a sixth of the decode time). 3: what
/// viewers draw: the landmark nodes in a second, non-default scene, the road nodes lifted for
/// display by a node translation (their points unchanged). 4: global tile addresses anchored to
/// the CRS origin, per-tile frames (ECEF offsets on an exact lattice), a level-of-detail pyramid.
/// 5: the terrain may be coded with EXT_meshopt_compression instead of Draco; the bake writes 5
/// for meshopt tiles only, 4 for Draco tiles (schemas/tile-format.md, "Versions" and "Codecs").
inline constexpr int kTileFormatVersion = 5;

/// Largest vertex or index count the reader accepts in one meshopt primitive (2^27: the indices of
/// a tile of 4096 x 4096 cells), so that a lying count cannot make it allocate without bound.
inline constexpr std::size_t kMaxTileElements = std::size_t{1} << 27;

/// A tile's place in the tile grid. Format 4: x counts eastwards and y northwards from the CRS
/// origin, so tile (x, y) of level L covers CRS metres [x, x + 1) * tileCells * spacing * 2^L
/// (and y likewise); level 0 is full detail, level L + 1 covers 2 x 2 tiles of level L at half
/// the resolution. Formats 1 to 3: counted from the bake's south-west tile, level 0 only.
struct TileAddress {
  int x = 0;
  int y = 0;
  int level = 0;
  friend bool operator==(const TileAddress&, const TileAddress&) = default;
};

/// Highest level a reader accepts: far beyond any region (level 24 of 256 cells of 1 m is
/// 4 billion metres across).
inline constexpr int kMaxTileLevel = 24;

/// Tile coordinates the readers accept lie in [-kMaxTileCoordinate, kMaxTileCoordinate): 2^28
/// tiles along an axis, 3.4 billion km of 256 cells of 50 m.
inline constexpr int kMaxTileCoordinate = 1 << 28;

/// A 64-bit key for maps of tiles: the level in the top 6 bits, then x and y in 29 bits each,
/// two's complement. Distinct for every address the readers accept (level <= kMaxTileLevel,
/// coordinates within kMaxTileCoordinate).
constexpr std::uint64_t tileKey(TileAddress a) {
  constexpr std::uint64_t kMask = (std::uint64_t{1} << 29) - 1;
  return (static_cast<std::uint64_t>(a.level) << 58) | ((static_cast<std::uint64_t>(a.x) & kMask) << 29) |
         (static_cast<std::uint64_t>(a.y) & kMask);
}

/// "L/x_y", the path of a tile below tiles/ without its extension ("tiles/0/3_4.glb").
CLEARROUTE_FORMAT_EXPORT std::string tileName(TileAddress a);

/// A 3D Tiles oriented bounding box: the centre, then three half-axis vectors (metres), 12
/// numbers as in tileset.json's boundingVolume.box.
using TileBox = std::array<double, 12>;

/// A tile's bounding box as its tileset entry states it: the box in the entry's own frame and
/// that frame to ECEF (column-major, rigid; TilesetTile::localBox and ::transform). For format 1
/// to 3 tiles the frame is the tileset's ENU, which is also the frame of their positions.
struct TileBoxInFrame {
  TileBox box{};
  std::array<double, 16> toEcef{};
};

/// How far a terrain vertex may lie outside its tile's box (metres): the bake writes the box of
/// the decoded positions themselves, so this only covers the box's decimal rounding.
inline constexpr double kTileBoxMarginM = 1.0;
/// How far road points and the tile's own landmarks may lie outside its box (metres): the box
/// bounds the terrain, and tunnels and bridges run below or above it (Andorra: 0.07 m at most).
inline constexpr double kOverlayBoxMarginM = 1000.0;
/// Without a box (and for a neighbour's landmark repeated as a link's far end, which may lie
/// several tiles away), a coordinate larger than this (metres) is refused: no point of a region
/// lies that far from its tangent frame's origin, nor from a tile's lattice origin.
inline constexpr double kMaxTileCoordinateM = 1.0e7;

/// Where a tile's positions (and its landmark and road points and normals) are.
struct TileFrame {
  enum class Kind {
    /// ENU (z up) of a LocalFrame at `enuOrigin` (format 1 to 3 tiles: the tileset's frame,
    /// which the tile itself does not name; `enuOrigin` is then unset until toLocalFrame()).
    Enu,
    /// Metres along the ECEF axes, offsets from `ecefOrigin`: ECEF = ecefOrigin + position,
    /// exactly (format 4; see schemas/tile-format.md, "Frames").
    EcefOffset,
  };
  Kind kind = Kind::Enu;
  Ecef ecefOrigin;                  ///< EcefOffset: a lattice point, metres
  double latticeStepM = 0;          ///< EcefOffset: the lattice step, metres
  std::optional<Geodetic> enuOrigin;  ///< Enu: the frame's origin when known
};

/// Sampled view directions per terrain landmark mask: bit k of word k / 32 is direction k of
/// the bake's direction set (schemas/tile-format.md lists how directions are numbered).
inline constexpr int kViewMaskWords = 4;

/// A terrain silhouette landmark (Sec. 4.2): a point of the terrain that lies on a silhouette
/// for at least one sampled view direction.
struct TerrainLandmarkPoint {
  std::uint64_t id = 0;                          ///< stable across tiles and bakes of the same grid
  std::array<float, 3> position{};               ///< metres in the tile's frame, on the terrain surface
  std::array<std::uint32_t, kViewMaskWords> viewMask{};  ///< directions it is a silhouette for
};

/// Road landmark kinds (Sec. 4.3). The numeric values are stored in tiles: never renumber.
enum class RoadLandmarkKind : std::uint8_t { CurvatureExtremum = 1, Inflection = 2, DeadEnd = 3, Junction = 4 };

/// A road landmark. `owned` is false for a neighbour tile's landmark repeated here because one of
/// this tile's links ends at it; the runtime keeps the owned copy.
struct RoadLandmarkPoint {
  std::uint64_t id = 0;             ///< stable: derived from OSM ids, see schemas/tile-format.md
  std::array<float, 3> position{};  ///< metres in the tile's frame, on the draped road
  RoadLandmarkKind kind = RoadLandmarkKind::CurvatureExtremum;
  RoadClass roadClass = RoadClass::Other;
  std::int64_t wayId = 0;           ///< OSM way (or OGR feature) of the road
  std::int64_t osmNodeId = 0;       ///< OSM node at or nearest the landmark (synthetic ids are negative)
  bool owned = true;
};

/// A road piece inside the tile, draped on the terrain. Tunnel pieces run at the interpolated
/// road height, below the terrain surface.
struct TileRoad {
  std::int64_t wayId = 0;
  RoadClass roadClass = RoadClass::Other;
  std::uint8_t flags = 0;  ///< kEdgeTunnel, kEdgeBridge (routing_graph.h)
  std::vector<std::array<float, 3>> points;  ///< metres in the tile's frame
};

/// A triangle mesh of a tile (its surface, or its skirt): positions xyz and normals xyz per
/// vertex (in the tile's frame), texture coordinates uv per vertex (glTF convention), three
/// indices per triangle.
struct TileSurface {
  std::vector<float> positions, normals, texcoords;
  std::vector<std::uint32_t> indices;
};

/// A decoded terrain tile. Plain value; not synchronised.
struct TileMesh {
  TileAddress address;
  int formatVersion = 0;
  TileFrame frame;                   ///< the frame of every position and normal below
  /// The grid vertices the tile covers, inclusive {i0, j0, i1, j1}, in its level's vertex
  /// indices (tile-format.md, "Tile addressing"); formats 1 to 3: relative to the bake's grid.
  std::array<int, 4> gridRange{};
  std::vector<float> positions;      ///< xyz per vertex, metres in `frame`
  std::vector<float> normals;        ///< xyz per vertex, unit, in `frame`'s axes
  std::vector<float> texcoords;      ///< uv per vertex, glTF convention (v down the image)
  std::vector<std::uint32_t> indices;  ///< three per triangle, counter-clockwise seen from above
  std::vector<std::uint8_t> texturePng;  ///< the embedded base-colour image, PNG bytes
  std::string bakeId;                ///< identifies the bake settings and inputs that made it
  std::vector<TerrainLandmarkPoint> terrainLandmarks;
  std::vector<RoadLandmarkPoint> roadLandmarks;
  /// Connectivity of road landmarks (consecutive along a road, and through junctions), as index
  /// pairs into roadLandmarks. The runtime's arrangement keeps these as constraint edges.
  std::vector<std::array<std::uint32_t, 2>> landmarkLinks;
  std::vector<TileRoad> roads;
  /// Coarse tiles (level > 0) only: the skirt (schemas/tile-format.md, "Skirts"), a wall below
  /// the tile's edges, in the same frame and texture as the surface, that hides the cracks
  /// between neighbours of different levels; its triangles in both windings (the wall is
  /// double-sided). Empty for level 0: its neighbours in the navigation view are level 0 too,
  /// which share their borders exactly (and it keeps what the deformation reads unchanged).
  TileSurface skirt;

  [[nodiscard]] std::size_t vertexCount() const { return positions.size() / 3; }
  [[nodiscard]] std::size_t triangleCount() const { return indices.size() / 3; }
};

/// Decodes a tile GLB, positions in the tile's own frame (TileMesh::frame). Never throws; bad
/// bytes give errors, among them: positions that are not finite or lie outside the POSITION
/// accessor's min/max (plus 1 cm; format 4 and up), triangle indices out of range, counts above
/// kMaxTileElements or beyond what the compressed bytes can hold, a malformed Draco or meshopt
/// stream. Thread-safe (no shared state); uses a workspace of its own. `bounds`, the tile's
/// bounding box from the tileset (TileStream passes it), bounds every position: terrain vertices
/// within kTileBoxMarginM of it, roads and owned landmarks within kOverlayBoxMarginM (for a tile
/// in its own frame, of the axis-aligned box around it in the tile's ECEF-offset frame); anything
/// outside, or not finite, is an error. Without bounds every coordinate must still be finite and
/// within kMaxTileCoordinateM. Normals and texture coordinates must be finite.
CLEARROUTE_FORMAT_EXPORT Result<TileMesh> decodeTile(std::span<const std::uint8_t> glb,
                                                     const std::optional<TileBoxInFrame>& bounds = std::nullopt);

/// Memory decodeTile reuses from one tile to the next, so that a stream of tiles does not fault in
/// fresh pages for every tile (in a fresh process page faults cost more than meshopt's decoding
/// itself; docs/design/codec.md): the scratch buffers a meshopt tile's normals and texture
/// coordinates and every tile's landmark and road accessors are decoded into, and the buffers of
/// tiles handed back with recycle(), which the next decode fills again (positions, normals,
/// texture coordinates, indices, texture bytes, landmark and link arrays).
/// Contents are unspecified between calls. Not thread-safe: one per thread (TileStream keeps
/// one per load in flight and recycles the tiles it evicts).
struct TileDecodeWorkspace {
  std::vector<std::int16_t> normals;      ///< meshopt NORMAL, as stored
  std::vector<std::uint16_t> texcoords;   ///< meshopt TEXCOORD_0, as stored
  std::vector<float> points;              ///< landmark and road points, as stored
  std::vector<std::uint16_t> limbs[3];    ///< their 64-bit attributes, as stored
  std::vector<std::uint8_t> info;         ///< their 4-byte attributes
  std::vector<std::uint32_t> lineIndices; ///< their LINES indices
  TileMesh spare;  ///< the buffers of the last recycled tile

  /// Hands back a tile the caller no longer needs; the next decode reuses its buffers.
  void recycle(TileMesh&& tile) { spare = std::move(tile); }
};

/// decodeTile with the caller's workspace. Same results, same errors.
CLEARROUTE_FORMAT_EXPORT Result<TileMesh> decodeTile(std::span<const std::uint8_t> glb, TileDecodeWorkspace& workspace,
                                                     const std::optional<TileBoxInFrame>& bounds = std::nullopt);

/// Moves every position, normal, landmark and road point of `tile` into the ENU frame `to`
/// (z up). A tile in its own frame (format 4 and up) goes through its exact ECEF points, so a border vertex two tiles
/// share lands on the same floats in both. `tilesetFrame` is the frame format 1 to 3 tiles are
/// stored in (TilesetInfo::frame); a tile already in `to` is left as it is. Terrain landmark
/// view masks are not changed: their directions are ENU vectors of the tile's own region
/// (schemas/tile-format.md). Pure, thread-safe.
CLEARROUTE_FORMAT_EXPORT void toLocalFrame(TileMesh& tile, const LocalFrame& to, const LocalFrame& tilesetFrame);

}  // namespace clearroute
