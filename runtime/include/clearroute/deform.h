// clearroute runtime: the occlusion-free per-frame terrain deformation of Takahashi et al. 2006:
// its options and the field as it is drawn (the view object that makes it: occlusion_free_view.h).
// The steps are private to runtime/src/deform/.
//
// One frame (deformFrame, deform_frame.h):
//   1. select the landmarks of the frame's area (Sec. 4.4; select_landmarks.h);
//   2. arrange them on the screen between their perspective positions p_i and their positions
//      q_i on the horizontal plane at the car's height, r_i = (1 - t_i) q_i + t_i p_i (Sec. 5;
//      arrange_landmarks.h);
//   3. fit a smooth field to the arrangement with multilevel B-splines (Sec. 6.1; mba.h) over the
//      deformation area, zero outside it (Sec. 6.2), and move every terrain point on the screen
//      the way the field says, at its own eye depth (Sec. 6.1, Fig. 9).
// Over frames (Sec. 7.2): the fields of 2M + 1 frames are blended with Gaussian weights
// (blendFields, temporal_blend.h). B-splines are linear in their control points and every frame's lattice lies on
// one world-aligned knot grid, so blending the lattices blends the fields exactly.
//
// Where we depart from the paper, each measured (docs/design/occlusion-free.md): we fit the
// flattening phi = 1 - t, not the 3D displacement (a displacement surface carries the terrain's
// relief, which 80 m knots smear into the road beside a ridge); keyframes at 1 Hz; the drawn phi is
// clamped to [0, 1]; route samples become landmarks; a visibility floor from the route's own sight
// lines; and each displayed frame's own repair.
//
// Frames and units: world = the tileset ENU frame, metres, z up; phi is dimensionless, over the
// ORIGINAL horizontal position (e, n). Screen = pixels, x right, y down (projection.h).
// Texture and shading keep coming from the original geometry (the renderer is given the original
// normals and texcoords).
// Thread-safety: pure functions; safe to call concurrently.
#pragma once

#include <clearroute/deform_export.h>
#include <clearroute/projection.h>
#include <clearroute/result.h>
#include <clearroute/tile.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace clearroute {

/// The double-sized screen of Sec. 4.4, as a factor on the viewport's NDC extent.
inline constexpr double kDefaultRegionScreenScale = 2.0;
/// Radius of the deformation area around the car, metres. The paper leaves it open. Why 5 km: the
/// route is measured 3 km ahead of the car (visibility.h) and the camera is ~0.7 km behind it, so
/// every occluder of a measured route point lies within ~3.5 km of the car; the last 1.5 km are
/// the fade band, far enough from the eye that incoming landmarks are not perceived (Sec. 6.2).
inline constexpr double kDefaultRegionRadiusM = 5000;

/// Where the deformation acts and how its boundary fades.
struct RegionOptions {
  double radiusM = kDefaultRegionRadiusM;          ///< horizontal distance from the car, metres, > 0
  double screenScale = kDefaultRegionScreenScale;  ///< NDC half-extent of the region's screen, >= 1
  double radialFadeM = 1500;  ///< width of the fade band inside the radius, metres (0 < fade <= radius)
  double screenFadeNdc = 0.5; ///< width of the fade band inside the screen edge, NDC units (> 0)
};

/// Which landmarks are selected (Sec. 4.4), with defaults and reasons.
struct SelectionOptions {
  RegionOptions region;
  /// Keep only terrain landmarks that lie on a silhouette for a sampled view direction within
  /// silhouetteAngleDeg of the direction from the eye to the landmark (their view mask, tile.h).
  /// A landmark that is not a silhouette from here cannot hide anything behind it, and dropping it
  /// halves the landmark count. 18 deg: 1.4 times the mean spacing of the bake's 128 directions
  /// on the hemisphere (13 deg), so at least one sampled direction is always in reach.
  bool silhouettesForView = true;
  double silhouetteAngleDeg = 18;
  /// Road landmarks on other roads within this distance (metres, horizontal) of a junction on the
  /// route are kept too, so the shapes of the roads leaving the route survive (Sec. 4.4, Fig. 5b).
  double junctionRadiusM = 300;
  /// Where we add to the paper: points of the route itself every routeSampleSpacingM metres
  /// (route distance) become road landmarks too (0 = off, the paper's road landmarks only; else at
  /// least 1 m). The
  /// paper's road landmarks sit at curvature extrema, inflections, junctions and dead ends; on a
  /// long straight or gently bending stretch behind a ridge they are too sparse for the side test
  /// (Sec. 5.2) to keep the ridge's landmarks off the route between them.
  double routeSampleSpacingM = 100;
};

// The paper's constants (Sec. 5.2: "set to 0.1, 0.5, and 0.1 in our experiment"; "delta = 0.2").
inline constexpr double kArrangeKa = 0.1;     ///< spring keeping the CDT neighbour distances of q
inline constexpr double kArrangeKb = 0.5;     ///< spring pulling r_i towards p_i
inline constexpr double kArrangeKc = 0.1;     ///< spring pulling r_i towards its neighbours' mean
inline constexpr double kArrangeDelta = 0.2;  ///< margin of t beyond [0, 1]

struct ArrangeOptions {
  double ka = kArrangeKa;
  double kb = kArrangeKb;
  double kc = kArrangeKc;
  double delta = kArrangeDelta;
  /// Iteration caps of step one (roads) and step two (terrain); an iteration is one Gauss-Seidel
  /// sweep over the moving landmarks. The steps are scaled by the springs' stiffness, so a typical
  /// frame converges in 10 to 30 sweeps; 60 bounds the worst case within the time budget.
  int maxRoadIterations = 60;
  int maxTerrainIterations = 60;
  /// Cap on the sweeps of the checked relaxation of the terrain the conditions held back (every
  /// move tested, so dearer per sweep); 10 sweeps settle most of them to the tolerance.
  int maxPolishIterations = 10;
  /// A landmark has settled when a sweep moves it by no more than this, pixels; a relaxation ends
  /// when every landmark has settled. A tenth of a pixel is invisible on screen and well inside
  /// what the displacement surface (Sec. 6) resolves.
  double tolerancePx = 0.1;
  /// Scale of each landmark's step: 1 moves it to the equilibrium of the linearised springs acting
  /// on it (with only kb, straight to p). Values in (0, 2) converge; about 1.5 (over-relaxation)
  /// saved a third of the sweeps on the benchmark frame, but 1 keeps every step inside what the
  /// springs ask for.
  double stepScale = 1.0;
  /// Width of the fallback's fade, in rings of CDT neighbours: around landmarks pulled back to q,
  /// t returns to the relaxed value over this many rings so the patch does not fold its
  /// surroundings. 2 rings: each ring then takes a third of the displacement, which the
  /// triangles of a typical frame absorb without folding.
  int fallbackRings = 2;
  /// Cap on the sweeps of the checked approach that moves the pulled-back patches towards the
  /// relaxed arrangement again (each sweep moves every landmark that has not arrived as far as the
  /// conditions allow). Landmarks not arrived by then stay where they are, valid. 10 sweeps let a
  /// patch of the default width recover most of the way within the time budget.
  int maxApproachSweeps = 10;
  /// How often a move that would fold a triangle or cross a road is halved before it is dropped
  /// for this sweep. Six halvings bring a step below 2 % of its size.
  int maxBacktracks = 6;
  /// Samples of t over [-delta, 1 + delta] (end points included) when a terrain landmark's side
  /// must be restored (Sec. 5.2, "by sampling the range"). 15 gives steps of 0.1 in t, a few
  /// pixels for typical |p - q|; the checked relaxation afterwards closes the rest of the gap.
  int sideSamples = 15;
  /// |p - q| at or below this, pixels: the landmark is degenerate, t is irrelevant and it keeps
  /// r = p = q (t reported as 0).
  double degenerateDistancePx = 1e-9;
};

struct MbaOptions {
  /// Number of levels of the hierarchy, >= 1. The finest level has the caller's spacing h; level
  /// k coarser has h * 2^k, so the coarsest has h * 2^(levels - 1), and cellsX and cellsY must be
  /// divisible by 2^(levels - 1). Default 6: on the 128-cell domain of the benchmark the coarsest
  /// lattice then has 4 x 4 cells. Lee et al. start from a lattice with a few cells over the whole
  /// domain so the first BA captures the global, low-frequency shape; a landmark's displacement then
  /// spreads about 2 coarsest spacings (64 h) and each finer level adds detail. Takahashi Sec. 6.1
  /// controls smoothness with the finest level, which here is the caller's h.
  int levels = 6;
  /// Fit and subtract the least-squares plane per channel first, add it back exactly at the end
  /// (see the file comment; a departure from Lee et al., who have no trend). With fewer than 3
  /// points, or points (nearly) on one line, the trend is the mean value instead.
  /// false: Lee et al. exactly, the field decays to 0 away from the data.
  bool fitAffineTrend = true;
};

/// Where we add to the paper: a floor under the flattening from the route's own sight lines. For
/// each route sample ahead a keyframe walks the terrain in the vertical plane through the eye and
/// the sample (in that plane p and q of every point lie on one screen line, so "the terrain in front
/// ends below the sample" is linear in phi) and asks for the flattening that shows it in the worst
/// case of what its frames will draw; the sample and its whole sight line take it, as constraints of
/// a second, smoother field. A frame's flattening is the larger of the two fields. Why: on real
/// DEMs most of the route perspective hides is hidden by the slope right beside the road, where no
/// landmark lies. Defaults and their measurements: docs/design/occlusion-free.md, section 3.4.
struct VisibilityFloorOptions {
  bool enabled = true;
  double sampleSpacingM = 20;   ///< route samples, metres along the route (the metric uses 10)
  double lookAheadM = 3000;     ///< as far as the metric looks (visibility.h)
  double marchStepM = 25;       ///< terrain samples along each sight line, metres (half a DEM cell)
  double fineRunM = 100;        ///< ... and over the last fineRunM before the sample, every fineStepM
  double fineStepM = 4;
  /// Terrain less than this much nearer the eye than the sample does not count as hiding it: the
  /// route-visibility metric's own tolerance (VisibilityOptions::depthBiasM) plus a metre.
  double depthToleranceM = 3;
  double marginPx = 3;          ///< the occluder must end this far below the sample on screen
  /// phi found for one frame is scaled by this (and capped at 1): the smooth fit undershoots an
  /// isolated peak and the temporal blend averages the floors of 2M + 1 keyframes.
  double headroom = 6;
  double cellM = 40;            ///< floor constraints are merged per cell of this size, metres
  /// The floor's field has knots this many of the main lattice's apart (4: ~320 m), and this many
  /// levels: smooth at the scale of a sight line's last few hundred metres, so a route sample and
  /// the terrain in front of it get nearly the same phi, as the walk assumes.
  int coarsening = 4;
  int levels = 4;
  /// The worst case the walk guards against. true: every landmark field and the earlier floors of
  /// the whole blend window the keyframe's floor will be drawn with (the frames that blend it blend
  /// keyframes k - 2M - 1 .. k + 2M + 1, so fields are made 3M + 2 keyframes ahead); false: only the
  /// landmark fields of the keyframes already made when it is made (k - 2M - 1 .. k; the floor
  /// until the view object, measured in docs/design/occlusion-free.md).
  bool wholeWindow = true;
};

/// Where we add to the paper (2): each displayed frame's own check. The keyframe floors hold in
/// their keyframes' cameras and in the worst case over the blend's range, but a frame is drawn in
/// its own camera, between keyframes, and a route that runs along a ridge line within a pixel of
/// its silhouette can slip behind it by a fraction of a pixel. For each route sample ahead that the
/// perspective view shows, the frame walks the sight line with the flattening exactly as it will be
/// drawn; where the terrain in front would end closer below the sample than it does in the
/// perspective view (or than marginPx, whichever is less), the least uniform flattening that
/// restores it is found (as for the floor), and the terrain points that still hide it (and the
/// sample, if it is flattened less) are raised to it through a flat-topped smooth kernel. A raise
/// starts from nothing as a sample reaches that clearance, so it comes in smoothly as the view
/// moves (docs/design/occlusion-free.md).
struct VisibilityRepairOptions {
  bool enabled = true;
  double sampleSpacingM = 20;  ///< route samples checked, metres along the route (up to the floor's look-ahead)
  /// Terrain samples along each sight line, metres, and the floor's fine steps over its last
  /// fineRunM: the floors have already lowered the ridges between the eye and the route, and what
  /// the repair catches is the terrain right in front of it.
  double marchStepM = 50;
  double marginPx = 1;         ///< the terrain in front must end this far below the sample on screen
  double innerRadiusM = 60;    ///< full raise within this distance of a raised point (> the field's sample diagonal)
  double outerRadiusM = 180;   ///< ... fading to nothing here
};

/// The paper's temporal half-width (Sec. 7.2): 2M + 1 frames are blended.
inline constexpr int kDefaultTemporalM = 4;

struct DeformOptions {
  SelectionOptions selection;  ///< Sec. 4.4: area, landmarks
  ArrangeOptions arrange;      ///< Sec. 5: ka, kb, kc, delta and the relaxation
  /// Sec. 6.1: the B-spline hierarchy. The finest lattice has latticeCells cells across the
  /// area's bounding square (2 * radius plus two cells of margin): 128 cells over ~10 km gives
  /// knots ~80 m apart, a little over the DEM's 50 m (smooth at a hairpin's scale); 6 levels start
  /// from 4 x 4 cells over the area. The paper gives no numbers; these are ours.
  MbaOptions mba{6, false};
  int latticeCells = 128;
  /// Zero constraints (phi = 0) outside the deformation area (Sec. 6.2), on a grid of this many
  /// finest cells, and along its boundary. Why a grid and not only the boundary: MBA spreads a
  /// constraint about two coarsest knots, so without them the field would leak out of the area.
  int exteriorEveryCells = 2;
  /// Gaussian sigma of the temporal weights, in keyframes (Sec. 7.2 says "Gaussian-like"). 3: with
  /// M = 4 the weights fall to a third at the window's edge and then taper to zero (measured in
  /// docs/design/occlusion-free.md, section 3.3).
  int temporalM = kDefaultTemporalM;
  double temporalSigmaFrames = 3;
  /// Where we depart from the paper: the deformation runs on keyframes at this rate (Hz), and the
  /// 2M + 1 frames of Sec. 7.2 are keyframes; every displayed frame blends the keyframes around
  /// it with weights continuous in its time. Deforming every one of a head unit's 10 frames a
  /// second makes the landmarks' small frame-to-frame changes a visible shimmer (section 3.3 of
  /// docs/design/occlusion-free.md). Drives at or below this rate deform every frame.
  double keyframeRateHz = 1;
  /// Spacing of the sampled field (SampledField) in knots of the finest lattice.
  double sampleStepKnots = 1.0 / 3;
  VisibilityFloorOptions floor;
  VisibilityRepairOptions repair;
};

/// Checks the options; the errors name the wrong field.
CLEARROUTE_DEFORM_EXPORT ErrorList validate(const DeformOptions& options);

/// The most steps one walk may take: route samples over the look-ahead (lookAheadM / the floor's or
/// the repair's sampleSpacingM, checked by validate()), a sight line's fine steps (fineRunM /
/// fineStepM, the same), and a sight line's coarse steps from the eye (run / marchStepM: a sight
/// line longer than that, from an eye thousands of kilometres away, is not walked).
inline constexpr double kMaxWalkSteps = 100000;

/// Terrain heights on a regular ENU grid (metres), for sight-line tests. NaN where the tile has
/// no triangle.
struct HeightRaster {
  double x0 = 0, y0 = 0, step = 1;  ///< first sample and spacing, ENU metres
  int nx = 0, ny = 0;
  std::vector<float> h;
  std::vector<std::int32_t> triangle;  ///< per node: the tile triangle holding it (index / 3), -1 none
};

/// Samples a tile's terrain mesh at the nodes of a regular ENU grid stepM apart (linear on its
/// triangles). Pure; a few milliseconds per tile, so callers keep it while the tile is in use.
CLEARROUTE_DEFORM_EXPORT HeightRaster rasterizeHeights(const TileMesh& tile, double stepM);

/// The height at (e, n) from the first raster that covers it, bilinear; NaN where none does.
CLEARROUTE_DEFORM_EXPORT double heightAt(std::span<const HeightRaster* const> rasters, double e, double n);

/// A tile and its raster (rasterizeHeights of that tile), for locating points on the mesh.
struct LocatedTile {
  const TileMesh* tile = nullptr;
  const HeightRaster* raster = nullptr;
};

/// What one keyframe's steps 1 to 3 measured (deform_frame.h makes them; the view reports the
/// newest in ViewUpdate::newest).
struct KeyframeMeasures {
  int terrainLandmarks = 0, roadLandmarks = 0, edges = 0;
  double displacementPxMedian = 0, displacementPxMax = 0;  ///< |r_i - p_i|, pixels, over landmarks
  int sideViolations = 0, foldOvers = 0, fallbacks = 0;    ///< arrange_landmarks.h's definitions
  double fitMaxResidual = 0;   ///< MBA residual of phi at the constraints
  int floorSamples = 0;        ///< route samples that needed a flattening floor
  double floorMax = 0;         ///< the largest floor
  double floorMs = 0;          ///< wall ms of the sight-line walk
  double selectMs = 0, cdtMs = 0, springsMs = 0, mbaFitMs = 0;  ///< stage timings, wall ms
};

/// A 1-channel field sampled on a regular ENU grid, for applying it to hundreds of thousands of
/// vertices per frame: bilinear between samples costs a few nanoseconds a vertex, against the
/// basis and 16 multiply-adds of the exact B-spline (mba.h evaluateMba). With samples a third of
/// a knot apart the bilinear error is a small fraction of the field's change over a knot.
/// Everything drawn in a deformed frame (terrain, route, roads, car) goes through the same sampled
/// field, so they stay consistent with each other.
struct SampledField {
  double x0 = 0, y0 = 0;  ///< first sample, ENU metres
  double step = 1;        ///< sample spacing, metres
  int nx = 0, ny = 0;     ///< samples along east and north
  std::vector<float> v;   ///< one value per sample, row-major from (x0, y0)
};

/// The field at (e, n) (ENU metres), bilinear; 0 outside the samples (and for a malformed field).
/// Inline: it runs for every vertex of every drawn tile.
inline double sampleAt(const SampledField& f, double e, double n) {
  if (f.nx < 2 || f.ny < 2 || f.v.size() != static_cast<std::size_t>(f.nx) * static_cast<std::size_t>(f.ny)) return 0;
  const double gx = (e - f.x0) / f.step, gy = (n - f.y0) / f.step;
  if (!(gx >= 0 && gy >= 0 && gx <= f.nx - 1 && gy <= f.ny - 1)) return 0;
  const int i = gx < f.nx - 1 ? static_cast<int>(gx) : f.nx - 2, j = gy < f.ny - 1 ? static_cast<int>(gy) : f.ny - 2;
  const double fx = gx - i, fy = gy - j;
  const float* a = f.v.data() + static_cast<std::size_t>(j) * static_cast<std::size_t>(f.nx) + static_cast<std::size_t>(i);
  const float* b = a + f.nx;
  const double lo = a[0] + fx * (a[1] - a[0]), hi = b[0] + fx * (b[1] - b[0]);
  return lo + fy * (hi - lo);
}

/// A frame's deformation as it is drawn: the (blended) flattening in that frame's view.
struct ViewDeformation {
  CameraView camera;        ///< the frame's camera
  double planeHeightM = 0;  ///< the car's height (ENU metres): the horizontal plane of q (Sec. 5.1)
  SampledField flattening;  ///< phi over original horizontal positions
};

/// The deformed position of the original terrain point s (ENU metres): its screen point moved from
/// p(s) towards q(s) by phi(s), unprojected at its eye depth. Points behind the eye or where phi
/// is 0 are unchanged.
CLEARROUTE_DEFORM_EXPORT Enu deformPoint(const ViewDeformation& d, const Enu& s);

/// A point draped on the terrain mesh (a route or road point), deformed as the mesh is drawn: the
/// deformed vertices of the triangle under it, interpolated linearly, plus the point's own offset
/// from that triangle (so tunnel points keep their depth below the surface). deformPoint of the
/// point itself would differ from the drawn triangle by the deformation's curvature over the
/// triangle, a metre or so, which at grazing angles puts a draped route metres under the surface
/// along the line of sight. Points on no tile's mesh fall back to deformPoint.
CLEARROUTE_DEFORM_EXPORT Enu deformDraped(const ViewDeformation& d, std::span<const LocatedTile> tiles, const Enu& p);

/// deformPoint for every vertex (xyz per vertex, ENU metres). out.size() must equal in.size();
/// returns false (out untouched) otherwise.
CLEARROUTE_DEFORM_EXPORT bool deformPositions(const ViewDeformation& d, std::span<const float> in, std::span<float> out);

}  // namespace clearroute
