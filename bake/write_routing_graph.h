// Stage "write_routing_graph": the whole tileset's road network as one routing graph file,
// routing_graph.bin beside tileset.json, in the little-endian binary layout of
// schemas/routing-graph.md (read by clearroute::parseRoutingGraph, routing_graph.h).
//
// Every network node becomes a graph node, at its ENU position (the callback maps bake-CRS
// metres + height to the tileset ENU frame). Every network edge becomes one directed edge
// (oneway) or two (the reverse shares the polyline, flag kEdgeReversed). Edge lengths are the 3D
// lengths of the ENU polylines (true metres, not CRS grid metres). Heights must be draped first:
// a NaN height is written as 0 and counted in RoutingGraphReport::undrapedPoints.
#pragma once

#include "build_road_network.h"

#include <clearroute/geodesy.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <vector>

namespace clearroute::bake {

/// The file name inside the output directory.
inline constexpr const char* kRoutingGraphFileName = "routing_graph.bin";

/// Bake-CRS easting/northing (metres) and height (metres) to the tileset ENU frame.
using CrsToEnu = std::function<clearroute::Enu(double e, double n, double h)>;

struct RoutingGraphReport {
  std::int64_t nodes = 0;
  std::int64_t directedEdges = 0;
  std::int64_t points = 0;
  std::int64_t stringBytes = 0;
  std::int64_t undrapedPoints = 0;  ///< points (and nodes) written with height 0 because it was NaN
  std::uint64_t bytes = 0;
};

/// The file's bytes. `frameOrigin` (the ENU frame's origin) is recorded in the header if given.
/// Throws BakeError(BadData) when the network exceeds the format's 32-bit counts.
std::vector<std::uint8_t> encodeRoutingGraph(const RoadNetwork& network, const CrsToEnu& toEnu,
                                             const std::optional<Geodetic>& frameOrigin = {},
                                             RoutingGraphReport* report = nullptr);

/// Encodes and writes `file` atomically (writeFileAtomically). Throws BakeError (OutputUnwritable).
RoutingGraphReport writeRoutingGraph(const std::filesystem::path& file, const RoadNetwork& network,
                                     const CrsToEnu& toEnu, const std::optional<Geodetic>& frameOrigin = {});

}  // namespace clearroute::bake
