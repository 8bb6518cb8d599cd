// libFuzzer harness: the routing-graph reader (parseRoutingGraph, routing_graph.h) and routing on
// what it accepts. The file's checksum would stop nearly every mutation at the door, so when the
// first byte is odd the harness writes the right checksum into the rest before parsing; when it
// is even the bytes are parsed as they are (the checksum path itself).
#include <clearroute/route.h>
#include <clearroute/routing_graph.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  std::vector<std::uint8_t> bytes(data + 1, data + size);
  if ((data[0] & 1) != 0 && bytes.size() >= clearroute::kRoutingGraphHeaderBytes) {
    std::uint32_t header = 0;
    std::memcpy(&header, bytes.data() + 12, 4);  // little-endian, as the format
    if (header >= clearroute::kRoutingGraphHeaderBytes && header <= bytes.size()) {
      const std::uint64_t sum = clearroute::routingGraphChecksum(std::span(bytes).subspan(header));
      std::memcpy(bytes.data() + 88, &sum, 8);
    }
  }
  const auto graph = clearroute::parseRoutingGraph(bytes);
  if (!graph.ok() || graph.value->nodes.empty()) return 0;
  const auto& nodes = graph.value->nodes;
  (void)clearroute::findRoute(*graph.value, nodes.front().id, nodes.back().id);
  (void)clearroute::nearestNode(*graph.value, nodes[nodes.size() / 2].position);
  return 0;
}
