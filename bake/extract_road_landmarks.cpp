// Curvature landmarks (Takahashi et al. 2006, Sec. 4.3). The paper only names the landmark kinds;
// resampling, smoothing, thresholds with hysteresis, the minimum turn of a bend, end margins and
// the peak-centroid position of an extremum are our choices (reasons in the header). Dead ends
// and junctions are left to the network topology.
#include "extract_road_landmarks.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace clearroute::bake {

namespace {

using Point = std::array<double, 2>;

double cross(const Point& a, const Point& b) { return a[0] * b[1] - a[1] * b[0]; }

/// Cumulative arc length at each vertex, metres; cum[0] = 0.
std::vector<double> cumulativeLength(std::span<const Point> poly) {
  std::vector<double> cum(poly.size(), 0.0);
  for (std::size_t i = 1; i < poly.size(); ++i)
    cum[i] = cum[i - 1] + std::hypot(poly[i][0] - poly[i - 1][0], poly[i][1] - poly[i - 1][1]);
  return cum;
}

/// The point of the polyline at arc length s (clamped to [0, length]); zero-length segments are
/// never chosen because upper_bound skips past equal cumulative lengths.
Point pointAt(std::span<const Point> poly, const std::vector<double>& cum, double s) {
  if (s <= 0) return poly.front();
  if (s >= cum.back()) return poly.back();
  const std::size_t j = static_cast<std::size_t>(std::upper_bound(cum.begin(), cum.end(), s) - cum.begin());
  const std::size_t i = j - 1;  // cum[i] <= s < cum[j], so the segment has positive length
  const double t = (s - cum[i]) / (cum[j] - cum[i]);
  return {poly[i][0] + t * (poly[j][0] - poly[i][0]), poly[i][1] + t * (poly[j][1] - poly[i][1])};
}

/// Input vertex nearest to arc length s, in arc length; the first of equal candidates.
std::size_t nearestVertexAt(const std::vector<double>& cum, double s, bool closed) {
  const std::size_t j = static_cast<std::size_t>(std::upper_bound(cum.begin(), cum.end(), s) - cum.begin());
  std::size_t best;
  if (j == 0) {
    best = 0;
  } else {
    std::size_t i = j - 1;
    while (i > 0 && cum[i - 1] == cum[i]) --i;  // first of repeated vertices
    best = (j < cum.size() && cum[j] - s < s - cum[i]) ? j : i;
  }
  if (closed && best == cum.size() - 1) best = 0;  // the closing vertex is the first one
  return best;
}

/// Samples of the resampled, smoothed road and their curvature.
struct Profile {
  std::size_t count = 0;    ///< samples: N + 1 on an open road (both ends), N on a closed loop
  double stepM = 0;         ///< actual step, length / N
  double lengthM = 0;
  bool closed = false;
  std::vector<double> k;    ///< signed curvature per sample, 1/m
};

Profile curvatureProfile(std::span<const Point> poly, const std::vector<double>& cum, bool closed,
                         const RoadLandmarkOptions& o) {
  Profile p;
  p.lengthM = cum.back();
  p.closed = closed;
  // Whole number of steps, so both ends (or the loop's seam) fall on samples.
  const double want = o.resampleStepM > 0 ? o.resampleStepM : p.lengthM;
  const auto n = std::max<std::ptrdiff_t>(closed ? 3 : 1, std::llround(p.lengthM / want));
  p.stepM = p.lengthM / static_cast<double>(n);
  p.count = static_cast<std::size_t>(closed ? n : n + 1);
  std::vector<Point> raw(p.count);
  for (std::size_t i = 0; i < p.count; ++i) raw[i] = pointAt(poly, cum, static_cast<double>(i) * p.stepM);

  // Raw sample at any integer index. Closed: periodic. Open: odd (point) reflection through the
  // end samples, repeated for roads shorter than the kernel. Point reflection continues a straight
  // exactly and, the extension being odd about the end, keeps the smoothed curvature of one sign
  // up to the end if the road's is, so the ends create no inflection; curvature at an end is 0.
  auto rawAt = [&](std::ptrdiff_t i) -> Point {
    if (closed) {
      const auto m = static_cast<std::ptrdiff_t>(p.count);
      return raw[static_cast<std::size_t>(((i % m) + m) % m)];
    }
    double sign = 1, ox = 0, oy = 0;  // value = sign * raw[i] + offset
    while (i < 0 || i > n) {
      const Point& c = i < 0 ? raw.front() : raw.back();
      ox += 2 * sign * c[0];
      oy += 2 * sign * c[1];
      sign = -sign;
      i = i < 0 ? -i : 2 * n - i;
    }
    const Point& r = raw[static_cast<std::size_t>(i)];
    return {sign * r[0] + ox, sign * r[1] + oy};
  };

  // Gaussian over +-4 sigma (weights beyond are < 3.4e-4 of the centre), normalised.
  const double sigmaSamples = std::max(0.0, o.smoothingSigmaM) / p.stepM;
  const auto radius = static_cast<std::ptrdiff_t>(std::ceil(4 * sigmaSamples));
  std::vector<double> w(static_cast<std::size_t>(2 * radius + 1), 1.0);
  if (radius > 0) {
    double sum = 0;
    for (std::ptrdiff_t j = -radius; j <= radius; ++j) {
      const double x = static_cast<double>(j) / sigmaSamples;
      sum += w[static_cast<std::size_t>(j + radius)] = std::exp(-0.5 * x * x);
    }
    for (double& v : w) v /= sum;
  }
  auto smoothAt = [&](std::ptrdiff_t i) -> Point {
    Point s{0, 0};
    for (std::ptrdiff_t j = -radius; j <= radius; ++j) {
      const Point r = rawAt(i + j);
      const double wj = w[static_cast<std::size_t>(j + radius)];
      s[0] += wj * r[0];
      s[1] += wj * r[1];
    }
    return s;
  };

  // Smoothed samples -1 .. count (one beyond each side, from the same extension) so that central
  // differences exist at every sample; on a closed loop they wrap.
  std::vector<Point> sm(p.count + 2);
  for (std::size_t i = 0; i < sm.size(); ++i) sm[i] = smoothAt(static_cast<std::ptrdiff_t>(i) - 1);

  // k = (x' y'' - y' x'') / |x'|^3 is invariant under reparametrisation, so differences per
  // sample index serve (the smoothed curve is not exactly arc-length parametrised).
  p.k.assign(p.count, 0.0);
  for (std::size_t i = 0; i < p.count; ++i) {
    const Point &a = sm[i], &b = sm[i + 1], &c = sm[i + 2];
    const Point d1{0.5 * (c[0] - a[0]), 0.5 * (c[1] - a[1])};
    const Point d2{c[0] - 2 * b[0] + a[0], c[1] - 2 * b[1] + a[1]};
    const double speed2 = d1[0] * d1[0] + d1[1] * d1[1];
    // A smoothed cusp (a road doubling back on itself within ~sigma) has no tangent: leave 0.
    if (speed2 > 1e-18 * p.stepM * p.stepM) p.k[i] = cross(d1, d2) / (speed2 * std::sqrt(speed2));
  }
  return p;
}

/// A landmark found on the profile, before mapping back to the input polyline.
struct Found {
  RoadLandmarkKind kind;
  double sampleIndex;  ///< fractional, in [0, count) on a loop, [0, count - 1] on an open road
  double curvature;
};

/// Sample indices scanned for landmarks, in order: on an open road those outside the end margins;
/// on a loop every sample once, starting at `first`.
struct Scan {
  std::size_t first = 0, size = 0;
  std::size_t count = 0;
  bool closed = false;
  std::size_t at(std::size_t j) const { return closed ? (first + j) % count : first + j; }
};

Scan openScan(const Profile& p, double endMarginM) {
  Scan s;
  s.count = p.count;
  // At least one sample in from each end: the end samples have k = 0 by construction.
  const auto margin = std::max<std::size_t>(
      1, static_cast<std::size_t>(std::ceil(std::max(0.0, endMarginM) / p.stepM - 1e-9)));
  if (2 * margin < p.count) {
    s.first = margin;
    s.size = p.count - 2 * margin;
  }
  return s;
}

/// Extrema: one per turn, only where the curvature actually peaks.
void findExtrema(const Profile& p, const RoadLandmarkOptions& o, std::vector<Found>& out) {
  const std::vector<double>& k = p.k;
  const double kmin = o.minCurvature;
  auto inTurn = [&](std::size_t i, int sign) { return sign * k[i] > kmin; };
  auto signOf = [](double v) { return v > 0 ? 1 : -1; };
  const double prominence = 1 + std::max(0.0, o.extremumProminence);

  Scan s;
  double loopCut = 0;  // a loop that is one turn throughout: its minimum |k|
  if (p.closed) {
    s.closed = true;
    s.count = p.count;
    s.size = p.count;
    // Start where no turn is, so that no turn is split at the seam.
    std::size_t start = p.count;
    for (std::size_t i = 0; i < p.count && start == p.count; ++i)
      if (std::abs(k[i]) <= kmin) start = i;
    if (start == p.count) {
      // One sign throughout? Then the whole loop is one turn with no ends: it peaks only if its
      // maximum stands out from its minimum (a circle has none). Else start at a sign change.
      for (std::size_t i = 0; i < p.count && start == p.count; ++i)
        if (signOf(k[i]) != signOf(k[(i + 1) % p.count])) start = (i + 1) % p.count;
      if (start == p.count) {
        // Start at its weakest sample, which is also what its peak must stand out from.
        start = 0;
        for (std::size_t i = 1; i < p.count; ++i)
          if (std::abs(k[i]) < std::abs(k[start])) start = i;
        loopCut = std::abs(k[start]);
      }
    }
    s.first = start;
  } else {
    s = openScan(p, o.endMarginM);
  }

  std::size_t j = 0;
  while (j < s.size) {
    const std::size_t i0 = s.at(j);
    const int sign = signOf(k[i0]);
    if (!inTurn(i0, sign)) {
      ++j;
      continue;
    }
    const std::size_t jStart = j;
    std::size_t jBest = j;
    while (j < s.size && inTurn(s.at(j), sign)) {
      if (std::abs(k[s.at(j)]) > std::abs(k[s.at(jBest)])) jBest = j;
      ++j;
    }
    const std::size_t jEnd = j - 1;  // last sample of the turn
    // A turn cut by an end margin: the sample just outside the scan is still in the turn.
    double cut = loopCut;
    if (!s.closed) {
      const std::size_t iFirst = s.at(jStart), iLast = s.at(jEnd);
      if (jStart == 0 && inTurn(iFirst - 1, sign)) cut = std::max(cut, std::abs(k[iFirst]));
      if (jEnd + 1 == s.size && inTurn(iLast + 1, sign)) cut = std::max(cut, std::abs(k[iLast]));
    }
    const std::size_t ib = s.at(jBest);
    const double peak = std::abs(k[ib]);
    if (peak < prominence * cut) continue;
    // Digitising noise can spike the curvature past the threshold, but only briefly: the bend the
    // turn lies in (k of its sign, out to the zero crossings or the scan's ends) must also turn
    // the heading by minBendTurnDeg.
    double turn = 0;
    std::size_t lobe = 0;  // samples summed, at most once around a loop
    for (std::size_t q = jStart; q <= jEnd; ++q, ++lobe) turn += std::abs(k[s.at(q)]);
    const std::size_t m = s.closed ? s.count : s.size;
    for (std::size_t q = jStart; lobe < s.count && (s.closed || q > 0);) {
      q = (q + m - 1) % m;
      if (sign * k[s.at(q)] <= 0) break;
      turn += std::abs(k[s.at(q)]);
      ++lobe;
    }
    for (std::size_t q = jEnd; lobe < s.count && (s.closed || q + 1 < s.size);) {
      q = (q + 1) % m;
      if (sign * k[s.at(q)] <= 0) break;
      turn += std::abs(k[s.at(q)]);
      ++lobe;
    }
    if (turn * p.stepM < std::max(0.0, o.minBendTurnDeg) * std::numbers::pi / 180) continue;
    // Position: centroid of the peak above half its height (within the turn), weighted by the
    // excess over the half. On a clean peak this is the argmax to a fraction of a step; unlike the
    // argmax it does not wander over a flat top (a circular bend) with the noise.
    double sumW = 0, sumWj = 0;
    for (std::size_t q = jBest; q < s.size && q <= jEnd && std::abs(k[s.at(q)]) >= 0.5 * peak; ++q) {
      const double wq = std::abs(k[s.at(q)]) - 0.5 * peak;
      sumW += wq;
      sumWj += wq * static_cast<double>(q);
    }
    for (std::size_t q = jBest; q-- > jStart && std::abs(k[s.at(q)]) >= 0.5 * peak;) {
      const double wq = std::abs(k[s.at(q)]) - 0.5 * peak;
      sumW += wq;
      sumWj += wq * static_cast<double>(q);
    }
    const double jc = sumW > 0 ? sumWj / sumW : static_cast<double>(jBest);
    double idx = static_cast<double>(s.first) + jc;
    if (p.closed) idx = std::fmod(idx, static_cast<double>(p.count));
    out.push_back({RoadLandmarkKind::CurvatureExtremum, idx, sign * peak});
  }
}

/// Inflections: hysteresis swings of the curvature's sign, minus short wiggles.
void findInflections(const Profile& p, const RoadLandmarkOptions& o, std::vector<Found>& out) {
  const std::vector<double>& k = p.k;
  const double h = std::max(0.0, o.inflectionHysteresis);
  Scan s;
  if (p.closed) {
    // Start at a sample with a definite sign and go once around back to it, so every swing of the
    // loop, including one across the seam, is seen once.
    s.closed = true;
    s.count = p.count;
    s.first = p.count;
    for (std::size_t i = 0; i < p.count && s.first == p.count; ++i)
      if (std::abs(k[i]) > h) s.first = i;
    if (s.first == p.count) return;
    s.size = p.count + 1;
  } else {
    s = openScan(p, o.endMarginM);
  }
  if (s.size < 2) return;

  // Heading turned from scan position 0 to each scan position (trapezoids), radians.
  std::vector<double> turned(s.size, 0.0);
  for (std::size_t q = 1; q < s.size; ++q)
    turned[q] = turned[q - 1] + 0.5 * (k[s.at(q - 1)] + k[s.at(q)]) * p.stepM;
  auto turnedAt = [&](double x) {
    const auto q = std::min(static_cast<std::size_t>(x), s.size - 2);
    return turned[q] + (x - static_cast<double>(q)) * (turned[q + 1] - turned[q]);
  };

  std::vector<double> x;  // inflections, fractional scan positions, increasing
  const double sep = o.minInflectionSeparationM / p.stepM;
  int state = 0;          // sign of the last sample beyond +-h, 0 before the first
  std::size_t jLast = 0;  // scan position of that sample
  for (std::size_t j = 0; j < s.size; ++j) {
    const double v = k[s.at(j)];
    const int now = v > h ? 1 : v < -h ? -1 : 0;
    if (now == 0) continue;
    if (state != 0 && now != state) {
      // Between jLast (sign `state`) and j (sign `now`) the heading rises then falls (or the
      // reverse); the inflection is where it is extremal, i.e. the last step of the running
      // sum of state * k at its maximum. That is a zero crossing of k even if noise crosses 0
      // several times in between, and the crossing that matters most to the heading.
      double run = 0, best = 0;
      std::size_t jb = jLast;
      for (std::size_t q = jLast; q < j; ++q) {
        run += state * k[s.at(q)];
        if (run > best) {
          best = run;
          jb = q;
        }
      }
      const double k0 = k[s.at(jb)], k1 = k[s.at(jb + 1)];
      const double xi = static_cast<double>(jb) + (k0 != k1 ? std::clamp(k0 / (k0 - k1), 0.0, 1.0) : 0.5);
      // Stack: an inflection too close to the previous kept one cancels it (both bound a wiggle),
      // which keeps the alternation of swing directions.
      if (!x.empty() && xi - x.back() < sep)
        x.pop_back();
      else
        x.push_back(xi);
    }
    state = now;
    jLast = j;
  }
  const double n = static_cast<double>(p.count);
  if (p.closed)  // the first and last are neighbours across the scan's start too
    while (x.size() >= 2 && x.front() + n - x.back() < sep) {
      x.pop_back();
      x.erase(x.begin());
    }

  // Bends between inflections must each turn by minBendTurnDeg: digitising noise gives the
  // curvature large swings but the heading only small ones. Repeatedly remove the bend that turns
  // least with the inflections that bound it (merging it into its neighbours), as in 1-D
  // persistence simplification of the heading's extrema, until every bend turns enough.
  // Open road: bends 0 and x.size() run to the ends of the scan. Loop: bend i runs from x[i] to
  // x[i + 1], the last one across the scan's start.
  const double minTurn = std::max(0.0, o.minBendTurnDeg) * std::numbers::pi / 180;
  std::vector<double> bend;
  if (p.closed) {
    for (std::size_t i = 0; i < x.size(); ++i)
      bend.push_back(i + 1 < x.size() ? turnedAt(x[i + 1]) - turnedAt(x[i])
                                      : turned.back() - turnedAt(x[i]) + turnedAt(x[0]));
  } else {
    double from = 0;
    for (double xi : x) {
      bend.push_back(turnedAt(xi) - from);
      from = turnedAt(xi);
    }
    bend.push_back(turned.back() - from);
  }
  while (!x.empty()) {
    std::size_t b = 0;
    for (std::size_t i = 1; i < bend.size(); ++i)
      if (std::abs(bend[i]) < std::abs(bend[b])) b = i;
    if (std::abs(bend[b]) >= minTurn) break;
    const std::size_t m = bend.size();
    if (p.closed) {
      if (x.size() <= 2) {
        x.clear();
        break;
      }
      // Bend b lies between x[b] and x[b+1]: drop both, merge bends b-1, b, b+1.
      const std::size_t prev = (b + m - 1) % m, next = (b + 1) % m;
      bend[prev] += bend[b] + bend[next];
      for (const std::size_t i : {std::max(b, next), std::min(b, next)}) {  // higher index first
        bend.erase(bend.begin() + static_cast<std::ptrdiff_t>(i));
        x.erase(x.begin() + static_cast<std::ptrdiff_t>(i));
      }
    } else if (b == 0 || b + 1 == m) {
      // An end bend: drop its one inflection, merging it into its neighbour.
      const std::size_t keep = b == 0 ? 1 : b - 1;
      bend[keep] += bend[b];
      bend.erase(bend.begin() + static_cast<std::ptrdiff_t>(b));
      x.erase(x.begin() + static_cast<std::ptrdiff_t>(b == 0 ? 0 : b - 1));
    } else {
      // Bend b lies between x[b-1] and x[b].
      bend[b - 1] += bend[b] + bend[b + 1];
      bend.erase(bend.begin() + static_cast<std::ptrdiff_t>(b), bend.begin() + static_cast<std::ptrdiff_t>(b + 2));
      x.erase(x.begin() + static_cast<std::ptrdiff_t>(b - 1), x.begin() + static_cast<std::ptrdiff_t>(b + 1));
    }
  }
  for (double xi : x) {
    double idx = static_cast<double>(s.first) + xi;
    if (p.closed) idx = std::fmod(idx, n);
    out.push_back({RoadLandmarkKind::Inflection, idx, 0.0});
  }
}

}  // namespace

std::vector<CurvatureLandmark> findCurvatureLandmarks(std::span<const std::array<double, 2>> polyline,
                                                      const RoadLandmarkOptions& options) {
  std::vector<CurvatureLandmark> result;
  if (polyline.size() < 2) return result;
  const std::vector<double> cum = cumulativeLength(polyline);
  const double length = cum.back();
  if (!(length > 0)) return result;
  const Point &f = polyline.front(), &l = polyline.back();
  const bool closed = polyline.size() >= 4 && std::hypot(f[0] - l[0], f[1] - l[1]) <= 1e-3;

  const Profile p = curvatureProfile(polyline, cum, closed, options);
  std::vector<Found> found;
  findExtrema(p, options, found);
  findInflections(p, options, found);

  result.reserve(found.size());
  for (const Found& x : found) {
    const double s = std::clamp(x.sampleIndex * p.stepM, 0.0, length);
    result.push_back({x.kind, s, pointAt(polyline, cum, s), x.curvature, nearestVertexAt(cum, s, closed)});
  }
  std::sort(result.begin(), result.end(),
            [](const CurvatureLandmark& a, const CurvatureLandmark& b) { return a.arcLengthM < b.arcLengthM; });
  return result;
}

std::vector<double> findHairpins(std::span<const std::array<double, 2>> polyline) {
  constexpr double kWithinM = 150;
  const double kMinTurn = 150.0 * std::numbers::pi / 180.0;
  // Non-degenerate segments: where they begin and end (arc length) and their unwrapped heading.
  std::vector<double> begin, end, heading;
  double s = 0;
  for (std::size_t i = 1; i < polyline.size(); ++i) {
    const double dx = polyline[i][0] - polyline[i - 1][0], dy = polyline[i][1] - polyline[i - 1][1];
    const double len = std::hypot(dx, dy);
    if (len > 0) {
      double h = std::atan2(dy, dx);
      if (!heading.empty()) {
        // Turn at the vertex taken in (-pi, pi]: a polyline cannot say which way an exact
        // reversal went, nor turn by more than 180 degrees at one vertex.
        double turn = std::remainder(h - heading.back(), 2 * std::numbers::pi);
        if (turn <= -std::numbers::pi) turn += 2 * std::numbers::pi;
        h = heading.back() + turn;
      }
      begin.push_back(s);
      end.push_back(s + len);
      heading.push_back(h);
    }
    s += len;
  }
  // Greedy by earliest end: the first segment q that some segment p within reach turns away
  // from by more than 150 degrees ends a hairpin; the next may start only after q, so that
  // hairpins share no segment. Taking the earliest end is what maximises the count.
  std::vector<double> hairpins;
  std::size_t from = 0;  // first segment the next hairpin may start on
  for (std::size_t q = 1; q < heading.size(); ++q)
    for (std::size_t p = q; p-- > from;) {
      if (begin[q] - end[p] >= kWithinM) break;  // earlier segments are farther still
      if (std::abs(heading[q] - heading[p]) > kMinTurn) {
        hairpins.push_back(0.5 * (end[p] + begin[q]));
        from = q + 1;
        break;
      }
    }
  return hairpins;
}

int countHairpins(std::span<const std::array<double, 2>> polyline) {
  return static_cast<int>(findHairpins(polyline).size());
}

}  // namespace clearroute::bake
