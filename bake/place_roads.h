// Stages "drape_roads", "find_road_landmarks" and "cut_roads": the road network on the terrain,
// its landmarks (Takahashi et al. 2006, Sec. 4.3) and the pieces each tile stores.
//
// Draping samples the same filled DEM grid as the terrain tiles and interpolates on the mesh's
// own triangles, so a road lies exactly on the surface a viewer draws. Tunnels are then
// re-interpolated between their portals (build_road_network.h).
#pragma once

#include "bake.h"
#include "build_road_network.h"
#include "encode_tile.h"
#include "extract_road_landmarks.h"
#include "open_dem.h"
#include "plan_grid.h"

#include <clearroute/tile.h>

#include <array>
#include <cstdint>
#include <vector>

namespace clearroute::bake {

/// Inserts a point (NetworkPoint::meshCrossing) wherever a segment of `edge` crosses an edge of
/// the terrain mesh: a grid line of either axis or a cell's diagonal (build_mesh splits cell
/// (c, r) along the line from vertex (c + 1, r) to (c, r + 1)). Draped, such a polyline lies on the
/// mesh's triangles all along, where the source vertices alone give chords that cut under ridges
/// and float over hollows by metres: at the grazing angles of a flattened view (Takahashi et al.
/// 2006, Sec. 6) a chord a few decimetres under the surface is metres behind it along the line of
/// sight, and the route reads as hidden. Tunnels and bridges keep their source vertices only:
/// they do not follow the surface. Heights of the new points are left NaN for drapeRoads.
/// Pure; a point within 1e-9 of a segment end is not inserted.
void insertMeshCrossings(NetworkEdge& edge, const GridPlan& plan);

/// Inserts the mesh crossings of every edge (insertMeshCrossings), then fills every node and
/// point height of `network` from the filled DEM (in parallel over tiles) and interpolates tunnel
/// heights. Throws BakeError like the terrain stages.
void drapeRoads(RoadNetwork& network, const DemSource& dem, const GridPlan& plan, const BakeSettings& settings);

/// A road landmark of the whole network, with the tile that owns it.
struct PlacedLandmark {
  RoadLandmarkPoint point;        ///< position: set per tile, in the tile's frame, by cutRoads
  std::array<double, 3> crs{};    ///< bake-CRS easting, northing (metres) and height
  TileAddress tile;
};

struct RoadLandmarks {
  std::vector<PlacedLandmark> landmarks;
  std::vector<std::array<std::uint32_t, 2>> links;  ///< indices into landmarks
  std::int64_t countByKind[5] = {0, 0, 0, 0, 0};   ///< indexed by RoadLandmarkKind
};

/// Road landmarks of a draped network: junctions and dead ends from the topology, curvature
/// extrema and inflections along each road (a chain of edges between junctions, dead ends and
/// clip points, continued through degree-2 joints), linked consecutively along each road.
RoadLandmarks findRoadLandmarks(const RoadNetwork& network, const GridPlan& plan, const RoadLandmarkOptions& options);

/// The overlay of every tile of plan.tileRange, indexed by tileSlot: the road pieces clipped to
/// the tile (ends on the tile border are interpolated, so both tiles share them), and the road
/// landmarks it owns with the links that start at them (a link's far end is repeated here, not
/// owned). Points are in each tile's frame, on its lattice (plan_grid.h), so a piece end on a
/// border is the same ECEF point in both tiles.
std::vector<TileOverlay> cutRoads(const RoadNetwork& network, const RoadLandmarks& landmarks, const GridPlan& plan);

}  // namespace clearroute::bake
