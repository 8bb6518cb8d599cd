// clearroute runtime: the 2D screen arrangement of the landmarks (Takahashi et al. 2006, Sec. 5).
//
// Each landmark i has two screen positions: p_i, its ordinary perspective projection, and q_i, the
// projection of the landmark dropped vertically onto the horizontal plane at the car's height. The
// q arrangement can never hide the route (the terrain is a height field, Sec. 5.1); the p
// arrangement is the undistorted view. arrangeLandmarks finds a compromise r_i on the q_i-p_i line,
//   r_i = (1 - t_i) q_i + t_i p_i,   t_i in [-delta, 1 + delta]   (Sec. 5.2, delta = 0.2),
// by the paper's two-step spring relaxation over the constrained Delaunay triangulation (CDT) of the
// q_i with the road edges as constraints: first the road landmarks, then the terrain landmarks with
// the roads fixed; then every terrain landmark is kept on its side of the nearby road edges and no
// triangle folds over (the paper's sampling of t, and a fallback towards q where sampling fails).
//
// Frame: every position here is in screen pixels, x right, y DOWN (projection.h's screen frame). The
// caller computes p and q; nothing here knows about cameras or metres.
//
// Guarantee: the arrangement returned has no fold-over and no side violation as defined by
// countFoldOvers and countSideViolations below (the product's metrics call the same functions).
// It holds by construction (every move is checked, see arrange_landmarks.cpp) and is verified
// before returning.
//
// Thread-safety: plain value types and pure functions; any number of threads may call them.
// Private to runtime/src/deform (not installed); exported from the library only so the tests can
// call it when the runtime is built as shared libraries.
#pragma once

#include <clearroute/deform_export.h>
#include <clearroute/deform.h>
#include <clearroute/result.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace clearroute::detail {

/// A screen position, pixels: x right from the left edge, y DOWN from the top edge.
struct ScreenXY {
  double x = 0;
  double y = 0;
};

enum class LandmarkKind : std::uint8_t {
  Road,     ///< a road landmark (Sec. 4.3): moves in step one, fixed in step two
  Terrain,  ///< a terrain landmark (Sec. 4.2): fixed in step one, moves in step two
};

/// One landmark as the arrangement sees it. Both positions in screen pixels (x right, y down).
struct ArrangeLandmark {
  ScreenXY p;  ///< ordinary perspective screen position
  ScreenXY q;  ///< screen position of the landmark dropped onto the horizontal plane at the car's height
  LandmarkKind kind = LandmarkKind::Terrain;
};

/// A road edge: indices of two road landmarks (the road-landmark connectivity, Sec. 4.3). Also a
/// CDT constraint.
using RoadEdge = std::array<std::uint32_t, 2>;

/// A triangle of the initial CDT, as indices into the input landmarks.
using ArrangeTriangle = std::array<std::uint32_t, 3>;

/// One side test: terrain landmark `landmark` must stay on the side of the infinite line through
/// road edge `roadEdge` (an index into the road edges) that it is on in q.
/// Which pairs are tested ("nearby", fixed per frame by arrangeLandmarks): terrain landmark i and
/// road edge e when, in the initial CDT of q, i's vertex shares a CDT edge with a vertex along e
/// (its end points, landmarks lying exactly on it, the Steiner vertices where it crosses other
/// roads), i.e. i is in the 1-ring of the edge, and q_i is not on e's line. Further away the side of
/// an infinite line says nothing about occlusion, and the unfolded triangles in between keep the
/// order.
struct SideCheck {
  std::uint32_t landmark = 0;
  std::uint32_t roadEdge = 0;
};

struct ArrangeResult {
  std::vector<ScreenXY> r;                 ///< per input landmark, screen pixels (x right, y down)
  std::vector<double> t;                   ///< per input landmark, in [-delta, 1 + delta]
  std::vector<ArrangeTriangle> triangles;  ///< initial CDT of q without the triangles touching a Steiner vertex
  std::vector<SideCheck> sideChecks;       ///< the side tests that define a side violation for this frame
  std::size_t neighbourPairs = 0;          ///< undirected neighbour pairs (springs) between landmark vertices
  std::size_t mergedDuplicates = 0;        ///< landmarks sharing another landmark's q (they share its t)
  std::size_t steinerVertices = 0;         ///< vertices the CDT inserted at road-edge crossings
  std::size_t sideViolations = 0;          ///< countSideViolations on the result (0 by construction)
  std::size_t foldOvers = 0;               ///< countFoldOvers on the result (0 by construction)
  std::size_t restoredBySampling = 0;      ///< terrain landmarks whose t was re-sampled (Sec. 5.2) to restore a condition
  std::size_t heldBack = 0;                ///< landmarks the conditions kept short of their relaxed position
  std::size_t fallbacks = 0;               ///< landmarks left at t = 0 (q) although their relaxed position is not q
  int roadIterations = 0;                  ///< sweeps of step one's relaxation
  int terrainIterations = 0;               ///< sweeps of step two's relaxation
  int approachSweeps = 0;                  ///< sweeps of the checked approach of the pulled-back patches
  int polishIterations = 0;                ///< sweeps of the checked relaxation of the held-back terrain
  double cdtMs = 0;                        ///< wall time of the triangulation and neighbour lists, ms
  double springsMs = 0;                    ///< wall time of both relaxation steps and the checks, ms
};

/// The arrangement of Sec. 5.2. `initialT`: empty (every landmark starts at t = 0, the paper's
/// start from the CDT of q) or one t per landmark to start the relaxations from, e.g. the previous
/// frame's result (clamped to the range; fewer sweeps, and smoother from frame to frame). It only
/// changes where the relaxations start, never the guarantee.
/// Errors (no value): a non-finite p, q or initial t, initialT of the wrong size, a road edge index
/// out of range or naming a terrain landmark, invalid options, a triangulation failure. Warnings:
/// zero-length road edges (skipped), merged duplicate positions, fallbacks. Never throws.
CLEARROUTE_DEFORM_EXPORT Result<ArrangeResult> arrangeLandmarks(std::span<const ArrangeLandmark> landmarks, std::span<const RoadEdge> roadEdges,
                                       const ArrangeOptions& options = {}, std::span<const double> initialT = {});

/// Fold-overs: triangles whose orientation in r is degenerate (collinear) or differs from their
/// orientation in q. Exact predicates. Positions in screen pixels; triangle indices into q and r
/// (same length); triangles naming an index out of range are skipped.
CLEARROUTE_DEFORM_EXPORT std::size_t countFoldOvers(std::span<const ScreenXY> q, std::span<const ScreenXY> r,
                           std::span<const ArrangeTriangle> triangles);

/// Side checks violated in r: the terrain landmark is strictly on one side of the road edge's line
/// in q and on the other side of, or on, that line in r. Exact predicates. Positions in screen
/// pixels, indexed like the landmarks; checks naming an index out of range are skipped.
CLEARROUTE_DEFORM_EXPORT std::size_t countSideViolations(std::span<const ScreenXY> q, std::span<const ScreenXY> r,
                                std::span<const RoadEdge> roadEdges, std::span<const SideCheck> checks);

}  // namespace clearroute::detail

