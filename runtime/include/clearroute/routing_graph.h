// clearroute runtime: the routing graph of a tileset, decoded.
//
// File: routing_graph.bin beside tileset.json (format version kRoutingGraphFormatVersion; full
// spec in schemas/routing-graph.md). Little-endian: a 96-byte header, then node records, directed
// edge records, polyline points and a UTF-8 string table. Positions are in the tileset's ENU frame
// (geodesy.h), metres, z up. Every directed edge's polyline is stored once; the reverse direction
// of a two-way road is a second edge record pointing at the same points with kEdgeReversed set.
#pragma once

#include <clearroute/format_export.h>
#include <clearroute/geodesy.h>
#include <clearroute/result.h>
#include <clearroute/road_class.h>

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace clearroute {

/// Version of the routing graph format this code writes. Readers accept exactly version 1 (and,
/// within it, longer header and record sizes: fields appended later are skipped).
inline constexpr std::uint32_t kRoutingGraphFormatVersion = 1;

/// Fixed sizes of format version 1 (bytes); see schemas/routing-graph.md. A file may declare larger
/// header and record sizes (fields appended within version 1); readers skip the extra bytes.
inline constexpr std::uint32_t kRoutingGraphHeaderBytes = 96;
inline constexpr std::uint32_t kRoutingGraphNodeBytes = 40;
inline constexpr std::uint32_t kRoutingGraphEdgeBytes = 56;
inline constexpr std::uint32_t kRoutingGraphPointBytes = 32;

/// The header's checksum: 64-bit FNV-1a over every byte after the header. Pure.
CLEARROUTE_FORMAT_EXPORT std::uint64_t routingGraphChecksum(std::span<const std::uint8_t> payload);

/// What a graph node is in the road topology. Values are part of the format.
enum class NodeKind : std::uint8_t {
  Joint = 0,     ///< degree 2: where one way ends and another continues (or a closed way starts)
  Junction = 1,  ///< degree >= 3 (segment ends counted): shared by ways, or used twice by one way
  DeadEnd = 2,   ///< degree 1
  Boundary = 3,  ///< where the bake clipped a road at the edge of the baked area
};

/// Edge flag bits (GraphEdge::flags). Unknown bits are ignored by readers.
inline constexpr std::uint8_t kEdgeTunnel = 1;    ///< the road runs in a tunnel
inline constexpr std::uint8_t kEdgeBridge = 2;    ///< the road is on a bridge
inline constexpr std::uint8_t kEdgeOneway = 4;    ///< the road is one-way (no reverse edge exists)
inline constexpr std::uint8_t kEdgeReversed = 8;  ///< travel runs from the last stored point to the first

struct GraphNode {
  std::int64_t id = 0;  ///< OSM node id (> 0), or synthetic (< 0: clip points, OGR input vertices)
  Enu position;         ///< ENU metres
  NodeKind kind = NodeKind::Joint;
};

/// One directed edge: travel from `from` to `to` along points [pointOffset, pointOffset + pointCount)
/// (in reverse order when kEdgeReversed is set).
struct GraphEdge {
  std::uint32_t from = 0, to = 0;  ///< node indices
  double lengthM = 0;              ///< 3D length of the polyline in ENU metres
  RoadClass roadClass = RoadClass::Other;
  std::uint8_t flags = 0;
  std::uint32_t pointOffset = 0, pointCount = 0;  ///< pointCount >= 2; the ends are the nodes' positions
  std::int64_t wayId = 0;          ///< the OSM way (or OGR feature) it came from
  std::uint32_t nameOffset = 0, nameLength = 0;  ///< into RoutingGraph::strings
  std::uint32_t refOffset = 0, refLength = 0;

  [[nodiscard]] bool tunnel() const { return (flags & kEdgeTunnel) != 0; }
  [[nodiscard]] bool bridge() const { return (flags & kEdgeBridge) != 0; }
  [[nodiscard]] bool oneway() const { return (flags & kEdgeOneway) != 0; }
  [[nodiscard]] bool reversed() const { return (flags & kEdgeReversed) != 0; }
};

/// A decoded, validated routing graph. Plain value (copyable; offsets, not pointers); immutable
/// use is thread-safe.
struct CLEARROUTE_FORMAT_EXPORT RoutingGraph {
  std::uint32_t formatVersion = 0;
  Geodetic frameOrigin;  ///< the ENU frame's origin as recorded by the bake (NaN when not recorded)
  std::vector<GraphNode> nodes;
  std::vector<GraphEdge> edges;
  std::vector<Enu> points;
  std::vector<std::int64_t> pointIds;  ///< per point: its source node id (OSM, or synthetic < 0); 0: a mesh crossing
  std::string strings;   ///< UTF-8 names and refs, concatenated
  /// Out-edges of node i: outEdges[outOffsets[i] .. outOffsets[i + 1]) (edge indices). Built by the reader.
  std::vector<std::uint32_t> outOffsets;
  std::vector<std::uint32_t> outEdges;
  /// (id, node index) sorted by id; ids are unique. Built by the reader.
  std::vector<std::pair<std::int64_t, std::uint32_t>> idIndex;

  /// Node index of an id, if present. O(log n).
  [[nodiscard]] std::optional<std::uint32_t> findNode(std::int64_t id) const;
  [[nodiscard]] std::span<const std::uint32_t> outgoing(std::uint32_t node) const;
  [[nodiscard]] std::string_view name(const GraphEdge& e) const;
  [[nodiscard]] std::string_view ref(const GraphEdge& e) const;
  /// Point k (0 .. pointCount-1) of an edge in travel order, and its index into `points`.
  [[nodiscard]] const Enu& edgePoint(const GraphEdge& e, std::uint32_t k) const;
  [[nodiscard]] std::size_t edgePointIndex(const GraphEdge& e, std::uint32_t k) const;
};

/// Decodes and validates routing_graph.bin. Never throws: truncated, corrupt or inconsistent bytes
/// (bad magic or version, a count or offset out of range, a checksum mismatch, a non-finite value,
/// duplicate node ids) give errors. Safe on untrusted bytes.
CLEARROUTE_FORMAT_EXPORT Result<RoutingGraph> parseRoutingGraph(std::span<const std::uint8_t> bytes);

}  // namespace clearroute
