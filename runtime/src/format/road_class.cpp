// OSM highway classes by name and back (road_class.h).
#include <clearroute/road_class.h>

#include <array>
#include <utility>

namespace clearroute {

RoadClass roadClassFromHighway(std::string_view highway) {
  static constexpr std::array<std::pair<std::string_view, RoadClass>, 14> kNames{{
      {"motorway", RoadClass::Motorway},
      {"trunk", RoadClass::Trunk},
      {"primary", RoadClass::Primary},
      {"secondary", RoadClass::Secondary},
      {"tertiary", RoadClass::Tertiary},
      {"unclassified", RoadClass::Unclassified},
      {"residential", RoadClass::Residential},
      {"living_street", RoadClass::LivingStreet},
      {"service", RoadClass::Service},
      {"motorway_link", RoadClass::MotorwayLink},
      {"trunk_link", RoadClass::TrunkLink},
      {"primary_link", RoadClass::PrimaryLink},
      {"secondary_link", RoadClass::SecondaryLink},
      {"tertiary_link", RoadClass::TertiaryLink},
  }};
  for (const auto& [name, c] : kNames)
    if (name == highway) return c;
  return RoadClass::Other;
}

std::string_view roadClassName(RoadClass c) {
  switch (c) {
    case RoadClass::Motorway: return "motorway";
    case RoadClass::Trunk: return "trunk";
    case RoadClass::Primary: return "primary";
    case RoadClass::Secondary: return "secondary";
    case RoadClass::Tertiary: return "tertiary";
    case RoadClass::Unclassified: return "unclassified";
    case RoadClass::Residential: return "residential";
    case RoadClass::LivingStreet: return "living_street";
    case RoadClass::Service: return "service";
    case RoadClass::MotorwayLink: return "motorway_link";
    case RoadClass::TrunkLink: return "trunk_link";
    case RoadClass::PrimaryLink: return "primary_link";
    case RoadClass::SecondaryLink: return "secondary_link";
    case RoadClass::TertiaryLink: return "tertiary_link";
    case RoadClass::Other: break;
  }
  return "other";
}

}  // namespace clearroute
