// clearroute deform (private): exact orientation and incircle predicates for the constrained
// Delaunay triangulation (cdt.h), after Shewchuk 1997, "Adaptive Precision Floating-Point
// Arithmetic and Fast Robust Geometric Predicates", Discrete & Computational Geometry 18(3).
// Design and measurements: docs/design/cdt.md.
//
// Frame: any 2D frame; the signs are those of determinants of the raw coordinates, so in a y-up
// frame orient2d > 0 means counterclockwise, on a y-down screen clockwise as seen by a viewer.
//
// Exactness: each function returns the sign of the exact determinant of its double arguments
// (real-number arithmetic, no rounding), for finite coordinates that are zero or of magnitude in
// [2^-200, 2^200] (about 6e-61 to 1.6e60; every intermediate of the exact stage is then a
// representable double). Outside that range the sign may be wrong, never undefined behaviour.
//
// Method (Shewchuk Sec. 4 and 6): a floating-point evaluation with a forward error bound decides
// the sign when it is unambiguous (almost always); otherwise the determinant is evaluated again in
// exact expansion arithmetic (Sec. 2 and 3: Two-Sum, Two-Product, expansion sum and scaling),
// adaptively: orient2d goes through stages A, B, C and D of Sec. 4.3, incircle through A, B and
// the exact stage D. The exact stage of incircle uses about 40 KB of stack.
//
// predicates.cpp is compiled with -ffp-contract=off: a fused multiply-add would break the exact
// error terms. The inline filter below stays valid under contraction (fusing can only lower the
// rounding error the bound covers).
//
// Thread-safety: pure functions, no state; any number of threads may call them.
// Private to runtime/src/deform (not installed); exported from the library only so the tests can
// call it when the runtime is built as shared libraries.
#pragma once

#include <clearroute/deform_export.h>

#include <cmath>

namespace clearroute::detail {

/// A point of the plane (whatever frame the caller's coordinates are in).
struct Point2 {
  double x = 0;
  double y = 0;
};

/// Shewchuk's bound for the stage-A evaluation of orient2d: (3 + 16 eps) eps, eps = 2^-53.
inline constexpr double kOrientBoundA = (3.0 + 16.0 * 0x1p-53) * 0x1p-53;
/// Stages B to D of orient2d, for triples the filter could not decide. `detSum` is the
/// filter's |detLeft| + |detRight|.
CLEARROUTE_DEFORM_EXPORT int orient2dAdaptive(Point2 a, Point2 b, Point2 c, double detSum);

/// The exact sign of (a.x - c.x)(b.y - c.y) - (a.y - c.y)(b.x - c.x), which equals
/// cross(b - a, c - a): +1, -1, or 0 when the three points are collinear (or two coincide).
/// Inline: the floating-point filter (stage A) decides almost every call.
inline int orient2d(Point2 a, Point2 b, Point2 c) {
  const double detLeft = (a.x - c.x) * (b.y - c.y);
  const double detRight = (a.y - c.y) * (b.x - c.x);
  const double det = detLeft - detRight;
  const double bound = kOrientBoundA * (std::fabs(detLeft) + std::fabs(detRight));
  if (det > bound) return 1;
  if (-det > bound) return -1;
  return orient2dAdaptive(a, b, c, std::fabs(detLeft) + std::fabs(detRight));
}

/// The exact sign of the incircle determinant: for a, b, c with orient2d(a, b, c) > 0, +1 when d
/// lies strictly inside their circumcircle, -1 strictly outside, 0 on it; the sign flips when
/// orient2d(a, b, c) < 0 (and is that of a line test when a, b, c are collinear).
CLEARROUTE_DEFORM_EXPORT int incircle(Point2 a, Point2 b, Point2 c, Point2 d);

/// The exact orient2d determinant rounded to a double (relative error a few units in the last
/// place, exact sign): for constructions that need the value, such as the crossing point of two
/// segments. Always takes the exact path, so about 20 times dearer than orient2d.
CLEARROUTE_DEFORM_EXPORT double orient2dValue(Point2 a, Point2 b, Point2 c);

}  // namespace clearroute::detail
