// Stage "read_roads": read the road input (OpenStreetMap or any OGR line layer) and keep the
// drivable ways, in WGS84 longitude/latitude degrees, with node ids so that junctions are exact.
//
// Inputs, chosen by file name:
//   *.osm, *.osm.pbf, *.pbf, *.osm.bz2, *.osm.gz, *.o5m  libosmium, two passes (ways, then only the
//       nodes those ways use). Node ids are the OSM node ids (> 0); a way node missing from the
//       file is dropped from its way (counted in RoadReadStats::nodeRefsMissing). A node whose
//       location is invalid (latitude beyond +-90, longitude beyond +-180, not a number) drops
//       every way that uses it, with a warning. A node id given twice with other coordinates and
//       a way id given twice are warnings: the first node and the first way win.
//       Only files on disk (libosmium reads .osm.gz and .osm.bz2 itself), no /vsi paths.
//   anything else  GDAL/OGR vector data (GeoJSON, GeoPackage, Shapefile, ...; /vsi paths such as
//       /vsizip/roads.zip/roads.shp too): every LineString or
//       MultiLineString feature of every layer (other geometries are skipped). Attributes used if
//       present: highway, oneway, junction, tunnel, bridge, name, ref, and osm_id or id (else the
//       FID) as the way id. A layer without a "highway" field keeps all its lines (class Other).
//       Vertices get synthetic node ids (< 0). End points closer than kCoincidentM (1 cm) are one
//       node, and so is an interior vertex within 1 cm of an end point (an un-noded T junction).
//       Interior vertices never merge with each other: crossing lines without a shared end point
//       are over/under-passes, as in OSM.
// Kept ways: tag highway in RoadReadOptions::highwayClasses (default: the car classes below) and
// not area=yes. Attributes:
//   oneway  yes/1/true: as digitised; -1/reverse: against it (the node list is then reversed, so
//           every oneway way runs in its driving direction, and `reversed` records it); no/false/0:
//           two-way; empty: implied oneway for motorway, motorway_link and junction=roundabout or
//           junction=circular; anything else (reversible, alternating): two-way.
//   tunnel, bridge  any value other than no/false/0 (yes, building_passage, viaduct, ...) is true.
// Consecutive repeats of a node in a way are removed; ways left with fewer than 2 nodes are dropped.
//
// The OSM passes are readOsmWays(), a generic libosmium way reader that other tools (the
// panorama's pistes and lifts) share: readRoads is readOsmWays with a highway selector.
//
// Errors: BakeError with stage "read_roads" and the file: InputMissing (no such file),
// RoadsUnreadable (not a readable OSM or vector file, corrupt PBF/XML, a directory, a FIFO or
// device, an OSM file behind a /vsi path), RoadsNoCrs (an OGR line
// layer without a spatial reference), RoadsEmpty (an empty file, or no kept way at all).
// isRoadInputError(code) is true for all four, so the bake can downgrade them to warnings
// (the terrain bake is not lost); tryReadRoads() returns the error instead of throwing it.
#pragma once

#include "bake_error.h"

#include <clearroute/routing_graph.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace clearroute::bake {

/// Two OGR end points closer than this (metres) are the same node.
inline constexpr double kCoincidentM = 0.01;

/// The highway classes kept by default: drivable by car.
std::vector<std::string> defaultCarHighwayClasses();

/// Every highway=* value --road-classes accepts: the car classes, then the other OSM highway
/// values of ways (track, road, busway, bus_guideway, escape, raceway, pedestrian, footway,
/// cycleway, bridleway, path, steps), which become RoadClass::Other.
std::vector<std::string> knownHighwayClasses();

struct RoadReadOptions {
  std::vector<std::string> highwayClasses = defaultCarHighwayClasses();  ///< highway=* values to keep
};

/// A road node (and readOsmWays' node): WGS84 degrees. id > 0: OSM node id; id < 0: synthetic (OGR input).
struct RoadNode {
  std::int64_t id = 0;
  double lonDeg = 0, latDeg = 0;
};

/// Tag key -> value of one OSM way, only the keys a query asks for (a key absent from the way is
/// absent here). std::less<> lets callers look up a key given as a C string without a copy.
using OsmTags = std::map<std::string, std::string, std::less<>>;

/// What readOsmWays keeps.
struct OsmWayQuery {
  std::vector<std::string> keys;                    ///< the tag keys read from every way
  std::function<bool(const OsmTags& tags)> select;  ///< the way's `keys` tags -> keep it; must not throw
};

/// One selected way.
struct OsmWay {
  std::int64_t id = 0;                ///< OSM way id
  OsmTags tags;                       ///< its values of OsmWayQuery::keys
  std::vector<std::uint32_t> nodes;   ///< indices into OsmWaySet::nodes, in the file's order (repeats kept)
};

/// The selected ways of one OSM file.
struct OsmWaySet {
  std::vector<RoadNode> nodes;        ///< the nodes of the selected ways found in the file (OSM ids, WGS84
                                      ///< degrees), each once, in order of first use by the ways
  std::vector<OsmWay> ways;           ///< in file order
  std::int64_t waysRead = 0;          ///< every way of the file
  std::int64_t nodeRefsMissing = 0;   ///< way node refs without a node in the file (dropped from `nodes`)
  std::int64_t nodesDuplicated = 0;   ///< nodes of the selected ways given again with other coordinates (first kept)
  std::int64_t waysDuplicated = 0;    ///< selected ways whose id an earlier selected way has (dropped)
  std::int64_t nodesInvalid = 0;      ///< nodes of the selected ways with an invalid location
  std::int64_t waysInvalidNode = 0;   ///< selected ways dropped because they use such a node
  std::int64_t firstInvalidNode = 0;  ///< the id of the first of them, for messages
};

/// Reads the ways of an OSM file (PBF, XML, o5m; libosmium picks by the name) that `query.select`
/// keeps, in two passes: the ways, then the locations of only the nodes those ways use. `select`
/// is called once per way, in file order, on the calling thread. Duplicate way ids: the first is
/// kept. Duplicate node ids: the first location is kept. A way that uses a node with an invalid
/// location is dropped (an XML file whose coordinates libosmium cannot parse at all, lat="1000"
/// or lat="nan", has its nodes read again by a tolerant expat pass). Reentrant (each call opens its
/// own readers). Throws BakeError with `stage` and the file: InputMissing (no such file),
/// RoadsUnreadable (a directory, a FIFO or device, a /vsi path, or libosmium cannot parse it),
/// Internal (out of memory).
OsmWaySet readOsmWays(const std::filesystem::path& path, const OsmWayQuery& query, const std::string& stage);

/// Whether a file name is one libosmium reads (.osm, .osm.pbf, .pbf, .osm.bz2, .osm.gz, .o5m; any
/// case); other road files go through OGR. Pure.
bool isOsmFile(const std::filesystem::path& path);

struct RoadWay {
  std::int64_t id = 0;                ///< OSM way id, or the OGR feature's osm_id/id/FID
  std::string highway;                ///< the highway=* value ("" when the layer has none)
  RoadClass roadClass = RoadClass::Other;
  std::string name, ref;
  bool oneway = false;                ///< one direction only: the order of `nodes`
  bool reversed = false;              ///< oneway=-1: `nodes` is the reverse of the source order
  bool tunnel = false, bridge = false;
  std::vector<std::uint32_t> nodes;   ///< indices into RoadSet::nodes, in driving order if oneway
};

struct RoadReadStats {
  std::int64_t waysRead = 0;          ///< ways (OSM) or line parts (OGR) seen
  std::int64_t waysKept = 0;
  std::int64_t waysOtherClass = 0;    ///< dropped: highway not in the kept list (or absent, OSM)
  std::int64_t waysDegenerate = 0;    ///< dropped: fewer than 2 distinct nodes
  std::int64_t nodeRefsMissing = 0;   ///< OSM way node refs without a node in the file
  std::int64_t verticesMerged = 0;    ///< OGR vertices merged into a coincident end point
  std::int64_t nodesDuplicated = 0;   ///< OSM: node ids given again with other coordinates (first kept)
  std::int64_t waysDuplicated = 0;    ///< OSM: kept-class way ids given again (later ones dropped)
  std::int64_t nodesInvalid = 0;      ///< OSM: nodes with an invalid location
  std::int64_t waysInvalidNode = 0;   ///< OSM: kept-class ways dropped because they use such a node
};

/// The kept roads of one input file.
struct RoadSet {
  std::string source;                 ///< the file, for messages
  std::string format;                 ///< "osm" or "ogr:<GDAL driver>"
  bool hasOsmNodeIds = false;
  std::vector<RoadNode> nodes;        ///< every node used by a kept way, each once
  std::vector<RoadWay> ways;
  RoadReadStats stats;
  std::vector<std::string> warnings;  ///< non-fatal problems (missing nodes, skipped layers)
};

/// Reads `path`. Throws BakeError (see the header comment for the codes).
RoadSet readRoads(const std::filesystem::path& path, const RoadReadOptions& options = {});

/// readRoads without the throw: exactly one of `roads` and `error` is set.
struct RoadReadOutcome {
  std::optional<RoadSet> roads;
  std::optional<BakeError> error;
};
RoadReadOutcome tryReadRoads(const std::filesystem::path& path, const RoadReadOptions& options = {});

/// True for the exit codes of a road input problem (InputMissing from read_roads counts only
/// together with stage() == "read_roads"): RoadsUnreadable, RoadsNoCrs, RoadsEmpty.
bool isRoadInputError(ExitCode code);

/// OSM oneway/tunnel/bridge value parsing, shared with the tests. Pure.
/// onewayDirection: +1 as digitised, -1 reversed, 0 two-way, given the highway and junction tags.
int onewayDirection(const std::string& oneway, const std::string& highway, const std::string& junction);
bool tagIsTrue(const std::string& value);  ///< tunnel/bridge: set and not no/false/0

}  // namespace clearroute::bake
