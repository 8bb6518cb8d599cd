// The one reader of routing_graph.bin (schemas/routing-graph.md). Safe on untrusted bytes: every
// count, offset and length is checked before use, with overflow-safe arithmetic, and no
// exception escapes.
#include <clearroute/routing_graph.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>

namespace clearroute {
namespace {

/// Little-endian reads at fixed offsets. Callers check bounds first.
std::uint64_t le(const std::uint8_t* p, int n) {
  std::uint64_t v = 0;
  for (int k = 0; k < n; ++k) v |= static_cast<std::uint64_t>(p[k]) << (8 * k);
  return v;
}
std::uint32_t u32(const std::uint8_t* p) { return static_cast<std::uint32_t>(le(p, 4)); }
std::uint64_t u64(const std::uint8_t* p) { return le(p, 8); }
std::int64_t i64(const std::uint8_t* p) { return static_cast<std::int64_t>(le(p, 8)); }
double f64(const std::uint8_t* p) { return std::bit_cast<double>(le(p, 8)); }

bool finite3(const Enu& p) { return std::isfinite(p.e) && std::isfinite(p.n) && std::isfinite(p.u); }

void parseInto(std::span<const std::uint8_t> bytes, Result<RoutingGraph>& result) {
  ErrorList& err = result.errors;
  constexpr const char* kWhat = "routing graph: ";
  if (bytes.size() < 16) {
    err.addError(std::string(kWhat) + "file too short (" + std::to_string(bytes.size()) + " bytes)");
    return;
  }
  const std::uint8_t* b = bytes.data();
  if (std::memcmp(b, "CRGRAPH\0", 8) != 0) {
    err.addError(std::string(kWhat) + "bad magic (not a clearroute routing graph)");
    return;
  }
  RoutingGraph g;
  g.formatVersion = u32(b + 8);
  if (g.formatVersion != kRoutingGraphFormatVersion) {
    err.addError(std::string(kWhat) + "format version " + std::to_string(g.formatVersion) +
                 (g.formatVersion > kRoutingGraphFormatVersion ? " is newer than" : " is not supported by") +
                 " this reader (" + std::to_string(kRoutingGraphFormatVersion) + ")");
    return;
  }
  const std::uint32_t headerBytes = u32(b + 12);
  if (headerBytes < kRoutingGraphHeaderBytes || bytes.size() < kRoutingGraphHeaderBytes || headerBytes > bytes.size()) {
    err.addError(std::string(kWhat) + "truncated or invalid header");
    return;
  }
  const std::uint32_t nodeBytes = u32(b + 16), edgeBytes = u32(b + 20), pointBytes = u32(b + 24);
  if (nodeBytes < kRoutingGraphNodeBytes || edgeBytes < kRoutingGraphEdgeBytes || pointBytes < kRoutingGraphPointBytes) {
    err.addError(std::string(kWhat) + "record sizes smaller than format version 1's");
    return;
  }
  const std::uint64_t nodeCount = u64(b + 32), edgeCount = u64(b + 40), pointCount = u64(b + 48),
                      stringBytes = u64(b + 56);
  g.frameOrigin = {f64(b + 64), f64(b + 72), f64(b + 80)};
  const std::uint64_t checksum = u64(b + 88);

  constexpr std::uint64_t kMax32 = std::numeric_limits<std::uint32_t>::max();
  if (nodeCount >= kMax32 || edgeCount > kMax32 || pointCount > kMax32 || stringBytes > kMax32) {
    err.addError(std::string(kWhat) + "counts exceed format version 1's limits");
    return;
  }
  // Section sizes against what is left. No overflow: counts and record sizes are below 2^32,
  // so each product fits in 64 bits, and `need` never exceeds `available`.
  const std::uint64_t available = bytes.size() - headerBytes;
  std::uint64_t need = 0;
  for (const auto& [count, size] : std::array<std::pair<std::uint64_t, std::uint64_t>, 4>{
           {{nodeCount, nodeBytes}, {edgeCount, edgeBytes}, {pointCount, pointBytes}, {stringBytes, 1}}}) {
    if (count * size > available - need) {
      err.addError(std::string(kWhat) + "truncated: the counts need more bytes than the file has");
      return;
    }
    need += count * size;
  }
  if (need != available) {
    err.addError(std::string(kWhat) + "size mismatch: " + std::to_string(available - need) + " trailing bytes");
    return;
  }
  if (routingGraphChecksum(bytes.subspan(headerBytes)) != checksum) {
    err.addError(std::string(kWhat) + "checksum mismatch (corrupt file)");
    return;
  }

  const std::uint8_t* p = b + headerBytes;
  g.nodes.resize(nodeCount);
  for (std::uint64_t k = 0; k < nodeCount; ++k, p += nodeBytes) {
    GraphNode& n = g.nodes[k];
    n.id = i64(p);
    n.position = {f64(p + 8), f64(p + 16), f64(p + 24)};
    const std::uint8_t kind = p[32];
    n.kind = kind <= static_cast<std::uint8_t>(NodeKind::Boundary) ? static_cast<NodeKind>(kind) : NodeKind::Joint;
    if (!finite3(n.position)) {
      err.addError(std::string(kWhat) + "node " + std::to_string(k) + " has a non-finite position");
      return;
    }
  }
  g.edges.resize(edgeCount);
  for (std::uint64_t k = 0; k < edgeCount; ++k, p += edgeBytes) {
    GraphEdge& e = g.edges[k];
    e.wayId = i64(p);
    e.lengthM = f64(p + 8);
    e.from = u32(p + 16);
    e.to = u32(p + 20);
    e.pointOffset = u32(p + 24);
    e.pointCount = u32(p + 28);
    e.nameOffset = u32(p + 32);
    e.nameLength = u32(p + 36);
    e.refOffset = u32(p + 40);
    e.refLength = u32(p + 44);
    const std::uint8_t cls = p[48];
    e.roadClass = cls <= static_cast<std::uint8_t>(RoadClass::TertiaryLink) ? static_cast<RoadClass>(cls) : RoadClass::Other;
    e.flags = p[49];
    const std::string at = std::string(kWhat) + "edge " + std::to_string(k) + ": ";
    if (e.from >= nodeCount || e.to >= nodeCount) {
      err.addError(at + "node index out of range");
      return;
    }
    if (e.pointCount < 2 || e.pointOffset > pointCount || e.pointCount > pointCount - e.pointOffset) {
      err.addError(at + "polyline out of range");
      return;
    }
    if (static_cast<std::uint64_t>(e.nameOffset) + e.nameLength > stringBytes ||
        static_cast<std::uint64_t>(e.refOffset) + e.refLength > stringBytes) {
      err.addError(at + "string out of range");
      return;
    }
    if (!std::isfinite(e.lengthM) || e.lengthM < 0) {
      err.addError(at + "invalid length");
      return;
    }
  }
  g.points.resize(pointCount);
  g.pointIds.resize(pointCount);
  for (std::uint64_t k = 0; k < pointCount; ++k, p += pointBytes) {
    g.points[k] = {f64(p), f64(p + 8), f64(p + 16)};
    g.pointIds[k] = i64(p + 24);
    if (!finite3(g.points[k])) {
      err.addError(std::string(kWhat) + "point " + std::to_string(k) + " is not finite");
      return;
    }
  }
  g.strings.assign(reinterpret_cast<const char*>(p), stringBytes);

  // Node id index (ids must be unique) and the out-edge index.
  g.idIndex.resize(g.nodes.size());
  for (std::uint32_t k = 0; k < g.nodes.size(); ++k) g.idIndex[k] = {g.nodes[k].id, k};
  std::sort(g.idIndex.begin(), g.idIndex.end());
  for (std::size_t k = 1; k < g.idIndex.size(); ++k)
    if (g.idIndex[k].first == g.idIndex[k - 1].first) {
      err.addError(std::string(kWhat) + "duplicate node id " + std::to_string(g.idIndex[k].first));
      return;
    }
  // Polyline ends sit on the edge's nodes (exactly: the writer copies them).
  for (std::size_t k = 0; k < g.edges.size(); ++k) {
    const GraphEdge& e = g.edges[k];
    const Enu& first = g.edgePoint(e, 0);
    const Enu& last = g.edgePoint(e, e.pointCount - 1);
    const Enu& a = g.nodes[e.from].position;
    const Enu& z = g.nodes[e.to].position;
    if (first.e != a.e || first.n != a.n || first.u != a.u || last.e != z.e || last.n != z.n || last.u != z.u ||
        g.pointIds[g.edgePointIndex(e, 0)] != g.nodes[e.from].id ||
        g.pointIds[g.edgePointIndex(e, e.pointCount - 1)] != g.nodes[e.to].id) {
      err.addError(std::string(kWhat) + "edge " + std::to_string(k) + ": polyline ends are not at its nodes");
      return;
    }
  }

  g.outOffsets.assign(g.nodes.size() + 1, 0);
  for (const auto& e : g.edges) ++g.outOffsets[e.from + 1];
  for (std::size_t k = 1; k < g.outOffsets.size(); ++k) g.outOffsets[k] += g.outOffsets[k - 1];
  g.outEdges.resize(g.edges.size());
  std::vector<std::uint32_t> fill(g.outOffsets.begin(), g.outOffsets.end() - 1);
  for (std::uint32_t k = 0; k < g.edges.size(); ++k) g.outEdges[fill[g.edges[k].from]++] = k;

  result.value = std::move(g);
}

}  // namespace

std::uint64_t routingGraphChecksum(std::span<const std::uint8_t> payload) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const std::uint8_t c : payload) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

std::optional<std::uint32_t> RoutingGraph::findNode(std::int64_t id) const {
  const auto it = std::lower_bound(idIndex.begin(), idIndex.end(), std::make_pair(id, std::uint32_t{0}));
  if (it == idIndex.end() || it->first != id) return std::nullopt;
  return it->second;
}

std::span<const std::uint32_t> RoutingGraph::outgoing(std::uint32_t node) const {
  if (static_cast<std::size_t>(node) + 1 >= outOffsets.size()) return {};
  return std::span<const std::uint32_t>(outEdges).subspan(outOffsets[node], outOffsets[node + 1] - outOffsets[node]);
}

std::string_view RoutingGraph::name(const GraphEdge& e) const {
  return std::string_view(strings).substr(std::min<std::size_t>(e.nameOffset, strings.size()), e.nameLength);
}

std::string_view RoutingGraph::ref(const GraphEdge& e) const {
  return std::string_view(strings).substr(std::min<std::size_t>(e.refOffset, strings.size()), e.refLength);
}

std::size_t RoutingGraph::edgePointIndex(const GraphEdge& e, std::uint32_t k) const {
  const std::uint32_t i = e.reversed() ? e.pointCount - 1 - k : k;
  return static_cast<std::size_t>(e.pointOffset) + i;
}

const Enu& RoutingGraph::edgePoint(const GraphEdge& e, std::uint32_t k) const { return points[edgePointIndex(e, k)]; }

Result<RoutingGraph> parseRoutingGraph(std::span<const std::uint8_t> bytes) {
  Result<RoutingGraph> result;
  try {
    parseInto(bytes, result);
  } catch (const std::exception& e) {
    result.value.reset();
    result.errors.addError(std::string("routing graph: ") + e.what());
  }
  if (result.errors.hasErrors()) result.value.reset();
  return result;
}

}  // namespace clearroute
