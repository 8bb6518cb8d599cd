// readOsmWays, the one libosmium way reader behind readRoads and the panorama's piste/lift reader:
// selection by a tag predicate, the requested tags only, node ids and coordinates in order of
// first use, references to nodes absent from the file, and its errors.
#include "bake_error.h"
#include "read_roads.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <fstream>

using namespace clearroute;
using namespace clearroute::bake;

namespace {

void writeText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// Node 5 is used only by the unselected way; node 99 is not in the file.
constexpr const char* kSkiOsm = R"(<?xml version="1.0" encoding="UTF-8"?>
<osm version="0.6" generator="test">
  <node id="1" lat="42.50" lon="1.50"/>
  <node id="2" lat="42.51" lon="1.50"/>
  <node id="3" lat="42.52" lon="1.51"/>
  <node id="4" lat="42.50" lon="1.52"/>
  <node id="5" lat="42.49" lon="1.53"/>
  <way id="20"><nd ref="3"/><nd ref="1"/><nd ref="2"/>
    <tag k="piste:type" v="downhill"/><tag k="name" v="Blue run"/><tag k="surface" v="snow"/></way>
  <way id="21"><nd ref="1"/><nd ref="5"/><tag k="highway" v="track"/><tag k="name" v="Track"/></way>
  <way id="22"><nd ref="2"/><nd ref="99"/><nd ref="4"/><tag k="piste:type" v="nordic"/></way>
</osm>
)";

bool hasPiste(const OsmTags& tags) { return tags.contains("piste:type"); }

TEST(ReadOsmWays, SelectsByTagPredicateWithNodeIdsAndCoordinates) {
  const auto dir = test::scratchDir("read_osm_ways");
  writeText(dir / "ski.osm", kSkiOsm);
  int calls = 0;
  const OsmWayQuery query{{"piste:type", "name"}, [&](const OsmTags& tags) {
                            ++calls;
                            return hasPiste(tags);
                          }};
  const OsmWaySet set = readOsmWays(dir / "ski.osm", query, "test_stage");

  EXPECT_EQ(set.waysRead, 3);
  EXPECT_EQ(calls, 3);  // once per way
  EXPECT_EQ(set.nodeRefsMissing, 1);
  ASSERT_EQ(set.ways.size(), 2u);  // the track is not selected

  // Only the requested keys are kept (no surface), absent keys are absent.
  EXPECT_EQ(set.ways[0].id, 20);
  EXPECT_EQ(set.ways[0].tags, (OsmTags{{"name", "Blue run"}, {"piste:type", "downhill"}}));
  EXPECT_EQ(set.ways[1].id, 22);
  EXPECT_EQ(set.ways[1].tags, (OsmTags{{"piste:type", "nordic"}}));

  // Nodes of the selected ways found in the file, each once, in order of first use: 3 1 2 4.
  // Node 5 belongs only to the unselected way; node 99 is missing.
  ASSERT_EQ(set.nodes.size(), 4u);
  const std::int64_t ids[] = {3, 1, 2, 4};
  const double lon[] = {1.51, 1.50, 1.50, 1.52};
  const double lat[] = {42.52, 42.50, 42.51, 42.50};
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(set.nodes[k].id, ids[k]);
    EXPECT_DOUBLE_EQ(set.nodes[k].lonDeg, lon[k]);
    EXPECT_DOUBLE_EQ(set.nodes[k].latDeg, lat[k]);
  }
  EXPECT_EQ(set.ways[0].nodes, (std::vector<std::uint32_t>{0, 1, 2}));  // 3 1 2, as digitised
  EXPECT_EQ(set.ways[1].nodes, (std::vector<std::uint32_t>{2, 3}));     // 2 (99 dropped) 4
}

TEST(ReadOsmWays, SelectingNothingReadsNoNodes) {
  const auto dir = test::scratchDir("read_osm_ways_none");
  writeText(dir / "ski.osm", kSkiOsm);
  const OsmWaySet set = readOsmWays(dir / "ski.osm", {{"aerialway"}, [](const OsmTags& t) { return !t.empty(); }},
                                    "test_stage");
  EXPECT_EQ(set.waysRead, 3);
  EXPECT_TRUE(set.ways.empty());
  EXPECT_TRUE(set.nodes.empty());
  EXPECT_EQ(set.nodeRefsMissing, 0);
}

TEST(ReadOsmWays, ErrorsNameTheFileAndTheCallersStage) {
  const auto dir = test::scratchDir("read_osm_ways_errors");
  const OsmWayQuery query{{"piste:type"}, hasPiste};
  auto codeOf = [&](const std::filesystem::path& p) {
    try {
      (void)readOsmWays(p, query, "test_stage");
    } catch (const BakeError& e) {
      EXPECT_EQ(e.stage(), "test_stage");
      EXPECT_EQ(e.file(), p.string());
      return e.code();
    }
    return ExitCode::Ok;
  };
  EXPECT_EQ(codeOf(dir / "missing.osm"), ExitCode::InputMissing);
  EXPECT_EQ(codeOf(dir), ExitCode::RoadsUnreadable);  // a directory
  writeText(dir / "corrupt.osm", "<osm><node id=\"1\" lat=");
  EXPECT_EQ(codeOf(dir / "corrupt.osm"), ExitCode::RoadsUnreadable);
}

// Node 2 twice (other coordinates: the first wins), way 20 twice (the first wins), node 5 at
// lat 1000 and node 6 at lat nan, which libosmium's XML parser cannot read at all: their ways 22
// and 23 are dropped, and the file is still read (by the tolerant pass).
constexpr const char* kOddOsm = R"(<?xml version="1.0" encoding="UTF-8"?>
<osm version="0.6" generator="test">
  <node id="1" lat="42.50" lon="1.50"/>
  <node id="2" lat="42.51" lon="1.50"/>
  <node id="2" lat="42.61" lon="1.60"/>
  <node id="3" lat="42.52" lon="1.51"/>
  <node id="5" lat="1000" lon="1.53"/>
  <node id="6" lat="nan" lon="1.54"/>
  <way id="20"><nd ref="1"/><nd ref="2"/><tag k="piste:type" v="downhill"/></way>
  <way id="21"><nd ref="2"/><nd ref="3"/><tag k="piste:type" v="nordic"/></way>
  <way id="20"><nd ref="3"/><nd ref="1"/><tag k="piste:type" v="downhill"/></way>
  <way id="22"><nd ref="3"/><nd ref="5"/><tag k="piste:type" v="downhill"/></way>
  <way id="23"><nd ref="6"/><nd ref="1"/><tag k="piste:type" v="downhill"/></way>
</osm>
)";

TEST(ReadOsmWays, DuplicatesAndInvalidLocationsAreCountedNotFatal) {
  const auto dir = test::scratchDir("read_osm_ways_odd");
  writeText(dir / "odd.osm", kOddOsm);
  const OsmWaySet set = readOsmWays(dir / "odd.osm", {{"piste:type"}, hasPiste}, "test_stage");
  EXPECT_EQ(set.waysRead, 5);
  EXPECT_EQ(set.waysDuplicated, 1);
  EXPECT_EQ(set.nodesDuplicated, 1);
  EXPECT_EQ(set.nodesInvalid, 2);
  EXPECT_EQ(set.waysInvalidNode, 2);
  EXPECT_EQ(set.firstInvalidNode, 5);
  ASSERT_EQ(set.ways.size(), 2u);
  EXPECT_EQ(set.ways[0].id, 20);
  EXPECT_EQ(set.ways[1].id, 21);
  // Node 2 keeps its first coordinates, at libosmium's 1e-7 degree precision.
  ASSERT_EQ(set.nodes.size(), 3u);
  EXPECT_EQ(set.nodes[1].id, 2);
  EXPECT_DOUBLE_EQ(set.nodes[1].latDeg, 42.51);
  EXPECT_DOUBLE_EQ(set.nodes[1].lonDeg, 1.50);
}

}  // namespace
