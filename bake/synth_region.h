// clearroute-synth: the deterministic synthetic mountain region used by the demo and by the
// large-DEM benchmark. See data/synthetic/README.md for the region and what its roads show.
//
// Frames and units: every coordinate here is WGS 84 / UTM zone 31N (EPSG:32631), easting and
// northing in metres; heights are metres above the (notional) geoid. The terrain is a pure
// function of (easting, northing) that repeats every kTileSizeM in both directions, so a DEM of
// any size shows the same pattern continued. The road network lies in the first tile: the square
// of side kTileSizeM whose north-west corner is (kOriginEastingM, kOriginNorthingM).
//
// Determinism: no clocks, no std random engines, no threads. Outputs are byte-identical across
// runs on one machine; across platforms heights may differ in the last float bit, because they
// go through the C library's sin, exp and tanh.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace clearroute::synth {

inline constexpr int kEpsg = 32631;                    ///< WGS 84 / UTM zone 31N
inline constexpr double kOriginEastingM = 380000.0;    ///< west edge of every DEM written
inline constexpr double kOriginNorthingM = 4700000.0;  ///< north edge of every DEM written
inline constexpr double kTileSizeM = 32000.0;          ///< period of the terrain pattern, metres

/// Hairpin definition shared by routes.json and the tests: a heading reversal of more than
/// kHairpinMinTurnDeg within kHairpinMaxPathM of road (path length between segment midpoints).
inline constexpr double kHairpinMinTurnDeg = 150.0;
inline constexpr double kHairpinMaxPathM = 150.0;

/// What clearroute-synth writes. The default is the demo region: 640 x 640 cells of 50 m (32 km).
struct SynthOptions {
  int cells = 640;       ///< raster width and height in cells
  double spacingM = 50;  ///< cell size in metres (square cells)
  bool roads = true;     ///< also write roads.osm and routes.json
};

/// A failure to write one output file. what() is "file: problem".
class SynthError : public std::runtime_error {
 public:
  SynthError(const std::filesystem::path& file, const std::string& problem)
      : std::runtime_error(file.string() + ": " + problem), file_(file) {}
  [[nodiscard]] const std::filesystem::path& file() const { return file_; }

 private:
  std::filesystem::path file_;
};

/// Terrain height in metres at a UTM 31N position (metres). Always within [800, 2900].
/// Includes the road benches and hairpin platforms carved along the road network. Thread-safe:
/// its tables and the network are built once, on first use.
double terrainHeight(double eastingM, double northingM);

/// OSM tags, in the order they are written.
using Tags = std::vector<std::pair<std::string, std::string>>;

/// A road vertex. `elevationM` is the road surface height the network was designed with; the
/// terrain is carved to it, so terrainHeight at the node is within 2 m of it (inside the tunnel
/// the rock is more than 20 m above it).
struct RoadNode {
  std::int64_t id = 0;  ///< OSM node id (index + 1)
  double eastingM = 0, northingM = 0, elevationM = 0;
};

/// An OSM way: node indices into RoadNetwork::nodes, in drawing order, and its OSM tags.
struct RoadWay {
  std::int64_t id = 0;  ///< OSM way id (index + 1)
  std::vector<std::size_t> nodes;
  Tags tags;
  bool tunnel = false;  ///< true for the tunnel way; the terrain is not carved along it
};

/// A route for routes.json: a node path along the network (node indices), start to end.
struct Route {
  int id = 0;
  std::string name;
  std::vector<std::size_t> nodes;
};

/// The synthetic road network of the first tile. Ways share node indices at junctions.
struct RoadNetwork {
  std::vector<RoadNode> nodes;
  std::vector<RoadWay> ways;
  std::vector<std::pair<std::size_t, Tags>> nodeTags;  ///< tagged nodes (node index, tags)
  Route passRoute;                                     ///< valley junction -> over the col -> the northern valley
};

/// The network, built once on first use (thread-safe) and never changed afterwards.
const RoadNetwork& roadNetwork();

/// 2D points (easting, northing) in metres of `route`, in order.
std::vector<std::array<double, 2>> routePoints(const RoadNetwork& net, const Route& route);

/// Sum of 2D segment lengths of a polyline, metres.
double polylineLengthM(std::span<const std::array<double, 2>> points);

/// Number of hairpins along a polyline, by the kHairpin* definition above. A turn is counted once:
/// after a hairpin is found the scan resumes at the segment that completed the reversal.
int countHairpins(std::span<const std::array<double, 2>> points);

/// What writeDem produced.
struct DemSummary {
  int width = 0, height = 0;  ///< cells
  double minM = 0, maxM = 0;  ///< height range written, metres
  bool compressed = false;    ///< DEFLATE (only up to kMaxCompressedCells cells a side)
};

/// Above this many cells a side the DEM is written uncompressed, because DEFLATE would dominate
/// the time of the large-DEM benchmark.
inline constexpr int kMaxCompressedCells = 4000;

/// Throws SynthError naming `file` when --cells is outside 1 .. 50000 or --spacing outside
/// 0.1 .. 10000 m (writeDem and checkRoadsInsideDem check the same).
void validate(const SynthOptions& options, const std::filesystem::path& file);

/// Writes the DEM as a tiled (256 x 256) Float32 GeoTIFF in EPSG:32631, north-up, pixel-is-area:
/// cell (col, row) covers [E0 + col*s, E0 + (col+1)*s] x [N0 - (row+1)*s, N0 - row*s] and holds
/// terrainHeight at its centre. Streams 256-row strips, so memory does not grow with the size.
/// Writes `file` + ".partial" and renames it into place. Throws SynthError.
DemSummary writeDem(const SynthOptions& options, const std::filesystem::path& file);

/// The network as OSM XML 0.6 (generator "clearroute-synth"), lat/lon WGS 84 with 7 decimals.
std::string osmXml(const RoadNetwork& net);

/// routes.json: {"routes":[{id, name, start_node, end_node, length_m, hairpins}]}; node ids are
/// OSM ids, length_m the 2D length in UTM metres.
std::string routesJson(const RoadNetwork& net);

/// Writes `text` to `file` atomically (temporary name, then rename). Throws SynthError.
void writeTextFile(const std::filesystem::path& file, const std::string& text);

/// Throws SynthError naming `file` unless every road node lies inside a DEM written with `options`.
void checkRoadsInsideDem(const SynthOptions& options, const std::filesystem::path& file);

}  // namespace clearroute::synth
