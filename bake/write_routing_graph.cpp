#include "write_routing_graph.h"

#include "bake_error.h"
#include "write_file.h"

#include <clearroute/routing_graph.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <unordered_map>

namespace clearroute::bake {
namespace {

constexpr const char* kStage = "write_routing_graph";

/// Little-endian appender.
class Writer {
 public:
  explicit Writer(std::vector<std::uint8_t>& out) : out_(out) {}
  void u8(std::uint8_t v) { out_.push_back(v); }
  void u16(std::uint16_t v) { le(v, 2); }
  void u32(std::uint32_t v) { le(v, 4); }
  void u64(std::uint64_t v) { le(v, 8); }
  void i64(std::int64_t v) { le(static_cast<std::uint64_t>(v), 8); }
  void f64(double v) { le(std::bit_cast<std::uint64_t>(v), 8); }
  void bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    out_.insert(out_.end(), b, b + n);
  }

 private:
  void le(std::uint64_t v, int n) {
    for (int k = 0; k < n; ++k) out_.push_back(static_cast<std::uint8_t>(v >> (8 * k)));
  }
  std::vector<std::uint8_t>& out_;
};

struct Strings {
  std::string table;
  std::unordered_map<std::string, std::uint32_t> offsets;
  std::uint32_t add(const std::string& s) {
    if (s.empty()) return 0;
    if (const auto it = offsets.find(s); it != offsets.end()) return it->second;
    const auto offset = static_cast<std::uint32_t>(table.size());
    table += s;
    offsets.emplace(s, offset);
    return offset;
  }
};

double distance3(const Enu& a, const Enu& b) {
  const double dx = b.e - a.e, dy = b.n - a.n, dz = b.u - a.u;
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

}  // namespace

std::vector<std::uint8_t> encodeRoutingGraph(const RoadNetwork& network, const CrsToEnu& toEnu,
                                             const std::optional<Geodetic>& frameOrigin, RoutingGraphReport* report) {
  RoutingGraphReport rep;
  constexpr std::uint64_t kMax32 = std::numeric_limits<std::uint32_t>::max();
  auto height = [&](double h) {
    if (std::isfinite(h)) return h;
    ++rep.undrapedPoints;
    return 0.0;
  };

  std::vector<Enu> nodeEnu(network.nodes.size());
  for (std::size_t k = 0; k < network.nodes.size(); ++k) {
    const auto& n = network.nodes[k];
    nodeEnu[k] = toEnu(n.easting, n.northing, height(n.heightM));
  }

  // Points: each network edge's polyline once; its ends are its nodes' positions exactly.
  std::vector<Enu> points;
  std::vector<std::int64_t> pointIds;
  std::vector<std::uint64_t> firstPoint(network.edges.size());
  std::vector<double> lengths(network.edges.size());
  std::uint64_t directed = 0;
  for (std::size_t e = 0; e < network.edges.size(); ++e) {
    const auto& edge = network.edges[e];
    firstPoint[e] = points.size();
    const std::size_t m = edge.points.size();
    for (std::size_t k = 0; k < m; ++k) {
      if (k == 0) {
        points.push_back(nodeEnu[edge.from]);
        pointIds.push_back(network.nodes[edge.from].id);
      } else if (k + 1 == m) {
        points.push_back(nodeEnu[edge.to]);
        pointIds.push_back(network.nodes[edge.to].id);
      } else {
        const auto& p = edge.points[k];
        points.push_back(toEnu(p.easting, p.northing, height(p.heightM)));
        pointIds.push_back(p.nodeId);
      }
    }
    double len = 0;
    for (std::size_t k = firstPoint[e] + 1; k < points.size(); ++k) len += distance3(points[k - 1], points[k]);
    lengths[e] = len;
    directed += edge.oneway ? 1 : 2;
  }
  if (network.nodes.size() > kMax32 - 1 || directed > kMax32 || points.size() > kMax32)
    throw BakeError(ExitCode::BadData, kStage, kRoutingGraphFileName, "the road network is too large for format version 1");

  Strings strings;
  std::vector<std::uint8_t> out;
  out.reserve(kRoutingGraphHeaderBytes + network.nodes.size() * kRoutingGraphNodeBytes +
              directed * kRoutingGraphEdgeBytes + points.size() * kRoutingGraphPointBytes);
  out.resize(kRoutingGraphHeaderBytes);  // filled last
  Writer w(out);

  for (std::size_t k = 0; k < network.nodes.size(); ++k) {
    w.i64(network.nodes[k].id);
    w.f64(nodeEnu[k].e);
    w.f64(nodeEnu[k].n);
    w.f64(nodeEnu[k].u);
    w.u8(static_cast<std::uint8_t>(network.nodes[k].kind));
    for (int pad = 0; pad < 7; ++pad) w.u8(0);
  }
  for (std::size_t e = 0; e < network.edges.size(); ++e) {
    const auto& edge = network.edges[e];
    const std::uint32_t nameOffset = strings.add(edge.name);
    const std::uint32_t refOffset = strings.add(edge.ref);
    std::uint8_t flags = 0;
    if (edge.tunnel) flags |= kEdgeTunnel;
    if (edge.bridge) flags |= kEdgeBridge;
    if (edge.oneway) flags |= kEdgeOneway;
    for (int dir = 0; dir < (edge.oneway ? 1 : 2); ++dir) {
      w.i64(edge.wayId);
      w.f64(lengths[e]);
      w.u32(dir == 0 ? edge.from : edge.to);
      w.u32(dir == 0 ? edge.to : edge.from);
      w.u32(static_cast<std::uint32_t>(firstPoint[e]));
      w.u32(static_cast<std::uint32_t>(edge.points.size()));
      w.u32(nameOffset);
      w.u32(static_cast<std::uint32_t>(edge.name.size()));
      w.u32(refOffset);
      w.u32(static_cast<std::uint32_t>(edge.ref.size()));
      w.u8(static_cast<std::uint8_t>(edge.roadClass));
      w.u8(dir == 0 ? flags : static_cast<std::uint8_t>(flags | kEdgeReversed));
      w.u16(0);
      w.u32(0);
    }
  }
  for (std::size_t k = 0; k < points.size(); ++k) {
    w.f64(points[k].e);
    w.f64(points[k].n);
    w.f64(points[k].u);
    w.i64(pointIds[k]);
  }
  if (strings.table.size() > kMax32)
    throw BakeError(ExitCode::BadData, kStage, kRoutingGraphFileName, "the road names are too large for format version 1");
  w.bytes(strings.table.data(), strings.table.size());

  // Header.
  std::vector<std::uint8_t> header;
  Writer h(header);
  h.bytes("CRGRAPH\0", 8);
  h.u32(kRoutingGraphFormatVersion);
  h.u32(kRoutingGraphHeaderBytes);
  h.u32(kRoutingGraphNodeBytes);
  h.u32(kRoutingGraphEdgeBytes);
  h.u32(kRoutingGraphPointBytes);
  h.u32(0);
  h.u64(network.nodes.size());
  h.u64(directed);
  h.u64(points.size());
  h.u64(strings.table.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  h.f64(frameOrigin ? frameOrigin->latDeg : nan);
  h.f64(frameOrigin ? frameOrigin->lonDeg : nan);
  h.f64(frameOrigin ? frameOrigin->heightM : nan);
  h.u64(routingGraphChecksum(std::span<const std::uint8_t>(out).subspan(kRoutingGraphHeaderBytes)));
  std::memcpy(out.data(), header.data(), kRoutingGraphHeaderBytes);

  rep.nodes = static_cast<std::int64_t>(network.nodes.size());
  rep.directedEdges = static_cast<std::int64_t>(directed);
  rep.points = static_cast<std::int64_t>(points.size());
  rep.stringBytes = static_cast<std::int64_t>(strings.table.size());
  rep.bytes = out.size();
  if (report) *report = rep;
  return out;
}

RoutingGraphReport writeRoutingGraph(const std::filesystem::path& file, const RoadNetwork& network,
                                     const CrsToEnu& toEnu, const std::optional<Geodetic>& frameOrigin) {
  RoutingGraphReport report;
  const auto bytes = encodeRoutingGraph(network, toEnu, frameOrigin, &report);
  writeFileAtomically(file, bytes);
  return report;
}

}  // namespace clearroute::bake
