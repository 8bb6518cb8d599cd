// Test oracle: CGAL's constrained Delaunay triangulation and exact predicates behind the same
// plain types as our own (runtime/src/deform/cdt.h, predicates.h), so tests and benchmarks can
// compare the two. CGAL's 2D triangulation packages are GPL-3: this file is test support only,
// never linked into the runtime.
//
// Thread-safety: pure functions.
#pragma once

#include "deform/cdt.h"

#include <clearroute/result.h>

#include <array>
#include <cstdint>
#include <span>

namespace clearroute::test {

/// The CDT as CGAL makes it: Epick with exact predicates, Constrained_triangulation_plus_2 with
/// Exact_predicates_tag (crossing constraints get a Steiner vertex at the crossing), points
/// inserted in CGAL's spatial-sort order. The same numbering contract as
/// detail::buildConstrainedDelaunay (point vertices first, then Steiner vertices; one chain per
/// constraint). Never throws: a CGAL failure comes back as an error.
Result<detail::CdtMesh> cgalConstrainedDelaunay(std::span<const detail::CdtPoint> points,
                                                std::span<const std::array<std::uint32_t, 2>> constraints);

/// CGAL::orientation(a, b, c) (exact): +1 left turn, -1 right turn, 0 collinear.
int cgalOrientation(detail::CdtPoint a, detail::CdtPoint b, detail::CdtPoint c);

/// CGAL::side_of_oriented_circle(a, b, c, d) (exact): +1 when d is on the positive side of the
/// oriented circle through a, b, c (inside when they turn left), -1 on the negative side, 0 on it.
int cgalIncircle(detail::CdtPoint a, detail::CdtPoint b, detail::CdtPoint c, detail::CdtPoint d);

/// The area of the convex hull of the points (CGAL::convex_hull_2, exact predicates), in squared
/// coordinate units; 0 for fewer than three non-collinear points.
double cgalConvexHullArea(std::span<const detail::CdtPoint> points);

}  // namespace clearroute::test
