// clearroute deform (private): the constrained Delaunay triangulation behind the landmark
// arrangement (Takahashi et al. 2006, Sec. 5.2), behind a CGAL-free interface so that only
// cdt.cpp pays for the CGAL headers (about 9 s per translation unit).
//
// Frame: whatever 2D frame the caller's points are in (the arrangement uses screen pixels, x right,
// y DOWN). "Orientation" below is the sign of the 2D cross product in those raw coordinates, so on a
// y-down screen +1 is clockwise as seen by a viewer; only sign comparisons are ever made.
//
// Thread-safety: pure functions; any number of threads may call them.
#pragma once

#include <clearroute/result.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

namespace clearroute::deform {

struct CdtPoint {
  double x = 0;
  double y = 0;
};

/// A constrained Delaunay triangulation with the vertices numbered densely:
/// ids [0, pointVertexCount) are vertices holding at least one input point (input points at the
/// same position share one vertex), ids [pointVertexCount, vertexCount()) are Steiner vertices CGAL
/// inserted where two constraints cross (they hold no input point).
struct CdtMesh {
  std::vector<CdtPoint> vertices;                      ///< position of each vertex id
  std::uint32_t pointVertexCount = 0;                  ///< vertices holding input points come first
  std::vector<std::uint32_t> pointVertex;              ///< input point -> vertex id
  std::vector<std::array<std::uint32_t, 3>> faces;     ///< finite faces, orientation +1 (see above)
  std::vector<std::array<std::uint32_t, 2>> edges;     ///< finite edges, each once
  /// Per input constraint, the vertex ids along it from its first to its second point, including
  /// the Steiner vertices at crossings and input points lying exactly on it. Empty for a
  /// zero-length constraint (both ends on one vertex).
  std::vector<std::vector<std::uint32_t>> constraintChains;

  [[nodiscard]] std::uint32_t vertexCount() const { return static_cast<std::uint32_t>(vertices.size()); }
};

/// Triangulates `points` (finite coordinates) with the segments `constraints` (index pairs into
/// `points`, each < points.size()) as constrained edges: CGAL Epick with exact predicates,
/// Constrained_triangulation_plus_2 with Exact_predicates_tag, so crossing constraints get a
/// Steiner vertex at the crossing instead of throwing. Fewer than three non-collinear points give
/// no faces but still edges. Never throws: a CGAL failure comes back as an error.
Result<CdtMesh> buildConstrainedDelaunay(std::span<const CdtPoint> points,
                                         std::span<const std::array<std::uint32_t, 2>> constraints);

/// The exact sign of cross(b - a, c - a): +1, -1 or 0 (collinear). CGAL's exact predicate.
int orientationExact(CdtPoint a, CdtPoint b, CdtPoint c);

/// The same exact sign, fast: a floating-point evaluation with a forward error bound decides the
/// sign whenever it is unambiguous (almost always) and only near-collinear triples go to
/// orientationExact. The bound is the classic one for a 2x2 determinant of differences
/// (Shewchuk 1997, "ccwerrboundA" = (3 + 16 eps) eps with eps = 2^-53).
inline int orientationSign(CdtPoint a, CdtPoint b, CdtPoint c) {
  const double left = (b.x - a.x) * (c.y - a.y);
  const double right = (b.y - a.y) * (c.x - a.x);
  const double det = left - right;
  constexpr double kEps = 1.1102230246251565e-16;  // 2^-53
  constexpr double kBound = (3.0 + 16.0 * kEps) * kEps;
  const double bound = kBound * (std::fabs(left) + std::fabs(right));
  if (det > bound) return 1;
  if (-det > bound) return -1;
  return orientationExact(a, b, c);
}

}  // namespace clearroute::deform
