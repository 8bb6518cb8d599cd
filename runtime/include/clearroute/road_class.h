// clearroute runtime: the road classes (OSM highway=*) the bake keeps, as the tiles (tile.h) and the
// routing graph (routing_graph.h) store them: one byte each, values part of both formats
// (schemas/tile-format.md, schemas/routing-graph.md).
// Thread-safety: pure functions.
#pragma once

#include <clearroute/format_export.h>

#include <cstdint>
#include <string_view>

namespace clearroute {

/// OSM highway classes, as stored in the graph (one byte). Values are part of the format.
enum class RoadClass : std::uint8_t {
  Other = 0,  ///< anything else (or unknown): a reader treats unknown codes as Other
  Motorway = 1,
  Trunk = 2,
  Primary = 3,
  Secondary = 4,
  Tertiary = 5,
  Unclassified = 6,
  Residential = 7,
  LivingStreet = 8,
  Service = 9,
  MotorwayLink = 10,
  TrunkLink = 11,
  PrimaryLink = 12,
  SecondaryLink = 13,
  TertiaryLink = 14,
};

/// "motorway", "primary_link", ... → class; anything else Other. Pure.
CLEARROUTE_FORMAT_EXPORT RoadClass roadClassFromHighway(std::string_view highway);
/// The OSM highway value of a class ("other" for Other). Pure.
CLEARROUTE_FORMAT_EXPORT std::string_view roadClassName(RoadClass c);

}  // namespace clearroute
