// Hand-built road sets for the road network and routing tests, in plain metres.
#pragma once

#include "read_roads.h"

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace clearroute::test {

/// Identity "projection": the longitude/latitude fields are used directly as metres.
inline bool identityProjection(double lon, double lat, double& e, double& n) {
  e = lon;
  n = lat;
  return true;
}

/// A RoadSet built node by node and way by way, nodes referred to by id.
struct RoadSetBuilder {
  bake::RoadSet set;
  std::map<std::int64_t, std::uint32_t> index;

  void node(std::int64_t id, double e, double n) {
    index[id] = static_cast<std::uint32_t>(set.nodes.size());
    set.nodes.push_back({id, e, n});
  }
  bake::RoadWay& way(std::int64_t id, const std::vector<std::int64_t>& nodes, bool oneway = false, bool tunnel = false,
                     RoadClass roadClass = RoadClass::Primary, const std::string& highway = "primary") {
    bake::RoadWay w;
    w.id = id;
    w.highway = highway;
    w.roadClass = roadClass;
    w.oneway = oneway;
    w.tunnel = tunnel;
    for (auto n : nodes) w.nodes.push_back(index.at(n));
    set.ways.push_back(std::move(w));
    return set.ways.back();
  }
};

}  // namespace clearroute::test
