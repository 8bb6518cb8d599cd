// clearroute runtime: the variational panorama solver (Degener & Klein 2009, "A Variational
// Approach for Automatic Generation of Panoramic Maps", ACM TOG 28(1), Sec. 3).
//
// Given a terrain region (a regular grid of vertices), a feature map f in [0, 1] per vertex and a
// camera, it computes a deformation phi of the terrain that makes the features unobstructed and
// well visible while the landscape keeps its shape, by minimising
//
//   E = w_curv E_curv + w_tang E_tang + w_screen E_screen + w_back E_back + w_occ E_occ + w_anchor E_anchor
//
// over a displacement defined on a coarse control grid (cubic B-spline or bilinear interpolation
// to the vertices, tapered to zero towards the region's border), refined coarse to fine, with L-BFGS
// (LBFGS++, backtracking line search with the Wolfe conditions) and analytic gradients. The
// paper's text ends at the occlusion measure: the discretisation, the back-face term, the control
// grid and the optimiser are ours.
//
// The discretisation of each term, and where and why it departs from the paper:
// docs/design/panorama.md.
//
// All energies are normalised (by the total rest area or feature area) so the default weights do
// not depend on the grid size or spacing.
//
// Frames and units: world positions in the tileset ENU frame (geodesy.h), metres, z up; screen in
// pixels, x right, y DOWN (projection.h). The camera is projection.h's CameraView with perspective() or
// orthographic() projection.
//
// Thread-safety: all functions are pure (no hidden state, no I/O) and may be called from any
// number of threads at once. Bad data returns a Result with errors; nothing throws.
#pragma once

#include <clearroute/panorama_export.h>
#include <clearroute/projection.h>
#include <clearroute/result.h>

#include <array>
#include <cstddef>
#include <span>
#include <vector>

namespace clearroute {

/// The input region: a regular grid of nx x ny vertices, row-major (index = j * nx + i, i
/// increasing east, j increasing north). Borrowed: the spans must outlive every call using it.
struct PanoramaRegion {
  int nx = 0;                        ///< vertices per row (east), >= 2
  int ny = 0;                        ///< rows (north), >= 2
  double spacingM = 0;               ///< grid spacing, metres, > 0 (the parameter domain's scale)
  std::span<const float> positions;  ///< xyz per vertex (3 * nx * ny floats), tileset ENU metres
  std::span<const float> feature;    ///< f per vertex (nx * ny floats), in [0, 1]; 0 = no feature
};

/// How the control grid's node displacements are interpolated to the vertices.
enum class PanoramaControlBasis {
  Bilinear,      ///< hat functions: C0, creases along the control lines show in the shading
  CubicBSpline,  ///< uniform cubic B-splines: C2, no creases (one node beyond each side)
};

/// The energy terms, for evaluatePanoramaTerm.
enum class PanoramaTerm { Curvature, Tangential, Screen, BackFace, Occlusion, Anchor };
inline constexpr std::size_t kPanoramaTermCount = 6;

/// Weights of the terms in the total energy. The shape terms are 0 at rest and grow
/// quadratically; the visibility terms are O(1) (E_screen in [-1, 0]) or a count (E_occ, mean
/// occluding vertices per feature point, ~10-40 when a ridge hides a road). Why these defaults
/// (tuned on the ridge test, tests/runtime/test_panorama.cpp, where a 150 m ridge hides a valley
/// road; cubic B-spline control grid): with w_occ = 1, w_tang = 3 still uncovers the whole road
/// at a mean E_tang ~ 0.12 (w_tang 10 leaves 2 % hidden, 30 leaves 10 %); w_curv = 10 cuts the
/// curvature change 3x against w_curv = 1 for no visibility lost (100 starts to cost some).
/// Screen and back-face weights 1: both are O(1) and should matter as much as one occluder per
/// feature point. Anchor weight 1: moving the whole region by anchorFraction of its side costs as
/// much as one occluder per feature point (docs/design/panorama-edges.md has the measurements).
struct PanoramaWeights {
  double curvature = kDefaultCurvatureWeight;    ///< w_curv >= 0
  double tangential = kDefaultTangentialWeight;  ///< w_tang >= 0
  double screen = kDefaultScreenWeight;          ///< w_screen >= 0
  double backFace = kDefaultBackFaceWeight;      ///< w_back >= 0
  double occlusion = kDefaultOcclusionWeight;    ///< w_occ >= 0
  double anchor = kDefaultAnchorWeight;          ///< w_anchor >= 0

  static constexpr double kDefaultCurvatureWeight = 10.0;
  static constexpr double kDefaultTangentialWeight = 3.0;
  static constexpr double kDefaultScreenWeight = 1.0;
  static constexpr double kDefaultBackFaceWeight = 1.0;
  static constexpr double kDefaultOcclusionWeight = 1.0;
  static constexpr double kDefaultAnchorWeight = 1.0;
};

/// Solver and energy options. Every field is validated by validate(const PanoramaOptions&).
struct PanoramaOptions {
  PanoramaWeights weights;

  // --- E_tang (Clarenz et al. 2004): relative importance of length, area, angle preservation.
  /// alpha_l, alpha_a, alpha_c >= 0, alpha_l + alpha_a > 0. Equal weights: the paper gives no
  /// values and none of the three is more important for a map than the others.
  double alphaLength = 1.0;
  double alphaArea = 1.0;
  double alphaAngle = 1.0;

  // --- E_screen hull function h.
  /// A feature grid cell covering this many pixels on a side (this squared in area) counts as
  /// fully visible: h saturates there. 8 px: a road drawn 4-6 px wide (render.h) is then well
  /// inside its cell. > 0.
  double screenFullPixelsPerCell = 8.0;
  /// beta, the steepness of the tanh hull in units of s / s_full; 3 makes h(0) ~ -0.05 and
  /// h(s_full) ~ -0.95, so the gradient has died out well before s < 0 (silhouettes). > 0.
  double hullSteepness = 3.0;
  /// E_screen rewards only what is on screen: each feature triangle's h is multiplied by a
  /// viewport window at its projected centroid, 1 inside and falling smoothly (smoothstep) to 0
  /// at the viewport's edges over this fraction of the viewport's smaller side. Without it the
  /// solver enlarged features near a perspective camera by pulling them towards it, out of the
  /// frame (clearroute-panorama on Andorra). 0.05; in [0, 0.5) (0: no window).
  double screenMarginFraction = 0.05;

  // --- E_occ.
  /// Width of the Gaussian whose integral is h_occ, screen PIXELS (d_s is measured on screen
  /// so one value works for perspective and orthographic cameras). 1 px: with the offset below an
  /// occluder must clear the feature by ~3 px (half a drawn road) before it stops counting. A
  /// pixel is many metres far away (15 m at 9 km with a 580 px focal length), and 3 px made the
  /// solver carve cliffs in front of distant roads (bench_panorama's scene). > 0.
  double occSigmaPx = 1.0;
  /// h_occ(d) = Phi(d / sigma + offset): the offset in sigmas makes h_occ(0) = Phi(1) = 0.84,
  /// so nearly occluded features are penalised too (paper Sec. 3.2.2). Any finite value.
  double occOffsetSigmas = 1.0;
  /// Half width of the screen column in which q can occlude p, PIXELS (also the bucket width of
  /// the column binning). 3 px ~ half a drawn road width. > 0.
  double occColumnHalfWidthPx = 3.0;
  /// The column's half width is at least this many projected grid cells: occColumnHalfWidthPx
  /// is widened to occColumnMinCells * (the median on-screen x extent of a grid cell at the
  /// feature vertices, at rest; fixed for the solve so the energy stays smooth). Why: E_occ
  /// counts occluding VERTICES, and when cells are wider on screen than the column, a ridge
  /// triangle can cover p while its vertices all lie in the neighbouring columns (seen on the
  /// orthographic ridge test). 1.5: the vertices of both neighbouring columns count. >= 0
  /// (0: no widening).
  double occColumnMinCells = 1.5;
  /// Length of the smooth ramp of w_t, in GRID SPACINGS (metres = this * spacingM): an occluder
  /// must be at least this much nearer the eye than p to count fully. One cell: smooth, yet the
  /// terrain right beside a feature (the road's own embankment) barely counts. > 0.
  double occDepthRampCells = 1.0;

  // --- The control grid and the optimiser.
  /// Interpolation of the control grid. Cubic B-splines by default: with bilinear hats the
  /// displacement bends only along the control lines, and those creases read as terraces in
  /// the shaded panorama (bench_panorama's scene).
  PanoramaControlBasis controlBasis = PanoramaControlBasis::CubicBSpline;
  /// Control node spacing of the coarsest level, in grid VERTICES (>= 1). 32: on a 256 x 256
  /// region the first level has 9 x 9 nodes, coarse enough to move whole ridges.
  int controlSpacingVertices = 32;
  /// Coarse-to-fine levels (>= 1); level k has spacing controlSpacingVertices / 2^k (at least 1);
  /// each level starts from the least-squares fit of the previous level's displacement (exact
  /// for halved spacings, whose spaces are nested).
  /// 4: 32, 16, 8, 4 vertices (200 m at 50 m spacing, about a road's hairpin). Measured on the
  /// Andorra bake's tile 3_4 (257 x 257, roads, camera 1 km south of it and 400 m up): 3 levels
  /// with gradientTolerance 1e-5 left 8.5 % of the road vertices hidden at E_tang 0.17; 4 levels
  /// with 1e-6 leave 4.4 % at E_tang 0.09, in 15-20 s.
  int levels = 4;
  /// L-BFGS iterations per level (>= 1), restarts included. 100: enough for convergence on the
  /// test cases while a 256 x 256 region stays well within the 60 s budget (README, Benchmarks).
  int maxIterationsPerLevel = 100;
  /// L-BFGS gradient tolerance: a level stops when |g| <= eps or |g| <= eps * |x| (LBFGSParam
  /// epsilon and epsilon_rel; x are the control values in grid spacings, the energy O(1)). > 0.
  /// 1e-6: 1e-5 stopped the Andorra case early (see levels); below 1e-6 nothing changed.
  double gradientTolerance = 1e-6;
  /// L-BFGS delta-convergence (relative decrease of the energy over 3 iterations, LBFGSParam::
  /// delta) >= 0. 1e-6: stop when the last digits stop improving.
  double relativeDecreaseTolerance = 1e-6;
  /// Which displacement components are free (east, north, up). Default all three: Degener &
  /// Klein deform in 3D (their rearrangements slide and tilt terrain, Sec. 2.1), and E_tang
  /// keeps the tangential part in check. At least one must be true.
  bool freeEast = true;
  bool freeNorth = true;
  bool freeUp = true;
  /// Keep the border vertices where they are (the border control nodes have no displacement).
  /// Default true, for two reasons: the shape terms are blind to rigid motions, so a free region
  /// would rather swing or slide as a whole in front of the camera than deform (the "solution"
  /// the solver finds on the ridge test without it); and a pinned border joins the deformed
  /// region seamlessly to the unchanged terrain around it.
  bool fixBoundary = true;
  /// Width of the border band over which the displacement (and the feature weight) fades to
  /// zero, as a fraction of the region's smaller side (see "Border taper" above); in [0, 0.5), 0:
  /// no taper (the border is still pinned by fixBoundary). Why: with the border only pinned, a
  /// feature that leaves the region (a route running to its far edge) was raised next to the
  /// border into a cone: on the synthetic pass road 1.3 km of displacement within 800 m of the
  /// border, slopes of 67 degrees where the terrain had 20, and the cone's edge showed against the
  /// sky. 0.125: 32 vertices (1.6 km at 50 m) of a 256-vertex region, enough for the terrain to
  /// rise at the slopes it already has (docs/design/panorama-edges.md).
  double borderTaperFraction = 0.125;
  /// E_anchor's length scale L as a fraction of the region's side (> 0). 0.025, 320 m on a
  /// 256-vertex region at 50 m: moving the whole region that far costs as much as one occluder per
  /// feature point, while the few hundred metres features need over a small part of it stay
  /// cheap. On Grandvalira it cut the mean displacement from 334 m to 59 m (the largest from 1.6 to
  /// 0.8 km) for the same 99.7-99.8 % visible; with L three times longer the interior still sank
  /// by up to 1.2 km (docs/design/panorama-edges.md).
  double anchorFraction = 0.025;
};

/// Each term's (unweighted) value and the weighted total (the energy the solver minimises).
struct PanoramaEnergies {
  double curvature = 0;   ///< E_curv, dimensionless, 0 at the identity
  double tangential = 0;  ///< E_tang, dimensionless, 0 at the identity (its minimum)
  double screen = 0;      ///< E_screen, in [-1, 0]
  double backFace = 0;    ///< E_back, >= 0
  double occlusion = 0;   ///< E_occ, mean weighted occluder count per feature point, >= 0
  double anchor = 0;      ///< E_anchor, dimensionless, 0 at the identity
  double total = 0;       ///< sum of weights * terms
};

/// One term's value and its gradient with respect to the deformed vertex positions.
struct PanoramaTermGradient {
  double value = 0;               ///< the (unweighted) term
  std::vector<double> gradient;   ///< d value / d x_B, xyz per vertex (3 * nx * ny), per ENU metre
};

/// The solver's output.
struct PanoramaResult {
  std::vector<float> positions;        ///< deformed x_B, xyz per vertex (3 * nx * ny), ENU metres
  PanoramaEnergies before;             ///< at the identity
  PanoramaEnergies after;              ///< at the result
  /// L-BFGS iterations (accepted steps) on each level, coarse first, restarts included: after a
  /// line-search failure the solver restarts from the best point seen (up to 3 times per level),
  /// within the level's maxIterationsPerLevel.
  std::vector<int> iterationsPerLevel;
  std::vector<int> evaluationsPerLevel;  ///< energy + gradient evaluations on each level (exact)
  double wallSeconds = 0;              ///< wall time of solvePanorama, seconds
  /// The finest level's control grid, every node (those the border pinning eliminated too):
  /// controlNx x controlNy nodes, row-major like the vertices, s = controlSpacingVertices apart.
  /// Bilinear: node a at vertex column min(a * s, nx - 1) (the last cell may be shorter);
  /// CubicBSpline: node a at vertex column (a - 1) * s (one node before the region, up to two
  /// past it); rows alike. Displacement xyz per node, ENU metres: a vertex's displacement is the
  /// tensor-product interpolation (options.controlBasis) of these times the border taper tau.
  int controlNx = 0;
  int controlNy = 0;
  int controlSpacingVertices = 0;
  std::vector<double> controlDisplacement;
};

/// Checks the options; each error names the field.
CLEARROUTE_PANORAMA_EXPORT ErrorList validate(const PanoramaOptions& options);

/// Checks region, camera and options together: sizes (positions 3 * nx * ny, feature nx * ny,
/// nx, ny >= 2, spacing > 0), finite positions and features in [0, 1], a non-empty feature set
/// (some f > 0), a camera whose viewport is positive and which sees the region (at least one
/// vertex inside the view frustum: NDC in [-1, 1]^3) and at least one feature vertex.
CLEARROUTE_PANORAMA_EXPORT ErrorList validate(const PanoramaRegion& region, const CameraView& camera, const PanoramaOptions& options);

/// All terms at the deformed positions `deformed` (xyz per vertex, 3 * nx * ny, ENU metres;
/// pass the region's own positions for the identity). Errors: as validate, and a size mismatch
/// or non-finite `deformed`.
CLEARROUTE_PANORAMA_EXPORT Result<PanoramaEnergies> evaluatePanoramaEnergies(const PanoramaRegion& region, const CameraView& camera,
                                                  const PanoramaOptions& options, std::span<const double> deformed);

/// One term and its analytic gradient w.r.t. the deformed vertex positions (for tests against
/// finite differences, and for callers who want to see where a term pulls). Same inputs and
/// errors as evaluatePanoramaEnergies.
CLEARROUTE_PANORAMA_EXPORT Result<PanoramaTermGradient> evaluatePanoramaTerm(const PanoramaRegion& region, const CameraView& camera,
                                                  const PanoramaOptions& options, PanoramaTerm term,
                                                  std::span<const double> deformed);

/// Minimises the total energy over the control-grid displacement, coarse to fine, starting at the
/// identity. Errors: as validate. An optimiser failure on a level (LBFGS++ line search) is not an
/// error: the best point so far is kept and a warning says which level stopped and why.
CLEARROUTE_PANORAMA_EXPORT Result<PanoramaResult> solvePanorama(const PanoramaRegion& region, const CameraView& camera,
                                     const PanoramaOptions& options);

}  // namespace clearroute
