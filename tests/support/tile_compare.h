// Test helper: two decoded tiles' landmarks and roads compared field by field (gtest
// expectations), for tests that compare a tile with itself through another path (a stream, HTTP,
// another codec).
#pragma once

#include <clearroute/tile.h>

#include <gtest/gtest.h>

namespace clearroute::test {

inline void expectSameOverlay(const TileMesh& a, const TileMesh& b) {
  ASSERT_EQ(a.terrainLandmarks.size(), b.terrainLandmarks.size());
  for (std::size_t i = 0; i < a.terrainLandmarks.size(); ++i) {
    EXPECT_EQ(a.terrainLandmarks[i].id, b.terrainLandmarks[i].id);
    EXPECT_EQ(a.terrainLandmarks[i].position, b.terrainLandmarks[i].position);
    EXPECT_EQ(a.terrainLandmarks[i].viewMask, b.terrainLandmarks[i].viewMask);
  }
  ASSERT_EQ(a.roadLandmarks.size(), b.roadLandmarks.size());
  for (std::size_t i = 0; i < a.roadLandmarks.size(); ++i) {
    const RoadLandmarkPoint &p = a.roadLandmarks[i], &q = b.roadLandmarks[i];
    EXPECT_EQ(p.id, q.id);
    EXPECT_EQ(p.position, q.position);
    EXPECT_EQ(p.kind, q.kind);
    EXPECT_EQ(p.roadClass, q.roadClass);
    EXPECT_EQ(p.wayId, q.wayId);
    EXPECT_EQ(p.osmNodeId, q.osmNodeId);
    EXPECT_EQ(p.owned, q.owned);
  }
  EXPECT_EQ(a.landmarkLinks, b.landmarkLinks);
  ASSERT_EQ(a.roads.size(), b.roads.size());
  for (std::size_t i = 0; i < a.roads.size(); ++i) {
    EXPECT_EQ(a.roads[i].wayId, b.roads[i].wayId);
    EXPECT_EQ(a.roads[i].roadClass, b.roads[i].roadClass);
    EXPECT_EQ(a.roads[i].flags, b.roads[i].flags);
    EXPECT_EQ(a.roads[i].points, b.roads[i].points);
  }
}

}  // namespace clearroute::test
