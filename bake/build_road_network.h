// Stage "build_road_network": project the kept roads into the bake CRS, clip them to the grid
// rectangle, and build the road topology: nodes where the graph branches or ends, and edges
// between them that carry the road's polyline.
//
// Frames and units: easting/northing are bake-CRS metres (GridPlan::crsWkt); heights are metres
// in the DEM's datum (NaN until draped: the lead drapes from the filled DEM grid).
// Clipping: the rectangle is the grid's vertex extent [originE, originE + (verticesX-1)*spacing] x
// [originN, originN + (verticesY-1)*spacing], boundary included. Where a segment crosses it, a
// synthetic node (id < 0, kind Boundary) is inserted at the crossing; the same crossing of the
// same segment by two ways gives one node. A kept node at which a way leaves the rectangle is
// also kind Boundary.
// Topology: a node's degree counts segment ends over all (clipped) ways: an interior use adds 2,
// a way end adds 1, so a node used twice by one way (a way crossing itself) has degree 4.
// Junction: degree >= 3; dead end: degree 1 (and not Boundary); Joint: degree 2 at a way end.
// Edges run between topology nodes (junctions, dead ends, boundary points and way ends), one way
// at a time: every edge belongs to exactly one way.
#pragma once

#include "plan_grid.h"
#include "read_roads.h"

#include <clearroute/routing_graph.h>

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace clearroute::bake {

/// Projection of WGS84 (lon, lat) degrees into bake-CRS metres. Returns false when it fails.
using ProjectFn = std::function<bool(double lonDeg, double latDeg, double& easting, double& northing)>;

/// Clip rectangle in bake-CRS metres (inclusive).
struct ClipRect {
  double minE = 0, minN = 0, maxE = 0, maxN = 0;
};

/// The grid rectangle of a plan (vertex extent).
ClipRect gridRect(const GridPlan& plan);

inline constexpr double kNoHeight = std::numeric_limits<double>::quiet_NaN();

struct NetworkNode {
  std::int64_t id = 0;       ///< OSM node id (> 0) or synthetic (< 0)
  double easting = 0, northing = 0;  ///< bake-CRS metres
  double heightM = kNoHeight;        ///< NaN until draped
  int degree = 0;            ///< segment ends (see the header comment)
  NodeKind kind = NodeKind::Joint;
};

struct NetworkPoint {
  double easting = 0, northing = 0;  ///< bake-CRS metres
  double heightM = kNoHeight;        ///< NaN until draped
  std::int64_t nodeId = 0;           ///< the source vertex (OSM node id, or synthetic); 0 for a mesh crossing
  /// Inserted by drape_roads where the road crosses an edge of the terrain mesh, so the polyline
  /// lies on the mesh between source vertices too (place_roads.h). Not a source vertex.
  bool meshCrossing = false;
};

struct NetworkEdge {
  std::uint32_t from = 0, to = 0;    ///< indices into RoadNetwork::nodes
  std::int64_t wayId = 0;
  RoadClass roadClass = RoadClass::Other;
  std::string highway, name, ref;
  bool oneway = false;               ///< travel only from `from` to `to`
  bool tunnel = false, bridge = false;
  /// Polyline from `from` to `to`, both ends included (front() is at node `from`, back() at `to`).
  std::vector<NetworkPoint> points;
};

struct NetworkCounts {
  std::int64_t waysIn = 0;           ///< ways of the RoadSet
  std::int64_t waysKept = 0;         ///< with at least one segment inside the rectangle
  std::int64_t waysClipped = 0;      ///< kept, but partly outside
  std::int64_t waysOutside = 0;      ///< wholly outside (or unprojectable)
  std::int64_t boundaryPoints = 0;   ///< synthetic nodes inserted at the rectangle's edge
  std::int64_t unprojectedNodes = 0; ///< nodes the projection failed for (their segments are dropped)
  double kmIn = 0, kmKept = 0, kmClipped = 0;  ///< 2D lengths in the bake CRS, km
  std::int64_t nodes = 0, junctions = 0, deadEnds = 0, joints = 0, boundaryNodes = 0;
  std::int64_t edges = 0, onewayEdges = 0, tunnelEdges = 0, bridgeEdges = 0;
};

struct RoadNetwork {
  std::string crsWkt;                ///< the CRS of easting/northing (empty when given a ProjectFn)
  std::vector<NetworkNode> nodes;
  std::vector<NetworkEdge> edges;
  NetworkCounts counts;
};

/// At most this many edges may join one pair of nodes (either direction, loops included). Real
/// road data has a few (a dual carriageway between two junctions, a loop road, parallel service
/// roads); a way that runs back and forth between two nodes thousands of times is broken or
/// hostile, and would make a graph of tens of MB and a drive at seconds per frame.
inline constexpr int kMaxEdgesPerNodePair = 16;

/// Builds the network in the plan's CRS (OGR: WGS84 -> crsWkt), clipped to gridRect(plan).
/// Throws BakeError(Internal) when the CRS cannot be used, and BakeError(RoadsUnreadable) naming
/// the way when more than kMaxEdgesPerNodePair edges join two nodes.
RoadNetwork buildRoadNetwork(const RoadSet& roads, const GridPlan& plan);
/// Same with a given CRS (WKT, or anything OGRSpatialReference::SetFromUserInput takes, e.g.
/// "EPSG:32631") and rectangle.
RoadNetwork buildRoadNetwork(const RoadSet& roads, const std::string& crsWkt, const ClipRect& rect);
/// Same with any projection. Pure apart from calling `project`. All three throw as the first.
RoadNetwork buildRoadNetwork(const RoadSet& roads, const ProjectFn& project, const ClipRect& rect);

/// Sets the height of every edge point and node to heightAt(easting, northing) (metres). A
/// non-finite result leaves that height NaN. Returns the number of heights left NaN.
std::int64_t drapeRoadNetwork(RoadNetwork& network, const std::function<double(double e, double n)>& heightAt);

/// Replaces the heights of tunnels, which the DEM gives as the mountain surface above them:
/// 1. Portal nodes (a node with any non-tunnel edge, a dead end or a boundary point) keep their
///    height (node heightM, or else an incident edge's end point height).
/// 2. Nodes inside tunnels (all their edges tunnel edges) get heights interpolated harmonically
///    between the portals, weighted by inverse 2D edge length: along a chain of tunnel edges this
///    is linear interpolation by arc length.
/// 3. Every interior point of a tunnel edge is interpolated linearly by 2D arc length between
///    its two end nodes' heights; the end points take the node heights.
/// Tunnel groups with no portal of known height are left as they are.
void interpolateTunnelHeights(RoadNetwork& network);

/// 3D length of an edge's polyline, CRS metres (NaN heights count as no height change).
double length3d(const NetworkEdge& edge);
/// 2D length of an edge's polyline, CRS metres.
double length2d(const NetworkEdge& edge);

}  // namespace clearroute::bake
