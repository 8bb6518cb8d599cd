#include <clearroute/drive.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace clearroute {
namespace {

/// Horizontal segments shorter than this (metres) carry no direction.
constexpr double kMinHorizontalM = 1e-9;
constexpr double kMaxFrames = 1e7;

/// The cumulative distances of a route's points: Route::distanceM when it matches the points (the
/// normal case, no copy), else recomputed from the points (bad data must not read out of bounds).
struct Cumulative {
  std::vector<double> own;
  const std::vector<double>* d = nullptr;

  explicit Cumulative(const Route& r) {
    // O(1): only the size is checked (unsorted or NaN distances give wrong answers, never
    // out-of-bounds reads: every index below is clamped to the points).
    if (r.distanceM.size() == r.points.size()) {
      d = &r.distanceM;
      return;
    }
    own.resize(r.points.size());
    double s = 0;
    for (std::size_t i = 0; i < r.points.size(); ++i) {
      if (i > 0) {
        const Enu& a = r.points[i - 1];
        const Enu& b = r.points[i];
        const double l = std::sqrt((b.e - a.e) * (b.e - a.e) + (b.n - a.n) * (b.n - a.n) + (b.u - a.u) * (b.u - a.u));
        if (std::isfinite(l)) s += l;
      }
      own[i] = s;
    }
    d = &own;
  }
  const std::vector<double>& operator*() const { return *d; }
};

/// The segment index (0 .. n-2) holding distance s; requires n >= 2.
std::size_t segmentAt(const std::vector<double>& dist, double s) {
  const auto it = std::upper_bound(dist.begin(), dist.end(), s);
  const std::size_t i = static_cast<std::size_t>(it - dist.begin());
  return std::min(i == 0 ? 0 : i - 1, dist.size() - 2);
}

bool segmentDirection(const Route& r, std::size_t k, double& angle) {
  const double de = r.points[k + 1].e - r.points[k].e, dn = r.points[k + 1].n - r.points[k].n;
  if (!(std::hypot(de, dn) > kMinHorizontalM)) return false;
  angle = std::atan2(dn, de);
  return true;
}

/// The unsmoothed direction at distance s: its segment's, or the nearest segment's with
/// horizontal extent (forward first); 0 when there is none.
double rawHeading(const Route& r, const std::vector<double>& dist, double s) {
  const std::size_t k = segmentAt(dist, s);
  double a = 0;
  for (std::size_t j = k; j + 1 < r.points.size(); ++j)
    if (segmentDirection(r, j, a)) return a;
  for (std::size_t j = k; j-- > 0;)
    if (segmentDirection(r, j, a)) return a;
  return 0;
}

double clampTo(double s, double lo, double hi) { return std::isnan(s) ? lo : std::clamp(s, lo, hi); }

Enu lerp(const Enu& a, const Enu& b, double t) {
  return {a.e + t * (b.e - a.e), a.n + t * (b.n - a.n), a.u + t * (b.u - a.u)};
}

}  // namespace

Enu pointAtDistance(const Route& route, double distanceM) {
  if (route.points.empty()) return {};
  if (route.points.size() == 1) return route.points.front();
  const Cumulative cum(route);
  const std::vector<double>& dist = *cum;
  const double s = clampTo(distanceM, dist.front(), dist.back());
  const std::size_t k = segmentAt(dist, s);
  const double len = dist[k + 1] - dist[k];
  const double t = len > 0 ? std::clamp((s - dist[k]) / len, 0.0, 1.0) : 0.0;
  return lerp(route.points[k], route.points[k + 1], t);
}

double smoothedHeading(const Route& route, double distanceM, double sigmaM) {
  if (route.points.size() < 2) return 0;
  const Cumulative cum(route);
  const std::vector<double>& dist = *cum;
  const double d = clampTo(distanceM, dist.front(), dist.back());
  if (!(sigmaM > 0) || !std::isfinite(sigmaM)) return rawHeading(route, dist, d);

  const double lo = d - 3 * sigmaM, hi = d + 3 * sigmaM;
  const double scale = 1.0 / (sigmaM * std::numbers::sqrt2);
  double sum = 0, weights = 0, previous = 0;
  bool havePrevious = false;
  for (std::size_t k = segmentAt(dist, std::max(lo, dist.front())); k + 1 < route.points.size() && dist[k] < hi; ++k) {
    const double a = std::max(dist[k], lo), b = std::min(dist[k + 1], hi);
    if (!(b > a)) continue;
    double angle = 0;
    if (!segmentDirection(route, k, angle)) continue;
    // Unwrap against the previous segment: each turn taken in [-pi, pi].
    if (havePrevious) angle = previous + std::remainder(angle - previous, 2 * std::numbers::pi);
    previous = angle;
    havePrevious = true;
    const double w = 0.5 * (std::erf((b - d) * scale) - std::erf((a - d) * scale));
    sum += w * angle;
    weights += w;
  }
  if (!(weights > 0)) return rawHeading(route, dist, d);
  return std::remainder(sum / weights, 2 * std::numbers::pi);
}

Result<std::vector<DriveFrame>> simulateDrive(const Route& route, const DriveOptions& o) {
  using R = Result<std::vector<DriveFrame>>;
  auto num = [](double x) { return std::to_string(x); };
  R out;
  ErrorList& errs = out.errors;
  if (route.points.empty()) errs.addError("drive: empty route");
  if (!(o.speedKmh > 0) || !std::isfinite(o.speedKmh))
    errs.addError("drive: speedKmh " + num(o.speedKmh) + " must be finite and > 0");
  if (!(o.framesPerSecond > 0) || !std::isfinite(o.framesPerSecond))
    errs.addError("drive: framesPerSecond " + num(o.framesPerSecond) + " must be finite and > 0");
  if (o.gnss && (!(o.gnssHz > 0) || !std::isfinite(o.gnssHz)))
    errs.addError("drive: gnssHz " + num(o.gnssHz) + " must be finite and > 0");
  if (!(o.headingSmoothingM >= 0) || !std::isfinite(o.headingSmoothingM))
    errs.addError("drive: headingSmoothingM " + num(o.headingSmoothingM) + " must be finite and >= 0");
  if (errs.hasErrors()) return out;

  const Cumulative cum(route);
  const double length = (*cum).back();
  const double start = o.startM;
  const double end = o.endM < 0 ? length : o.endM;
  if (!(start >= 0 && start <= length))
    errs.addError("drive: startM " + num(start) + " outside the route [0, " + num(length) + "] m");
  if (!(end >= start && end <= length))
    errs.addError("drive: endM " + num(o.endM) + " outside [startM, route length " + num(length) + "] m");
  if (errs.hasErrors()) return out;

  const double speed = o.speedKmh / 3.6;  // m/s
  const double duration = (end - start) / speed;
  const double frameSteps = duration * o.framesPerSecond;
  // A relative tolerance so that e.g. 72 s * 10 fps computed as 719.9999999999 still counts 720.
  const double steps = std::floor(frameSteps + 1e-9 * std::max(1.0, frameSteps));
  if (!(steps + 1 <= kMaxFrames)) {
    errs.addError("drive: " + num(steps + 1) + " frames, more than 10 million");
    return out;
  }
  const int count = static_cast<int>(steps) + 1;

  auto trueDistance = [&](double t) { return std::min(start + speed * t, end); };
  auto fixPosition = [&](double t) { return pointAtDistance(route, trueDistance(std::min(t, duration))); };

  std::vector<DriveFrame> frames;
  frames.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    DriveFrame f;
    f.index = i;
    f.timeS = i / o.framesPerSecond;
    f.distanceM = trueDistance(f.timeS);
    if (!o.gnss) {
      f.car = pointAtDistance(route, f.distanceM);
    } else {
      // The fixes around the frame: at k / gnssHz, and a last one at the end of the drive.
      const double k = std::floor(f.timeS * o.gnssHz);
      const double t0 = std::min(k / o.gnssHz, duration);
      const double t1 = std::min((k + 1) / o.gnssHz, duration);
      if (t1 > t0) {
        const double lambda = std::clamp((f.timeS - t0) / (t1 - t0), 0.0, 1.0);
        f.car = lerp(fixPosition(t0), fixPosition(t1), lambda);
      } else {
        f.car = fixPosition(t0);
      }
    }
    f.headingRad = smoothedHeading(route, f.distanceM, o.headingSmoothingM);
    frames.push_back(f);
  }
  out.value = std::move(frames);
  return out;
}

}  // namespace clearroute
