// Stage "extract_road_landmarks": curvature landmarks on one road polyline (Takahashi et al. 2006,
// Sec. 4.3: road landmarks are "points of extrema in curvature and inflection points where the signs
// of curvatures change on the road, as well as its dead ends and junction points").
//
// This kernel finds the first two kinds on one polyline; dead ends and junctions come from the road
// network's topology elsewhere, so here they are only enum values. The paper gives no procedure;
// the choices below (resample, Gaussian smoothing, thresholds with hysteresis) are ours and are
// documented where they are made. Pure functions, thread-safe, no I/O.
#pragma once

#include <clearroute/tile.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace clearroute::bake {

/// Kind of road landmark. The values are stored in tiles: they are stable, never renumber or reuse
/// them (0 is deliberately not a kind, so zeroed memory is not a valid landmark).
// The landmark kinds are part of the tile format, so they are defined with it.
using clearroute::RoadLandmarkKind;

/// Tuning of findCurvatureLandmarks. Lengths in metres along the road, curvatures in 1/m.
/// The defaults suit OpenStreetMap roads traced over imagery (digitising noise of a few metres,
/// vertices every 5-50 m) used against a 30-90 m DEM (SRTM3 here: ~70 x 93 m posts): road detail
/// much below ~30 m can neither be seen in the terrain nor be trusted in the data. The tests hold
/// them to: no false landmark with +-2 m of noise on vertices 20 m apart and a 30 m hairpin
/// located within 10 m (while choosing them: still no false landmark at +-3 m over 1000 noise
/// patterns of a hairpin and of a 2 km straight).
struct RoadLandmarkOptions {
  /// Arc-length step of the uniform resampling. 10 m resolves a 30 m hairpin (~10 samples over
  /// its 94 m) and is finer than the smoothing, so it does not itself filter. Rounded so that a
  /// whole number of steps spans the road. Must be > 0 (<= 0 means one step: no landmarks).
  double resampleStepM = 10;
  /// Gaussian sigma of the smoothing along arc length. 20 m averages noise over 2-4 OSM vertices
  /// and still separates bends ~2 sigma apart. Smoothing shrinks bends (a circle of radius R to
  /// R exp(-sigma^2 / 2 R^2)), so a 30 m hairpin reads ~25 % too sharp; landmark positions do not
  /// move, and at the radii the thresholds are about (>= 120 m) the bias is < 1.5 %. (At 15 m,
  /// +-3 m of noise on 20 m vertices faked an inflection on ~2 % of hairpins; at 20 m, none.)
  double smoothingSigmaM = 20;
  /// |curvature| a turn must exceed to have an extremum: radius < 120 m, a bend a driver slows for
  /// and which the terrain deformation should keep sharp.
  double minCurvature = 1.0 / 120;
  /// A turn that is cut by an end margin (or that fills a closed loop) shows no peak of its own;
  /// it gets an extremum only if its peak exceeds the curvature where it is cut (the loop's
  /// minimum) by this factor: peak >= (1 + extremumProminence) * cut. So a constant-curvature
  /// arc has none. (A turn bounded on both sides rises from and falls back below minCurvature:
  /// it always peaks.)
  double extremumProminence = 0.1;
  /// An inflection needs the curvature to swing from below -this to above +this (or back):
  /// radius 800 m, so that gentle valley roads drifting around zero curvature flip no sign.
  double inflectionHysteresis = 1.0 / 800;
  /// Two consecutive inflections closer than this bound a wiggle shorter than the DEM resolves;
  /// both are dropped.
  double minInflectionSeparationM = 30;
  /// Each turn with an extremum, and each bend between inflections (or between an inflection and
  /// an end margin), must turn the heading by at least this many degrees; a bend that does not
  /// is merged into its neighbours together with the inflections that bound it. Digitising noise
  /// swings the curvature past any useful threshold, but the heading only by a few degrees
  /// (without this, +-2 m of noise on 20 m vertices faked ~9 inflections per km of straight; a
  /// hysteresis high enough to stop them, 1/300 m, would also lose gentle S-bends). A bend under
  /// 10 degrees is not one the deformation needs to keep.
  double minBendTurnDeg = 10;
  /// Open roads only: no landmark within this arc length of either end. The smoothing reflects
  /// the road through its end vertices, which forces zero curvature at the ends and pins the
  /// smoothed curve to the (noisy) end vertex; at 2 sigma a reflected arc's curvature is back to
  /// 95 % of its value, which the prominence test needs. The ends are dead-end or junction
  /// landmarks themselves, so little is lost.
  double endMarginM = 40;
};

/// A curvature landmark on a road polyline.
struct CurvatureLandmark {
  RoadLandmarkKind kind = RoadLandmarkKind::CurvatureExtremum;  ///< CurvatureExtremum or Inflection
  double arcLengthM = 0;            ///< along the input polyline from its first vertex, [0, length]
  std::array<double, 2> xy{};       ///< metres, input frame: on the ORIGINAL polyline at arcLengthM
  double curvature = 0;             ///< 1/m, of the smoothed road, signed: left (counter-clockwise
                                    ///< for x east, y north) > 0. Extremum: the turn's peak; inflection: 0
  std::size_t nearestVertex = 0;    ///< input vertex nearest in arc length (lower index on ties;
                                    ///< 0, not n-1, on a closed polyline), to attach an OSM node id
};

/// Curvature extrema and inflection points of one road, sorted by arc length.
///
/// `polyline`: vertices in a metric plane (metres, e.g. projected easting/northing), in driving
/// order; repeated vertices are allowed. If the last vertex equals the first (within 1 mm, and at
/// least 4 vertices) the road is a closed loop and is treated periodically: no ends, no margins.
/// Fewer than 2 vertices or zero length give no landmarks. Pass whole roads (chains of ways
/// between junctions, or a route), not fragments: nothing is found within endMarginM of an end.
///
/// Steps: resample uniformly by arc length; smooth x(s), y(s) with a Gaussian (open ends: point
/// reflection through the end vertex, which continues a straight exactly and keeps the smoothed
/// curvature one-signed up to the end if the road's is, so ends create no inflection); signed
/// curvature from central differences of the smoothed samples.
/// Extrema: a *turn* is a maximal run of samples with |k| > minCurvature and one sign; it has one
/// extremum (so a hairpin gives exactly one) if it peaks (see extremumProminence) and turns by
/// minBendTurnDeg. Its curvature is the turn's largest |k|. Departure: its position is not that
/// sample but the centroid of the peak above half its height, weighted by the excess over the
/// half: the same on a sharp peak, but stable on the flat top of a circular bend (a 30 m
/// hairpin is one), where +-2 m of noise moved the argmax by up to ~20 m, the centroid < 7 m.
/// Inflections: a swing of k from beyond -inflectionHysteresis to beyond +inflectionHysteresis or
/// back; it lies at the zero crossing of k where the heading is extremal between the two (robust
/// to noise that recrosses 0); then minInflectionSeparationM and minBendTurnDeg prune wiggles.
std::vector<CurvatureLandmark> findCurvatureLandmarks(std::span<const std::array<double, 2>> polyline,
                                                      const RoadLandmarkOptions& options = {});

/// Number of hairpins on a route: "heading reversals of more than 150 degrees within 150 m of
/// road" (how the Andorra data set counts the hairpins of its suggested routes), made precise as follows. The
/// heading is that of the raw polyline's segments, unwrapped along the road (repeated vertices
/// skipped; the turn at a vertex taken in (-180, 180]). A *reversal* is a run of segments p..q
/// whose gap (the road between the end of p and the start of q) is under 150 m and whose net
/// heading change from p to q (unwrapped: the integral of the turning, not the angle between the
/// end directions) exceeds 150 degrees in magnitude. The count is the largest number of
/// reversals that share no segment, found greedily by earliest end (which is optimal).
/// So a 180 degree hairpin counts 1, six alternating switchbacks 6 however short the legs, a
/// full loop within 300 m 2, an S-bend of two 90 degree bends 0. On the four routes of that
/// README (its own routing: only the `oneway` tag restricts) this gives its counts 14, 15, 5 and
/// 17; letting reversals share their end segment gave 15 on route 1 (two roundabouts in a row),
/// a fixed 150 m sliding window 12, 20, 5, 21. A closed polyline is read as open. Not smoothed:
/// net turning only depends on the two end segments' headings (+-2 m of noise on 20 m segments
/// moves it by at most ~30 degrees, typically a few). Pure.
int countHairpins(std::span<const std::array<double, 2>> polyline);

/// Where those hairpins are: for each, the arc length (metres from the first vertex) midway
/// between the two segments that reverse. Pure.
std::vector<double> findHairpins(std::span<const std::array<double, 2>> polyline);

}  // namespace clearroute::bake
