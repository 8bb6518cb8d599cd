// clearroute deform (private): the constrained Delaunay triangulation behind the landmark
// arrangement (Takahashi et al. 2006, Sec. 5.2): our own, incremental, with exact adaptive
// predicates (predicates.h), so that what a head unit links holds no GPL code. Algorithm, choices
// and speed against CGAL (the tests' oracle): docs/design/cdt.md.
//
// Frame: whatever 2D frame the caller's points are in (the arrangement uses screen pixels, x right,
// y DOWN). "Orientation" below is the sign of the 2D cross product in those raw coordinates, so on a
// y-down screen +1 is clockwise as seen by a viewer; only sign comparisons are ever made.
//
// Robustness: every decision (point location, the Delaunay flips, which side of a constraint a
// vertex lies on, whether a vertex lies exactly on a constraint) is an exact predicate, so the
// result is a valid constrained Delaunay triangulation of the input as given, degenerate or not
// (cocircular, collinear and repeated points, overlapping and crossing constraints). The one
// rounded construction is the Steiner vertex where two constraints cross (see
// buildConstrainedDelaunay).
//
// Thread-safety: pure functions; any number of threads may call them.
// Private to runtime/src/deform (not installed); exported from the library only so the tests can
// call it when the runtime is built as shared libraries.
#pragma once

#include <clearroute/deform_export.h>

#include "deform/predicates.h"

#include <clearroute/result.h>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace clearroute::detail {

using CdtPoint = Point2;

/// A constrained Delaunay triangulation with the vertices numbered densely:
/// ids [0, pointVertexCount) are vertices holding at least one input point (input points at the
/// same position share one vertex), numbered in insertion order (along a Hilbert curve), ids
/// [pointVertexCount, vertexCount()) are Steiner vertices inserted where two constraints cross
/// (they hold no input point).
struct CdtMesh {
  std::vector<CdtPoint> vertices;                   ///< position of each vertex id
  std::uint32_t pointVertexCount = 0;               ///< vertices holding input points come first
  std::vector<std::uint32_t> pointVertex;           ///< input point -> vertex id
  std::vector<std::array<std::uint32_t, 3>> faces;  ///< finite faces, orientation +1 (see above)
  std::vector<std::array<std::uint32_t, 2>> edges;  ///< finite edges, each once
  /// Per input constraint, the vertex ids along it from its first to its second point, including
  /// the Steiner vertices at crossings and input points lying exactly on it. Empty for a
  /// zero-length constraint (both ends on one vertex).
  std::vector<std::vector<std::uint32_t>> constraintChains;

  [[nodiscard]] std::uint32_t vertexCount() const { return static_cast<std::uint32_t>(vertices.size()); }
};

/// Triangulates `points` with the segments `constraints` (index pairs into `points`) as
/// constrained edges. Points are inserted along a Hilbert curve with Lawson flips (a walk locates
/// each); each constraint is then recovered by removing the triangles it crosses and
/// re-triangulating the two pseudo-polygons on either side (Anglada 1997). A point lying exactly
/// on a constraint splits it. Where two constraints cross, a Steiner vertex is inserted at their
/// intersection, rounded to doubles (when the rounded point would not lie inside the two triangles
/// beside the crossed edge, the nearer end of that edge is used instead and the new constraint
/// passes through it). Fewer than three non-collinear points give no faces but still edges (the
/// collinear points in order).
/// Errors (no value): a non-finite coordinate or one beyond 2^200 in magnitude (predicates.h), a
/// constraint index out of range, more than 2^31 points, an internal inconsistency (a walk that
/// does not end; never seen), allocation failure. Never throws; no recursion.
CLEARROUTE_DEFORM_EXPORT Result<CdtMesh> buildConstrainedDelaunay(std::span<const CdtPoint> points,
                                         std::span<const std::array<std::uint32_t, 2>> constraints);

/// The exact sign of cross(b - a, c - a): +1, -1 or 0 (collinear). predicates.h's orient2d.
inline int orientationExact(CdtPoint a, CdtPoint b, CdtPoint c) {
  return orient2d(a, b, c);
}

/// The same exact sign (kept for the arrangement's callers): orient2d's inline floating-point
/// filter decides almost every call, near-collinear triples go to the exact stages.
inline int orientationSign(CdtPoint a, CdtPoint b, CdtPoint c) {
  return orient2d(a, b, c);
}

}  // namespace clearroute::detail
