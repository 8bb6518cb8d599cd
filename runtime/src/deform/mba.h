// clearroute runtime: multilevel B-spline approximation (MBA) of scattered data over a rectangle.
//
// The displacement surface of Takahashi et al. 2006, Sec. 6.1 is fitted to the landmark
// constraints with the multilevel B-splines of Lee, Wolberg & Shin 1997 ("Scattered Data
// Interpolation with Multilevel B-Splines", IEEE TVCG 3(3)): a hierarchy of uniform bicubic
// B-spline lattices, coarse to fine, each fitted to the residuals the coarser ones leave with
// Lee's B-spline approximation (BA, their Sec. 3), and the accumulated coarser lattice refined by
// B-spline subdivision into the next finer one (their Sec. 4.2), so the result is ONE control
// lattice at the finest level. Evaluating it costs 16 multiply-adds per channel and point.
//
// Frames and units: the horizontal plane of the ENU frame, metres, x east and y north. Values
// are in whatever unit the caller gives (metres for the terrain displacement dx, dy, dz).
//
// The domain is the closed rectangle [x0, x0 + cellsX * spacing] x [y0, y0 + cellsY * spacing]
// of the finest lattice. Control point (i, j), i = 0 .. cellsX + 2, j = 0 .. cellsY + 2, sits at
// (x0 + (i - 1) * spacing, y0 + (j - 1) * spacing), as in Lee et al. (their indices -1 .. m + 1).
// Coarser levels share the origin and have spacing * 2^k, so the caller who snaps x0, y0 to
// multiples of the coarsest spacing gets lattices that share one world-aligned knot grid from
// frame to frame (needed by addScaled).
//
// Outside the domain every evaluation returns 0: the caller restricts the deformation to the
// domain (Takahashi Sec. 6.2) and puts zero constraints on its boundary, so the field is close to
// 0 there and a clamped continuation would only invent displacement where nothing asked for it.
// A point within 1e-9 knot spacings outside the rectangle counts as on its boundary (so boundary
// coordinates computed as x0 + cellsX * spacing in floating point are inside).
//
// Departure from Lee et al. (MbaOptions::fitAffineTrend, on by default): before the hierarchy,
// the least-squares plane through the data is fitted per channel and subtracted; the levels fit
// what is left, and the plane is added back into the finest lattice exactly (uniform cubic
// B-splines reproduce linear functions when the control values are the function at the knots).
// Lee's BA is not exact even for constant data (one point's control values are w_kl z / sum w^2,
// which interpolate at the point but not between points), and a fixed number of levels only
// drives the residual at the data points down, never makes the field between them linear.
// With the trend, affine fields come out exact everywhere in the domain.
//
// Thread-safety: every function here is a pure function of its arguments (no hidden state,
// reentrant); concurrent calls are safe as long as no two write the same output.
// Private to runtime/src/deform (not installed); exported from the library only so the tests can
// call it when the runtime is built as shared libraries.
#pragma once

#include <clearroute/deform_export.h>
#include <clearroute/deform.h>
#include <clearroute/result.h>

#include <array>
#include <span>
#include <vector>

namespace clearroute::detail {

/// A constraint or evaluation position in the ENU horizontal plane, metres (x east, y north).
struct MbaPoint {
  double x = 0;
  double y = 0;
};

/// One uniform bicubic B-spline control lattice with 1 to 4 channels. Plain value.
struct MbaLattice {
  double x0 = 0, y0 = 0;  ///< domain origin (its lower-left corner), ENU metres
  double spacing = 1;     ///< knot spacing, metres (> 0)
  int cellsX = 0;         ///< cells along x; the lattice has cellsX + 3 control points along x
  int cellsY = 0;         ///< cells along y; cellsY + 3 control points along y
  int channels = 1;       ///< values per control point, 1 .. 4
  /// Control values, size (cellsX + 3) * (cellsY + 3) * channels; control point (i, j) channel c
  /// is control[((j * (cellsX + 3)) + i) * channels + c] (channels interleaved, rows along x).
  std::vector<double> control;
};

struct MbaFitStats {
  int pointsUsed = 0;      ///< points inside the domain (closed, see the file comment)
  int pointsIgnored = 0;   ///< points outside the domain, not fitted
  /// max over used points and channels of |value - field| after the fit, in the values' unit
  /// (tracked through the levels, equal to evaluating the result up to rounding); 0 if none used
  double maxResidual = 0;
  /// maxResidual after each level, coarsest first (size levels): the hierarchy's convergence
  std::vector<double> maxResidualPerLevel;
  double rmsResidual = 0;  ///< root mean square of the same residuals over points and channels
};

struct MbaFit {
  MbaLattice lattice;  ///< the finest-level lattice holding the whole hierarchy
  MbaFitStats stats;
};

/// Fits the multilevel B-spline field to scattered constraints.
/// points: constraint positions, ENU metres. values: points.size() * channels values, point-major
/// (values[p * channels + c]). Finest lattice: origin (x0, y0), spacing h metres, cellsX x cellsY
/// cells. Points outside the domain are ignored and counted in stats.pointsIgnored.
/// Errors (no value): non-finite x0, y0, h, a point or a value; h <= 0; cells < 1 or not
/// divisible by 2^(levels - 1); levels < 1 or > 16; channels outside 1 .. 4; values of the wrong
/// size; a lattice over 2^24 control points.
/// No usable point (empty input, or all outside the domain) is not an error: the fit of no
/// constraints is the zero field, returned as an all-zero lattice, with a warning.
CLEARROUTE_DEFORM_EXPORT Result<MbaFit> fitMba(std::span<const MbaPoint> points, std::span<const double> values, int channels, double x0,
                      double y0, double h, int cellsX, int cellsY, const MbaOptions& options = {});

/// Scratch memory of fitMba (the points in cell units, their residuals and basis, the level
/// lattice), kept by a caller that fits continually, so a steady caller neither allocates nor
/// makes the heap shrink and grow again (glibc returns freed memory above its trim threshold to
/// the system, and the next fit page-faults it back in).
struct MbaWorkspace {
  std::vector<double> u, v, r;
  struct Basis {
    std::vector<int> cellX, cellY;
    std::vector<double> wx, wy;  // 4 per point
  } basis;
  std::vector<double> work;
};

/// fitMba into `fit` (its lattice's memory reused), with the caller's scratch. Errors as fitMba;
/// `fit` is valid when there are none (warnings: no constraint inside, a zero field).
CLEARROUTE_DEFORM_EXPORT ErrorList fitMba(std::span<const MbaPoint> points, std::span<const double> values, int channels, double x0, double y0,
                 double h, int cellsX, int cellsY, const MbaOptions& options, MbaWorkspace& workspace, MbaFit& fit);

/// The field at (x, y), ENU metres: entries 0 .. channels - 1 hold the channels, the rest are 0.
/// All 0 outside the domain, and for a malformed lattice (control of the wrong size).
CLEARROUTE_DEFORM_EXPORT std::array<double, 4> evaluateMba(const MbaLattice& lattice, double x, double y);

/// The field at many points: out[p * channels + c]; 0 outside the domain.
/// Errors: out.size() != points.size() * channels, a malformed lattice; out is then untouched.
CLEARROUTE_DEFORM_EXPORT ErrorList evaluateMba(const MbaLattice& lattice, std::span<const MbaPoint> points, std::span<double> out);

/// A regular grid of evaluation points: column i, row j at (x0 + i * dx, y0 + j * dy), metres.
struct MbaGrid {
  double x0 = 0, y0 = 0;  ///< first sample, ENU metres
  double dx = 1, dy = 1;  ///< sample steps, metres (any sign, finite)
  int nx = 0, ny = 0;     ///< columns (along x), rows (along y), >= 0
};

/// The field on a grid: out[(j * grid.nx + i) * channels + c]; 0 outside the domain. Separable:
/// the basis of each column and each row is computed once and each row first collapses the
/// lattice's 4 control rows, so a sample costs 4 multiply-adds per channel.
/// Errors: out.size() != nx * ny * channels, negative counts, non-finite grid numbers, a malformed
/// lattice; out is then untouched.
CLEARROUTE_DEFORM_EXPORT ErrorList evaluateMbaGrid(const MbaLattice& lattice, const MbaGrid& grid, std::span<double> out);

/// acc += weight * other on the control points the two lattices share, for temporal blending
/// (Takahashi Sec. 7.2: the weighted sum of the terrain shapes of 2M + 1 frames). B-splines are
/// linear in their control points, so inside both domains the blended field is exactly
/// acc + weight * other. Up to 3 knots outside other's domain, other's edge control points (1 knot
/// outside it, support 2 knots) still reach into acc's domain: a smooth tail where other itself
/// evaluates to 0. With zero constraints on the domain boundaries both are small there.
/// Errors (acc untouched): different channels; spacings differing by more than 1e-9 relative;
/// origins not an integer number of knots apart (within 1e-6 knots); non-finite weight; a
/// malformed lattice. No overlap is not an error (nothing changes).
/// Scratch memory of evaluateMbaGrid (the grid columns' basis and one collapsed row), kept by a
/// caller that evaluates every frame so a steady frame allocates nothing.
struct MbaGridScratch {
  std::vector<int> colCell;
  std::vector<double> colW, rowBuf;
};

/// evaluateMbaGrid into floats, with the caller's scratch.
CLEARROUTE_DEFORM_EXPORT ErrorList evaluateMbaGrid(const MbaLattice& lattice, const MbaGrid& grid, std::span<float> out, MbaGridScratch& scratch);

CLEARROUTE_DEFORM_EXPORT ErrorList addScaled(MbaLattice& acc, const MbaLattice& other, double weight);

/// The control-point-wise least and greatest of several 1-channel lattices on one knot grid
/// (addScaled's condition), on the geometry of `lo` and `hi` (set by the caller, same geometry;
/// their values are overwritten). Where a lattice does not cover a control point it counts as 0,
/// the value a field takes outside its domain. Cubic B-spline basis functions are non-negative
/// and sum to one, so evaluating `lo` (or `hi`) gives at most the least (at least the greatest)
/// of the lattices' values at every point, and the same holds for any blend of them with
/// non-negative weights summing to one. Null entries are skipped; with none, lo = hi = 0.
/// Errors: malformed lattices, more than one channel, other spacings or knot grids.
CLEARROUTE_DEFORM_EXPORT ErrorList boundLattices(std::span<const MbaLattice* const> lattices, MbaLattice& lo, MbaLattice& hi);

}  // namespace clearroute::detail
