// The synthetic region: terrain height function, road network designed with it, and writers.
//
// Layout of the 32 km tile (local frame: u metres east of the tile's west edge, v metres north of
// its south edge; the DEM's north-west corner is u = 0, v = kTileSizeM of the first tile):
//   - a main valley running east-west near v = 6200 (floor 870 .. 930 m), with a tight bend
//     around u = 24000 that leaves a rock spur the valley road tunnels through;
//   - a northern valley near v = 24000 (floor about 1400 m);
//   - between them the main ridge (about 2300 .. 2600 m), and through the wrap the southern range;
//   - side valleys about every 3.2 km on both walls of both valleys: the spurs between them are
//     the side ridges of the region;
//   - the pass channel, designed with the pass road (see "The pass channel" below): a zig-zag
//     gorge north from the main valley at u = 14000, a planar headwall for the switchbacks, a high
//     valley to the col (2000 m), a traverse east behind the ridge, and a descent north.
// Valleys are carved with a smooth minimum of their cross-profiles, so ridges form where the walls
// of neighbouring valleys meet. Every wall's height is scaled by a hash-based noise field, which
// gives detail that grows with the relief and leaves the floors smooth. Finally the terrain is
// carved along the roads, so every road lies on its own bench.
#include "synth_region.h"

#include <cpl_conv.h>
#include <cpl_error.h>
#include <cpl_string.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <stdexcept>
#include <system_error>

namespace clearroute::synth {
namespace {

using Pt = std::array<double, 2>;  // (u, v) local metres, or (easting, northing) UTM metres

constexpr double kPi = 3.14159265358979323846;
constexpr double kP = kTileSizeM;                                  // period, metres
constexpr double kW = 2.0 * kPi / kP;                              // angular frequency of one period
constexpr double kSouthNorthingM = kOriginNorthingM - kTileSizeM;  // v = 0 of the first tile
constexpr double kMinHeightM = 800.0, kMaxHeightM = 2900.0;
constexpr const char* kTempSuffix = ".partial";  // same suffix as the bake's temporary files

// ---------------------------------------------------------------------------------------------
// Small math helpers.

double clampd(double x, double lo, double hi) {
  return std::min(std::max(x, lo), hi);
}
double lerp(double a, double b, double t) {
  return a + (b - a) * t;
}

double smoothstep(double e0, double e1, double x) {
  const double t = clampd((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

// Polynomial smooth minimum: equals min(a, b) when they differ by more than k, rounds the crease
// otherwise (by at most k/4), so valley junctions and crests have no kinks.
double smin(double a, double b, double k) {
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}

// Carves valley profile `b` (whose floor is `floor`) into terrain `a`. The rounding of smin must
// not dig below the valley's floor, or every confluence would get a pit (and the valley road a dip).
double carveValley(double a, double b, double floor, double k) {
  return std::max(smin(a, b, k), std::min(a, floor));
}

// C1 ramp: 0 for t <= 0, t - k/2 for t >= k, a parabola between, so wall feet are rounded.
double ramp(double t, double k) {
  if (t <= 0) return 0;
  if (t < k) return t * t / (2 * k);
  return t - 0.5 * k;
}

// Position in [0, kP). (floor rather than fmod: fmod is exact but several times slower, and this
// runs a dozen times per DEM cell.)
double wrap(double x) {
  double r = x - kP * std::floor(x / kP);
  if (r < 0) r += kP;
  if (r >= kP) r -= kP;
  return r;
}

// Signed periodic difference in [-kP/2, kP/2).
double wrapDiff(double d) {
  d = wrap(d);
  return d >= 0.5 * kP ? d - kP : d;
}

double length(Pt a, Pt b) {
  return std::hypot(b[0] - a[0], b[1] - a[1]);
}

// ---------------------------------------------------------------------------------------------
// Hashing and noise. Own splitmix64 finaliser, so the pattern is the same on every platform
// (std distributions are implementation-defined).

constexpr std::uint64_t mix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// Uniform in [0, 1) from (seed, index).
double hashUnit(std::uint64_t seed, std::uint64_t index) {
  return static_cast<double>(mix64(mix64(seed) ^ index) >> 11) * 0x1.0p-53;
}

// Eight unit gradients; literal values, so no libm is involved in the lattice.
constexpr double kDiag = 0.70710678118654752440;
constexpr double kGradients[8][2] = {{1, 0},         {-1, 0},         {0, 1},          {0, -1},
                                     {kDiag, kDiag}, {-kDiag, kDiag}, {kDiag, -kDiag}, {-kDiag, -kDiag}};

// 2D gradient noise at lattice coordinates (x, y), periodic with `period` lattice cells in both
// axes (the lattice index wraps; `period` must be a power of two, so the wrap is a mask), result
// roughly in [-1, 1].
double gradientNoise(double x, double y, std::int64_t period, std::uint64_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const double dx = x - fx, dy = y - fy;
  const std::int64_t ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  auto corner = [&](std::int64_t cx, std::int64_t cy, double ox, double oy) {
    const std::uint64_t wx = static_cast<std::uint64_t>(cx & (period - 1));
    const std::uint64_t wy = static_cast<std::uint64_t>(cy & (period - 1));
    const double* g = kGradients[mix64(seed ^ (wx << 32) ^ wy) & 7];
    return g[0] * ox + g[1] * oy;
  };
  const double n00 = corner(ix, iy, dx, dy);
  const double n10 = corner(ix + 1, iy, dx - 1, dy);
  const double n01 = corner(ix, iy + 1, dx, dy - 1);
  const double n11 = corner(ix + 1, iy + 1, dx - 1, dy - 1);
  const double sx = dx * dx * dx * (dx * (dx * 6 - 15) + 10);  // quintic fade: C2 across cells
  const double sy = dy * dy * dy * (dy * (dy * 6 - 15) + 10);
  return 1.4 * lerp(lerp(n00, n10, sx), lerp(n01, n11, sx), sy);
}

// ---------------------------------------------------------------------------------------------
// Valley cross-profiles. t is the horizontal distance beyond the floor edge, metres.

// Trough wall: steep near the floor (about 45 degrees), easing to `upperSlope` (rise per metre)
// higher up; the side valleys and the noise cut that upper slope into ridges.
double valleyWall(double t, double upperSlope) {
  const double r = ramp(t, 120.0);
  return 600.0 * (1.0 - std::exp(-r / 700.0)) + upperSlope * r;
}

// Side valley wall: concave like a glacial side valley, 32 degrees at the foot, steepening to 36
// degrees 1.4 km out, so neighbouring side valleys leave sharp spurs between them.
double tributaryWall(double t) {
  const double r = ramp(t, 60.0);
  return 60.0 * (1.0 - std::exp(-r / 150.0)) + 0.22 * r + 0.00018 * r * r;
}

// A valley centre line v(u) with its slope dv/du.
struct ValleyLine {
  double centre = 0;      // local v, metres
  double slope = 0;       // dv/du
  double floor = 0;       // floor height, metres
  double halfWidth = 0;   // flat floor half-width, metres
  double upperSlope = 0;  // of its walls, see valleyWall
};

constexpr double kBendU = 24000;     // the main valley's bend around the tunnel spur
constexpr double kBendDepthM = 900;  // how far the bend pushes the valley south
constexpr double kBendWidthM = 600;
constexpr double kValleyRoadOffsetM = 120;  // valley road: this far north of the unbent centre

double mainValleyCentreUnbent(double u) {
  return 6200.0 + 350.0 * std::sin(kW * u + 0.4) + 150.0 * std::sin(3 * kW * u + 1.1);
}

double mainValleyFloor(double u) {
  return 900.0 + 30.0 * std::sin(kW * u + 2.0);
}

ValleyLine mainValley(double u) {
  const double du = wrapDiff(u - kBendU) / kBendWidthM;
  const double bend = std::exp(-du * du);
  ValleyLine l;
  l.centre = mainValleyCentreUnbent(u) - kBendDepthM * bend;
  l.slope = 350.0 * kW * std::cos(kW * u + 0.4) + 450.0 * kW * std::cos(3 * kW * u + 1.1) +
            kBendDepthM * bend * 2.0 * du / kBendWidthM;
  l.floor = mainValleyFloor(u);
  l.halfWidth = 380;
  l.upperSlope = 0.08;
  return l;
}

ValleyLine northValley(double u) {
  ValleyLine l;
  l.centre = 24000.0 + 400.0 * std::sin(2 * kW * u + 2.5) + 200.0 * std::sin(kW * u + 4.0);
  l.slope = 800.0 * kW * std::cos(2 * kW * u + 2.5) + 200.0 * kW * std::cos(kW * u + 4.0);
  l.floor = 1400.0 + 60.0 * std::sin(kW * u + 0.7);
  l.halfWidth = 250;
  l.upperSlope = 0.065;  // gentler than the main valley's, so the main crest lies near v = 17400
  return l;
}

// The two valley lines tabulated every 3.9 m over one period: the terrain needs them four times
// per point, and a table lookup costs far less than their sines (the interpolation error is
// below 0.1 mm). A power-of-two size makes the wrap a mask.
class ValleyTable {
 public:
  static constexpr std::size_t kSize = 8192;
  static constexpr double kStepM = kP / kSize;

  explicit ValleyTable(ValleyLine (*line)(double)) : samples_(kSize) {
    for (std::size_t i = 0; i < kSize; ++i) samples_[i] = line(static_cast<double>(i) * kStepM);
  }

  ValleyLine at(double u) const {
    const double x = wrap(u) / kStepM;
    const std::size_t i = std::min(static_cast<std::size_t>(x), kSize - 1);
    const double t = x - static_cast<double>(i);
    const ValleyLine& a = samples_[i];
    const ValleyLine& b = samples_[(i + 1) & (kSize - 1)];
    // The centre may wrap between samples only if it crossed v = 0, which it never does.
    return {lerp(a.centre, b.centre, t), lerp(a.slope, b.slope, t), lerp(a.floor, b.floor, t), a.halfWidth,
            a.upperSlope};
  }

 private:
  std::vector<ValleyLine> samples_;
};

const ValleyTable& mainValleyTable() {
  static const ValleyTable t(mainValley);
  return t;
}

const ValleyTable& northValleyTable() {
  static const ValleyTable t(northValley);
  return t;
}

// Distance beyond the floor edge of a valley line, metres. Near the line it is the perpendicular
// distance (|dv| cos of the line's angle); the correction fades out over a few km, because far
// from a tight bend the bend's local angle says nothing about the distance.
double beyondFloor(double v, const ValleyLine& l) {
  const double dv = wrapDiff(v - l.centre) / 1500.0;
  const double slope2 = l.slope * l.slope / (1.0 + dv * dv);
  return std::abs(dv) * 1500.0 / std::sqrt(1.0 + slope2) - l.halfWidth;
}

// ---------------------------------------------------------------------------------------------
// Side valleys: four families (both walls of both valleys), about one every 3.2 km along u. Each
// side valley's offset, slant, length, grade and meander come from a hash of (family, index).
// A point sees only the two side valleys whose nominal positions bracket it; each valley's wall
// is raised steeply beyond kTribReachAcrossM, so switching to the next pair leaves no seam.

constexpr double kTribSpacingM = 3200;
constexpr int kTribPerTile = 10;  // kP / kTribSpacingM
constexpr double kTribHalfWidthM = 30;
constexpr double kTribMaxReachM = 8500;
constexpr double kTribReachAcrossM = 1400;

struct TributaryFamily {
  bool northValley;  // false: main valley
  double direction;  // +1 the side valleys run north from their valley, -1 south
  double firstU;     // u of side valley 0, metres
  std::uint64_t seed;
  std::uint16_t skipMask;  // bit k: no side valley k (the pass channel runs there)
};

constexpr TributaryFamily kFamilies[4] = {
    {false, +1, 1200, 0xA11CE, 1u << 4},             // main valley, north wall; 14000 is the pass
    {false, -1, 2800, 0xB0B, 0},                     // main valley, south wall
    {true, -1, 0, 0xC0FFEE, (1u << 5) | (1u << 6)},  // northern valley, south wall; 16000, 19200
    {true, +1, 1600, 0xD00D, 0},                     // northern valley, north wall
};

void addTributaries(double u, double v, double relief, const TributaryFamily& fam, const ValleyLine& valley,
                    double& h) {
  const double a = fam.direction * wrapDiff(v - valley.centre);  // distance up the wall
  if (a <= 0 || a > kTribMaxReachM) return;
  const int k0 = static_cast<int>(std::floor((u - fam.firstU) / kTribSpacingM));
  for (int k = k0; k <= k0 + 1; ++k) {
    const int kk = ((k % kTribPerTile) + kTribPerTile) % kTribPerTile;
    if (fam.skipMask & (1u << kk)) continue;
    const auto idx = static_cast<std::uint64_t>(kk);
    const double lengthM = 3500.0 + 3500.0 * hashUnit(fam.seed, idx * 8 + 0);
    const double grade = 0.08 + 0.06 * hashUnit(fam.seed, idx * 8 + 1);
    const double wiggleM = 100.0 + 150.0 * hashUnit(fam.seed, idx * 8 + 2);
    const double wiggleLenM = 900.0 + 700.0 * hashUnit(fam.seed, idx * 8 + 3);
    const double phase = 2 * kPi * hashUnit(fam.seed, idx * 8 + 4);
    const double offsetM = 600.0 * (hashUnit(fam.seed, idx * 8 + 5) - 0.5);
    const double slant = 0.2 * (hashUnit(fam.seed, idx * 8 + 6) - 0.5);  // du per metre up the wall
    // k is not wrapped here, so the centre is near u even across the tile edge.
    const double centreU =
        fam.firstU + kTribSpacingM * k + offsetM + slant * a + wiggleM * std::sin(a / wiggleLenM + phase);
    const double across = std::abs(u - centreU);
    const double pastHead = a - lengthM;
    double floor = valley.floor + grade * ramp(a - valley.halfWidth, 200.0);
    floor += 0.9 * ramp(pastHead, 150.0);  // the cirque at the head of the side valley
    const double outside = 2.0 * ramp(across - kTribReachAcrossM, 200.0);
    // A wide blend rounds the shoulder where the side valley's wall meets the trough wall.
    h = carveValley(h, floor + relief * (tributaryWall(across - kTribHalfWidthM) + outside), floor, 200.0);
  }
}

// ---------------------------------------------------------------------------------------------
// The pass channel, in three pieces. Each piece has its centre line as a function of one axis
// (p = v or p = u; the centre's other coordinate q = c(p)), with floor f(p) and floor half-width
// w(p), tabulated every 10 m from key points and box-smoothed. Being functions of one axis, a
// point's channel coordinates are cheap. The pieces overlap where they meet and carve together:
//   A (along v): from the main valley at u = 14000 up a zig-zag gorge (spurs inside each bend),
//     the planar headwall of the switchbacks, and a high valley to the col;
//   B (along u): from the col east along the north flank of the ridge, descending 7 %, so that
//     from the south the road beyond the col is behind the ridge;
//   C (along v): north down to the northern valley.

struct Key {
  double p, value;
};

// The planar headwall the switchbacks climb: 42 % in v, flat across u. Switchback corner k
// (H0 .. H9, alternately west and east) lies at kHeadwallBottomV + k * kSwitchbackRiseV, so the
// corners span the headwall exactly. Legs run 920 m across and 130 m up the slope: 8.5 % grade.
constexpr double kHeadwallCentreU = 14400;
constexpr double kSwitchbackHalfWidthM = 460;
constexpr double kSwitchbackRiseV = 130;
constexpr int kSwitchbackCorners = 10;  // H1 .. H8 are hairpins (turns of about 163 degrees)
constexpr double kHeadwallSlope = 0.42;
constexpr double kHeadwallBottomV = 12700, kHeadwallBottomM = 1300;
constexpr double kHeadwallTopV = kHeadwallBottomV + (kSwitchbackCorners - 1) * kSwitchbackRiseV;
constexpr double kHeadwallTopM = kHeadwallBottomM + kHeadwallSlope * (kHeadwallTopV - kHeadwallBottomV);
constexpr double kColU = 16000, kColV = 17400, kColM = 2000;
// Piece B: along u from the col to where C turns north. Every piece ends inside the floor of the
// piece (or valley) it joins, so no end wall shows.
constexpr double kTraverseStartU = 16050, kTraverseEndU = 19600;
constexpr double kDescentU = 19500;  // C's centre where it leaves B
constexpr double kTraverseGrade = 0.07;
constexpr double kDescentTopM = kColM - kTraverseGrade * (kDescentU - 16200);

struct ChannelSpec {
  bool alongU = false;  // p = u (piece B) or p = v
  std::vector<Key> centre, floor, halfWidth;
};

ChannelSpec pieceA() {
  ChannelSpec s;
  s.centre = {{6210, 14000},  {7200, 14000},  {8000, 14800},
              {8800, 14100},  {9700, 14900},  {10600, 14250},
              {11500, 14800}, {12200, 14400}, {14570, kHeadwallCentreU},
              {15400, 14700}, {16400, 15300}, {kColV, kColU},
              {17800, 16150}};
  // Level with the main valley's floor across that floor (it ends 380 m north of the centre).
  s.floor = {{6210, mainValleyFloor(14000)},
             {6700, mainValleyFloor(14000)},
             {kHeadwallBottomV, kHeadwallBottomM},
             {kHeadwallTopV, kHeadwallTopM},
             {kColV, kColM},
             {17800, kColM}};
  s.halfWidth = {{6210, 150},  {12100, 150}, {12600, 470}, {14000, 470},
                 {14500, 220}, {17000, 220}, {kColV, 180}, {17800, 180}};
  return s;
}

ChannelSpec pieceB() {
  ChannelSpec s;
  s.alongU = true;
  s.centre = {{kTraverseStartU, 17700}, {16600, 17780},     {17600, 17950},
              {18600, 18150},           {kDescentU, 18350}, {kTraverseEndU, 18400}};
  s.floor = {{kTraverseStartU, kColM}, {16200, kColM}, {kDescentU, kDescentTopM}, {kTraverseEndU, kDescentTopM}};
  s.halfWidth = {{kTraverseStartU, 160}, {kTraverseEndU, 160}};
  return s;
}

ChannelSpec pieceC() {
  // Ends on the northern valley's centre line; its floor reaches that valley's floor at the
  // valley's floor edge, otherwise the valley's steeper wall would cut a step into the descent.
  const ValleyLine north = northValley(20000);
  ChannelSpec s;
  s.centre = {{18300, kDescentU}, {19000, 19600}, {21500, 19900}, {23000, 20000}, {north.centre, 20000}};
  s.floor = {{18300, kDescentTopM},
             {18450, kDescentTopM},
             {north.centre - north.halfWidth, north.floor},
             {north.centre, north.floor}};
  s.halfWidth = {{18300, 180}, {north.centre, 180}};
  return s;
}

struct ChannelSample {
  double c, f, w;            // centre q, floor height, floor half-width (metres)
  double cFar, dcFar, fFar;  // centre, its slope dq/dp, and floor, smoothed over +-1.5 km
};

class Channel {
 public:
  static constexpr double kStepM = 10;

  explicit Channel(const ChannelSpec& spec) : alongU_(spec.alongU) {
    p0_ = spec.centre.front().p;
    p1_ = spec.centre.back().p;
    const std::size_t n = static_cast<std::size_t>(std::ceil((p1_ - p0_) / kStepM)) + 1;
    c_ = tabulate(spec.centre, n);
    f_ = tabulate(spec.floor, n);
    w_ = tabulate(spec.halfWidth, n);
    smooth(c_, 15, 2);  // +-150 m: bends stay tight enough to hide the road beyond them
    smooth(f_, 10, 2);  // +-100 m: keeps the headwall planar between its ends
    smooth(w_, 15, 2);
    cFar_ = c_;
    smooth(cFar_, 50, 3);
    fFar_ = f_;
    smooth(fFar_, 50, 3);
    dcFar_ = slope(cFar_);
  }

  bool alongU() const { return alongU_; }
  double p0() const { return p0_; }
  double p1() const { return p1_; }

  ChannelSample at(double p) const {
    const double x = (clampd(p, p0_, p1_) - p0_) / kStepM;
    const std::size_t i = std::min(static_cast<std::size_t>(x), c_.size() - 2);
    const double t = x - static_cast<double>(i);
    return {lerp(c_[i], c_[i + 1], t),       lerp(f_[i], f_[i + 1], t),         lerp(w_[i], w_[i + 1], t),
            lerp(cFar_[i], cFar_[i + 1], t), lerp(dcFar_[i], dcFar_[i + 1], t), lerp(fFar_[i], fFar_[i + 1], t)};
  }

  // Distance from (p, q) to the centre line, exact for the fixed polyline through every 4th table
  // sample (40 m apart along p; fixed, so the distance is continuous). Only centre points within
  // `reach` of p along the axis are searched: enough when the distance is at most `reach`,
  // because any centre point is at least |dp| away.
  double distanceToCentre(double p, double q, double reach) const {
    constexpr std::size_t kEvery = 4;
    const std::size_t last = (c_.size() - 1) / kEvery * kEvery;
    const auto sample = [&](double x) { return static_cast<std::size_t>(clampd(x, 0.0, static_cast<double>(last))); };
    const std::size_t i0 = sample(std::floor((p - reach - p0_) / kStepM)) / kEvery * kEvery;
    const std::size_t i1 = sample(std::ceil((p + reach - p0_) / kStepM));
    double best2 = std::numeric_limits<double>::infinity();
    for (std::size_t i = i0; i < i1; i += kEvery) {
      const std::size_t j = i + kEvery;
      const double pa = p0_ + static_cast<double>(i) * kStepM;
      const double ep = static_cast<double>(kEvery) * kStepM, eq = c_[j] - c_[i];
      const double t = clampd(((p - pa) * ep + (q - c_[i]) * eq) / (ep * ep + eq * eq), 0.0, 1.0);
      const double dp = p - (pa + t * ep), dq = q - (c_[i] + t * eq);
      best2 = std::min(best2, dp * dp + dq * dq);
    }
    return std::sqrt(best2);
  }

  // Local point (u, v) at parameter p with the centre offset by `offset` metres along q.
  Pt point(double p, double offset = 0) const {
    const double q = at(p).c + offset;
    return alongU_ ? Pt{p, q} : Pt{q, p};
  }

 private:
  // Piecewise-linear through the keys (sorted by p), sampled every kStepM from p0_.
  std::vector<double> tabulate(const std::vector<Key>& k, std::size_t n) const {
    std::vector<double> out(n);
    std::size_t j = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double p = p0_ + static_cast<double>(i) * kStepM;
      while (j + 2 < k.size() && p > k[j + 1].p) ++j;
      const double t = clampd((p - k[j].p) / (k[j + 1].p - k[j].p), 0.0, 1.0);
      out[i] = lerp(k[j].value, k[j + 1].value, t);
    }
    return out;
  }

  static std::vector<double> slope(const std::vector<double>& c) {
    std::vector<double> d(c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
      const std::size_t a = i == 0 ? 0 : i - 1, b = std::min(i + 1, c.size() - 1);
      d[i] = (c[b] - c[a]) / (static_cast<double>(b - a) * kStepM);
    }
    return d;
  }

  // Repeated centred box filter; the window shrinks at the ends so the end values stay put.
  static void smooth(std::vector<double>& x, int half, int passes) {
    const int n = static_cast<int>(x.size());
    std::vector<double> y(x.size());
    for (int pass = 0; pass < passes; ++pass) {
      for (int i = 0; i < n; ++i) {
        const int r = std::min({half, i, n - 1 - i});
        double s = 0;
        for (int j = i - r; j <= i + r; ++j) s += x[static_cast<std::size_t>(j)];
        y[static_cast<std::size_t>(i)] = s / (2 * r + 1);
      }
      x.swap(y);
    }
  }

  bool alongU_ = false;
  double p0_ = 0, p1_ = 0;
  std::vector<double> c_, f_, w_, cFar_, dcFar_, fFar_;
};

const std::array<Channel, 3>& channels() {
  static const std::array<Channel, 3> ch{Channel(pieceA()), Channel(pieceB()), Channel(pieceC())};
  return ch;
}

void addChannel(const Channel& ch, double u, double v, double relief, double& h) {
  const double p = ch.alongU() ? u : v, q = ch.alongU() ? v : u;
  const double pastEnd = std::max(0.0, ch.p0() - p) + std::max(0.0, p - ch.p1());
  if (pastEnd > 4500) return;
  const ChannelSample s = ch.at(p);
  const double dq = q - s.c;
  if (std::abs(dq) > 4500) return;
  // Raised steeply beyond 3 km, so the cut-offs above leave no seam.
  const double outside = 2.0 * (ramp(std::abs(dq) - 3000.0, 200.0) + ramp(pastEnd - 3000.0, 200.0));
  // Near the centre line: the exact distance, so the bends leave sharp spurs between them. Far
  // from it: the distance to the tangent of the heavily smoothed centre line, which is cheap and
  // ignores bends that no longer matter there. Floor and width are taken at the point's own p:
  // the floor is level across the channel and never jumps where two bends are equally near. Far
  // out the floor is the smoothed one, so its breaks (the headwall's foot) leave no long crease.
  constexpr double kNearM = 600, kFarM = 1200;
  const double far = smoothstep(kNearM, kFarM, std::abs(dq));
  double across = 0;
  if (far < 1) across += (1 - far) * ch.distanceToCentre(p, q, std::min(std::abs(dq), kFarM));
  if (far > 0) across += far * std::abs(q - s.cFar) / std::sqrt(1 + s.dcFar * s.dcFar);
  // Past an end the wall closes round like a valley head.
  const double t = across - s.w + pastEnd;
  const double floor = lerp(s.f, s.fFar, far);
  h = carveValley(h, floor + relief * (valleyWall(t, 0.08) + outside), floor, 80.0);
}

// ---------------------------------------------------------------------------------------------
// Relief factor: five octaves of periodic gradient noise (4000 m .. 250 m) plus ridged octaves
// that sharpen crests, around 1 (0.45 .. 1.6). Every valley wall's height above its floor is
// multiplied by it, so the detail scales with the relief: none on a floor, the most on the ridges,
// and no pit ever below a floor. Wavelengths divide kP, so the pattern repeats with the tile.
double reliefFactor(double u, double v) {
  constexpr double kAmp[5] = {0.22, 0.11, 0.06, 0.035, 0.02};
  constexpr double kRidgeAmp[5] = {0, 0.10, 0.05, 0.02, 0};
  double m = 1.0;
  double wavelength = 4000;
  std::int64_t period = 8;
  for (int k = 0; k < 5; ++k) {
    const double g =
        gradientNoise(u / wavelength, v / wavelength, period, mix64(0x5EEDULL + static_cast<std::uint64_t>(k)));
    const double r = 1.0 - std::min(std::abs(g), 1.0);
    m += kAmp[k] * g + kRidgeAmp[k] * (r * r - 0.4);
    wavelength *= 0.5;
    period *= 2;
  }
  return m;
}

// Soft ceiling: heights above the knee are compressed so they never reach kMaxHeightM.
double softCap(double h) {
  constexpr double kKnee = 2450, kRoom = kMaxHeightM - 5 - kKnee;
  return h <= kKnee ? h : kKnee + kRoom * std::tanh((h - kKnee) / kRoom);
}

// Terrain before the road carving, at local (u, v) in [0, kP).
double naturalHeight(double u, double v) {
  const double relief = reliefFactor(u, v);
  const ValleyLine main = mainValleyTable().at(u);
  const ValleyLine north = northValleyTable().at(u);
  double h = smin(main.floor + relief * valleyWall(beyondFloor(v, main), main.upperSlope),
                  north.floor + relief * valleyWall(beyondFloor(v, north), north.upperSlope), 80.0);
  // Side valleys see a domain-warped position (+-350 m across them, 2 km wavelength): their walls
  // and spurs then meander instead of running straight. The valleys with roads are not warped.
  const double uw = u + 350.0 * gradientNoise(u / 2000.0, v / 2000.0, 16, 0x3A4B1ULL);
  const ValleyLine mainW = mainValleyTable().at(uw), northW = northValleyTable().at(uw);
  for (const TributaryFamily& fam : kFamilies) addTributaries(uw, v, relief, fam, fam.northValley ? northW : mainW, h);
  for (const Channel& ch : channels()) addChannel(ch, u, v, relief, h);
  return softCap(h);
}

// ---------------------------------------------------------------------------------------------
// Road geometry helpers (local metres).

// Replaces each interior corner by a circular arc of radius[i] (smaller if the neighbouring
// segments are too short), sampled every 5 degrees at most.
std::vector<Pt> roundCorners(const std::vector<Pt>& p, const std::vector<double>& radius) {
  std::vector<Pt> out{p.front()};
  for (std::size_t i = 1; i + 1 < p.size(); ++i) {
    const double lin = length(p[i - 1], p[i]), lout = length(p[i], p[i + 1]);
    const Pt a{(p[i][0] - p[i - 1][0]) / lin, (p[i][1] - p[i - 1][1]) / lin};
    const Pt b{(p[i + 1][0] - p[i][0]) / lout, (p[i + 1][1] - p[i][1]) / lout};
    const double turn = std::acos(clampd(a[0] * b[0] + a[1] * b[1], -1.0, 1.0));
    if (turn < 1e-4) {
      out.push_back(p[i]);
      continue;
    }
    const double tanHalf = std::tan(0.5 * turn);
    const double tangent = std::min(radius[i] * tanHalf, 0.5 * std::min(lin, lout));
    const double r = tangent / tanHalf;
    const Pt t1{p[i][0] - a[0] * tangent, p[i][1] - a[1] * tangent};
    const double side = (a[0] * b[1] - a[1] * b[0]) > 0 ? 1.0 : -1.0;  // +1 left turn
    const Pt centre{t1[0] - side * a[1] * r, t1[1] + side * a[0] * r};
    const double start = std::atan2(t1[1] - centre[1], t1[0] - centre[0]);
    const int steps = std::max(1, static_cast<int>(std::ceil(turn / (5.0 * kPi / 180.0))));
    for (int s = 0; s <= steps; ++s) {
      const double ang = start + side * turn * s / steps;
      out.push_back({centre[0] + r * std::cos(ang), centre[1] + r * std::sin(ang)});
    }
  }
  out.push_back(p.back());
  return out;
}

// Evenly spaced points along the polyline, spacing <= maxSpacing, both ends kept exactly.
std::vector<Pt> resample(const std::vector<Pt>& p, double maxSpacing) {
  std::vector<double> s(p.size(), 0.0);
  for (std::size_t i = 1; i < p.size(); ++i) s[i] = s[i - 1] + length(p[i - 1], p[i]);
  const double total = s.back();
  const int n = std::max(1, static_cast<int>(std::ceil(total / maxSpacing)));
  std::vector<Pt> out;
  out.reserve(static_cast<std::size_t>(n) + 1);
  std::size_t j = 0;
  for (int k = 0; k < n; ++k) {
    const double target = total * k / n;
    while (j + 2 < p.size() && s[j + 1] < target) ++j;
    const double seg = s[j + 1] - s[j];
    const double t = seg > 0 ? clampd((target - s[j]) / seg, 0.0, 1.0) : 0.0;
    out.push_back({lerp(p[j][0], p[j + 1][0], t), lerp(p[j][1], p[j + 1][1], t)});
  }
  out.push_back(p.back());
  return out;
}

std::vector<double> naturalProfile(const std::vector<Pt>& p) {
  std::vector<double> z(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) z[i] = naturalHeight(wrap(p[i][0]), wrap(p[i][1]));
  return z;
}

// Centred moving average over +-half vertices, `passes` times; ends stay put.
void smoothProfile(std::vector<double>& z, int half, int passes) {
  const int n = static_cast<int>(z.size());
  std::vector<double> y(z.size());
  for (int p = 0; p < passes; ++p) {
    for (int i = 0; i < n; ++i) {
      const int r = std::min({half, i, n - 1 - i});
      double s = 0;
      for (int j = i - r; j <= i + r; ++j) s += z[static_cast<std::size_t>(j)];
      y[static_cast<std::size_t>(i)] = s / (2 * r + 1);
    }
    z.swap(y);
  }
}

constexpr double kWholeWay = std::numeric_limits<double>::infinity();

// Shifts the profile so its first (atStart) or last vertex has `value`, fading the shift out over
// `fadeM` of road (kWholeWay: no fade), so a way joins a node another way owns without a step.
void pinProfile(std::vector<double>& z, const std::vector<Pt>& p, bool atStart, double value, double fadeM) {
  const std::size_t n = z.size();
  const std::size_t end = atStart ? 0 : n - 1;
  const double delta = value - z[end];
  double s = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = atStart ? k : n - 1 - k;
    if (k > 0) s += length(p[atStart ? i - 1 : i + 1], p[i]);
    if (s >= fadeM) break;
    z[i] += delta * (1.0 - s / fadeM);
  }
}

// from, from + step, ... up to `to` (inclusive), computed by index so no error accumulates.
std::vector<double> steps(double from, double to, double step) {
  std::vector<double> out;
  for (int i = 0; from + i * step <= to; ++i) out.push_back(from + i * step);
  return out;
}

std::size_t nearestIndex(const std::vector<Pt>& p, Pt q) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < p.size(); ++i)
    if (length(p[i], q) < length(p[best], q)) best = i;
  return best;
}

// ---------------------------------------------------------------------------------------------
// The network. All design values are in the local frame of the first tile.

constexpr double kVertexSpacingM = 30;  // resampling target; every segment is 20 .. 30 m
constexpr double kHairpinRadiusM = 25;  // tight enough to turn > 150 degrees within 150 m
constexpr double kTunnelCoverM = 20;    // terrain this far above the road: tunnel, not cutting

class NetworkBuilder {
 public:
  static constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();

  // Adds nodes for local points `p` with road heights `z`; the first and/or last point reuse
  // existing nodes `firstNode` / `lastNode` unless kNone (junctions share node ids).
  std::vector<std::size_t> addNodes(const std::vector<Pt>& p, const std::vector<double>& z,
                                    std::size_t firstNode = kNone, std::size_t lastNode = kNone) {
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (i == 0 && firstNode != kNone) {
        idx.push_back(firstNode);
      } else if (i + 1 == p.size() && lastNode != kNone) {
        idx.push_back(lastNode);
      } else {
        RoadNode n;
        n.id = static_cast<std::int64_t>(net.nodes.size()) + 1;
        n.eastingM = p[i][0] + kOriginEastingM;
        n.northingM = p[i][1] + kSouthNorthingM;
        n.elevationM = z[i];
        idx.push_back(net.nodes.size());
        net.nodes.push_back(n);
      }
    }
    return idx;
  }

  void addWay(std::vector<std::size_t> idx, Tags tags, bool tunnel = false) {
    RoadWay w;
    w.id = static_cast<std::int64_t>(net.ways.size()) + 1;
    w.nodes = std::move(idx);
    w.tags = std::move(tags);
    w.tunnel = tunnel;
    net.ways.push_back(std::move(w));
  }

  RoadNetwork net;
};

RoadNetwork buildNetwork() {
  NetworkBuilder b;
  const Channel& gorge = channels()[0];
  const Channel& traverse = channels()[1];
  const Channel& descent = channels()[2];

  // 1. Valley road (highway=primary) along the north half of the main valley floor, straight past
  //    the bend, so it meets the spur the bend leaves and tunnels through it.
  std::vector<Pt> valley;
  for (double u : steps(500, 31500, 10)) valley.push_back({u, mainValleyCentreUnbent(u) + kValleyRoadOffsetM});
  valley = resample(valley, kVertexSpacingM);
  std::vector<double> valleyZ = naturalProfile(valley);
  for (std::size_t i = 0; i < valley.size(); ++i) valleyZ[i] = std::min(valleyZ[i], mainValleyFloor(valley[i][0]));
  smoothProfile(valleyZ, 3, 2);
  // The tunnel: the run of vertices around the bend where the spur stands kTunnelCoverM above the
  // road; its portals are the vertices just outside.
  const std::size_t bendIdx = nearestIndex(valley, {kBendU, mainValleyCentreUnbent(kBendU) + kValleyRoadOffsetM});
  auto covered = [&](std::size_t i) { return naturalHeight(valley[i][0], valley[i][1]) - valleyZ[i] > kTunnelCoverM; };
  if (!covered(bendIdx)) throw std::logic_error("synthetic region: the valley road does not meet the bend spur");
  std::size_t portalW = bendIdx, portalE = bendIdx;
  while (portalW > 0 && covered(portalW)) --portalW;
  while (portalE + 1 < valley.size() && covered(portalE)) ++portalE;

  const Tags valleyTags{{"highway", "primary"}, {"name", "Synthetic Valley Road"}, {"ref", "SV-1"}};
  Tags tunnelTags = valleyTags;
  tunnelTags.insert(tunnelTags.end(), {{"tunnel", "yes"}, {"layer", "-1"}, {"name:tunnel", "Synthetic Spur Tunnel"}});
  const std::vector<std::size_t> valleyNodes = b.addNodes(valley, valleyZ);
  auto slice = [&](std::size_t from, std::size_t to) {
    return std::vector<std::size_t>(valleyNodes.begin() + static_cast<std::ptrdiff_t>(from),
                                    valleyNodes.begin() + static_cast<std::ptrdiff_t>(to) + 1);
  };
  b.addWay(slice(0, portalW), valleyTags);
  b.addWay(slice(portalW, portalE), tunnelTags, true);
  b.addWay(slice(portalE, valley.size() - 1), valleyTags);

  // 2. Pass road (highway=secondary) from the T junction at u = 14000: up the gorge floor, the
  //    switchbacks on the planar headwall, the high valley, the col, east behind the ridge, and
  //    down to the northern valley.
  const std::size_t junction = nearestIndex(valley, {14000, mainValleyCentreUnbent(14000) + kValleyRoadOffsetM});
  std::vector<Pt> ctrl{valley[junction]};
  std::vector<double> radius{0};
  auto add = [&](Pt q, double r) {
    ctrl.push_back(q);
    radius.push_back(r);
  };
  for (double v : steps(valley[junction][1] + 150, kHeadwallBottomV - 150, kVertexSpacingM)) add(gorge.point(v), 80);
  for (int k = 0; k < kSwitchbackCorners; ++k) {
    const double side = (k % 2 == 0) ? -1.0 : 1.0;  // H0 west, H1 east, ...
    const bool hairpin = k > 0 && k + 1 < kSwitchbackCorners;
    add({kHeadwallCentreU + side * kSwitchbackHalfWidthM, kHeadwallBottomV + kSwitchbackRiseV * k},
        hairpin ? kHairpinRadiusM : 60);
  }
  for (double v : steps(kHeadwallTopV + 530, kColV, kVertexSpacingM)) add(gorge.point(v), 80);
  for (double u : steps(kColU + 250, kDescentU - 250, kVertexSpacingM)) add(traverse.point(u), 80);
  for (double v : steps(traverse.at(kDescentU).c + 250, descent.p1() - 200, kVertexSpacingM)) add(descent.point(v), 80);
  radius.back() = 0;
  std::vector<Pt> pass = resample(roundCorners(ctrl, radius), kVertexSpacingM);
  pass.front() = valley[junction];  // exactly the junction node
  std::vector<double> passZ = naturalProfile(pass);
  // +-150 m smoothing spreads each hairpin's climb over its legs: the terrain is then carved to
  // this profile, which gives every hairpin its platform.
  smoothProfile(passZ, 5, 2);
  pinProfile(passZ, pass, true, valleyZ[junction], 300);
  const std::vector<std::size_t> passNodes = b.addNodes(pass, passZ, valleyNodes[junction]);
  b.addWay(passNodes, {{"highway", "secondary"}, {"name", "Synthetic Pass Road"}, {"ref", "SP-1"}});

  // The col: the pass road's highest vertex, tagged as a mountain pass.
  std::size_t col = 0;
  for (std::size_t i = 1; i < passZ.size(); ++i)
    if (passZ[i] > passZ[col]) col = i;
  char ele[32];
  std::snprintf(ele, sizeof ele, "%.0f", passZ[col]);
  b.net.nodeTags.push_back({passNodes[col], {{"mountain_pass", "yes"}, {"name", "Synthetic Col"}, {"ele", ele}}});

  // 3. One-way slip road (secondary_link) for traffic from the east turning up the pass: from the
  //    valley road 5 vertices east of the junction to the pass road's 5th vertex, a quadratic
  //    Bezier curve with its control point at the junction.
  {
    const Pt a = valley[junction + 5], c = valley[junction], e = pass[5];
    std::vector<Pt> curve;
    for (int i = 0; i <= 100; ++i) {
      const double t = i / 100.0;
      curve.push_back({(1 - t) * (1 - t) * a[0] + 2 * (1 - t) * t * c[0] + t * t * e[0],
                       (1 - t) * (1 - t) * a[1] + 2 * (1 - t) * t * c[1] + t * t * e[1]});
    }
    curve = resample(curve, kVertexSpacingM);
    curve.front() = a;
    curve.back() = e;
    std::vector<double> z = naturalProfile(curve);
    smoothProfile(z, 2, 2);
    pinProfile(z, curve, true, valleyZ[junction + 5], kWholeWay);
    pinProfile(z, curve, false, passZ[5], 100);
    b.addWay(b.addNodes(curve, z, valleyNodes[junction + 5], passNodes[5]),
             {{"highway", "secondary_link"}, {"oneway", "yes"}});
  }

  // 4. Residential dead end across the valley floor to a hamlet at the foot of the south wall.
  {
    const std::size_t s = nearestIndex(valley, {10500, mainValleyCentreUnbent(10500) + kValleyRoadOffsetM});
    const Pt start = valley[s];
    const double centre = mainValley(start[0]).centre;
    std::vector<Pt> stub{
        start, {start[0] + 40, centre - 150}, {start[0] + 120, centre - 330}, {start[0] + 260, centre - 420}};
    stub = resample(roundCorners(stub, {0, 120, 120, 0}), kVertexSpacingM);
    stub.front() = start;
    std::vector<double> z = naturalProfile(stub);
    smoothProfile(z, 2, 2);
    pinProfile(z, stub, true, valleyZ[s], kWholeWay);
    b.addWay(b.addNodes(stub, z, valleyNodes[s]), {{"highway", "residential"}, {"name", "Synthetic Hamlet Lane"}});
  }

  b.net.passRoute.id = 1;
  b.net.passRoute.name = "Synthetic pass";
  b.net.passRoute.nodes = passNodes;
  return std::move(b.net);
}

// ---------------------------------------------------------------------------------------------
// Road carving: near a road the terrain is pulled to the road surface, flat within kCarveInnerM
// of the centre line and blended back to the natural terrain by kCarveOuterM. The outer radius
// exceeds a 50 m DEM cell, so the DEM samples around a road carry its bench. Segments are found
// through a bucket grid over the tile, so the cost away from roads is one lookup.

constexpr double kCarveInnerM = 8, kCarveOuterM = 60;
constexpr double kBucketM = 125;
constexpr int kBuckets = static_cast<int>(kP / kBucketM);  // 256 per side

struct CarveSegment {
  Pt a, b;              // local metres
  double za, zb;        // road surface heights at a and b
  bool roundA, roundB;  // the bench extends round the end (false at a tunnel portal)
};

class CarveIndex {
 public:
  explicit CarveIndex(const RoadNetwork& net) {
    // The spur stays whole above a tunnel, and the approach cuts end square at its portals.
    std::vector<bool> portal(net.nodes.size(), false);
    for (const RoadWay& w : net.ways)
      if (w.tunnel) portal[w.nodes.front()] = portal[w.nodes.back()] = true;
    for (const RoadWay& w : net.ways) {
      if (w.tunnel) continue;
      for (std::size_t i = 0; i + 1 < w.nodes.size(); ++i) {
        const RoadNode& p = net.nodes[w.nodes[i]];
        const RoadNode& q = net.nodes[w.nodes[i + 1]];
        segments_.push_back({{p.eastingM - kOriginEastingM, p.northingM - kSouthNorthingM},
                             {q.eastingM - kOriginEastingM, q.northingM - kSouthNorthingM},
                             p.elevationM,
                             q.elevationM,
                             !portal[w.nodes[i]],
                             !portal[w.nodes[i + 1]]});
      }
    }
    // Two passes, counting then filling: a compact bucket -> segments table.
    std::vector<std::vector<std::uint32_t>> lists(static_cast<std::size_t>(kBuckets) * kBuckets);
    for (std::size_t s = 0; s < segments_.size(); ++s) {
      const CarveSegment& g = segments_[s];
      const int x0 = bucket(std::min(g.a[0], g.b[0]) - kCarveOuterM),
                x1 = bucket(std::max(g.a[0], g.b[0]) + kCarveOuterM);
      const int y0 = bucket(std::min(g.a[1], g.b[1]) - kCarveOuterM),
                y1 = bucket(std::max(g.a[1], g.b[1]) + kCarveOuterM);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x)
          lists[static_cast<std::size_t>(y) * kBuckets + static_cast<std::size_t>(x)].push_back(
              static_cast<std::uint32_t>(s));
    }
    start_.assign(lists.size() + 1, 0);
    for (std::size_t i = 0; i < lists.size(); ++i)
      start_[i + 1] = start_[i] + static_cast<std::uint32_t>(lists[i].size());
    items_.reserve(start_.back());
    for (const auto& l : lists) items_.insert(items_.end(), l.begin(), l.end());
  }

  double carve(double u, double v, double h) const {
    const std::size_t cell = static_cast<std::size_t>(bucket(v)) * kBuckets + static_cast<std::size_t>(bucket(u));
    double wSum = 0, zSum = 0, aMax = 0;
    for (std::uint32_t k = start_[cell]; k < start_[cell + 1]; ++k) {
      const CarveSegment& g = segments_[items_[k]];
      const double ex = g.b[0] - g.a[0], ey = g.b[1] - g.a[1];
      const double tLine = ((u - g.a[0]) * ex + (v - g.a[1]) * ey) / (ex * ex + ey * ey);
      if ((tLine < 0 && !g.roundA) || (tLine > 1 && !g.roundB)) continue;
      const double t = clampd(tLine, 0.0, 1.0);
      const double dx = u - (g.a[0] + t * ex), dy = v - (g.a[1] + t * ey);
      const double d2 = dx * dx + dy * dy;
      if (d2 >= kCarveOuterM * kCarveOuterM) continue;
      const double d = std::sqrt(d2);
      const double a = 1.0 - smoothstep(kCarveInnerM, kCarveOuterM, d);
      // Nearer segments dominate, so two legs of a hairpin each keep their own height.
      const double w = a / (d * d + 25.0);
      zSum += w * lerp(g.za, g.zb, t);
      wSum += w;
      aMax = std::max(aMax, a);
    }
    return wSum > 0 ? lerp(h, zSum / wSum, aMax) : h;
  }

 private:
  static int bucket(double x) { return std::clamp(static_cast<int>(std::floor(x / kBucketM)), 0, kBuckets - 1); }

  std::vector<CarveSegment> segments_;
  std::vector<std::uint32_t> start_, items_;
};

const CarveIndex& carveIndex() {
  static const CarveIndex index(roadNetwork());
  return index;
}

// ---------------------------------------------------------------------------------------------
// Writers.

std::string lastGdalError(const char* fallback) {
  const std::string msg = CPLGetLastErrorMsg();
  return msg.empty() ? std::string(fallback) : msg;
}

struct DatasetCloser {
  void operator()(GDALDataset* ds) const { GDALClose(ds); }
};

std::string xmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string jsonEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out;
}

}  // namespace

void validate(const SynthOptions& o, const std::filesystem::path& file) {
  if (o.cells < 1 || o.cells > 50000)
    throw SynthError(file, "--cells must be 1 .. 50000, got " + std::to_string(o.cells));
  if (!(o.spacingM >= 0.1 && o.spacingM <= 10000))
    throw SynthError(file, "--spacing must be 0.1 .. 10000 m, got " + std::to_string(o.spacingM));
}

// ---------------------------------------------------------------------------------------------

double terrainHeight(double eastingM, double northingM) {
  const double u = wrap(eastingM - kOriginEastingM);
  const double v = wrap(northingM - kSouthNorthingM);
  const double h = carveIndex().carve(u, v, naturalHeight(u, v));
  return clampd(h, kMinHeightM, kMaxHeightM);  // a guard only: the design stays inside
}

const RoadNetwork& roadNetwork() {
  static const RoadNetwork net = buildNetwork();
  return net;
}

std::vector<std::array<double, 2>> routePoints(const RoadNetwork& net, const Route& route) {
  std::vector<std::array<double, 2>> p;
  p.reserve(route.nodes.size());
  for (std::size_t i : route.nodes) p.push_back({net.nodes[i].eastingM, net.nodes[i].northingM});
  return p;
}

double polylineLengthM(std::span<const std::array<double, 2>> points) {
  double s = 0;
  for (std::size_t i = 1; i < points.size(); ++i) s += length(points[i - 1], points[i]);
  return s;
}

int countHairpins(std::span<const std::array<double, 2>> points) {
  struct Seg {
    double dx, dy, mid;  // unit direction, path position of the midpoint (metres)
  };
  std::vector<Seg> segs;
  double s = 0;
  for (std::size_t i = 1; i < points.size(); ++i) {
    const double len = length(points[i - 1], points[i]);
    if (len <= 0) continue;
    segs.push_back({(points[i][0] - points[i - 1][0]) / len, (points[i][1] - points[i - 1][1]) / len, s + 0.5 * len});
    s += len;
  }
  const double minCos = std::cos(kHairpinMinTurnDeg * kPi / 180.0);
  int count = 0;
  std::size_t i = 0;
  while (i < segs.size()) {
    std::size_t found = 0;
    for (std::size_t j = i + 1; j < segs.size() && segs[j].mid - segs[i].mid <= kHairpinMaxPathM; ++j) {
      if (segs[i].dx * segs[j].dx + segs[i].dy * segs[j].dy < minCos) {
        found = j;
        break;
      }
    }
    if (found > 0) {
      ++count;
      i = found;
    } else {
      ++i;
    }
  }
  return count;
}

DemSummary writeDem(const SynthOptions& options, const std::filesystem::path& file) {
  validate(options, file);
  GDALAllRegister();
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (driver == nullptr) throw SynthError(file, "GDAL has no GTiff driver");

  DemSummary sum;
  sum.width = sum.height = options.cells;
  sum.compressed = options.cells <= kMaxCompressedCells;
  CPLStringList create;
  create.SetNameValue("TILED", "YES");
  create.SetNameValue("BLOCKXSIZE", "256");
  create.SetNameValue("BLOCKYSIZE", "256");
  create.SetNameValue("COMPRESS", sum.compressed ? "DEFLATE" : "NONE");
  if (sum.compressed) create.SetNameValue("PREDICTOR", "3");  // floating-point predictor
  create.SetNameValue("BIGTIFF", "IF_NEEDED");

  std::filesystem::path temp = file;
  temp += kTempSuffix;
  CPLErrorReset();
  std::unique_ptr<GDALDataset, DatasetCloser> ds(
      driver->Create(temp.c_str(), options.cells, options.cells, 1, GDT_Float32, create.List()));
  if (!ds) throw SynthError(file, "cannot create: " + lastGdalError("GTiff driver refused"));
  auto failAndRemove = [&](const std::string& what) {
    ds.reset();
    std::remove(temp.c_str());
    throw SynthError(file, what);
  };

  const double s = options.spacingM;
  double gt[6] = {kOriginEastingM, s, 0, kOriginNorthingM, 0, -s};  // north-up, pixel-is-area
  OGRSpatialReference srs;
  if (srs.importFromEPSG(kEpsg) != OGRERR_NONE) failAndRemove("cannot build EPSG:32631: " + lastGdalError("PROJ"));
  if (ds->SetGeoTransform(gt) != CE_None || ds->SetSpatialRef(&srs) != CE_None)
    failAndRemove("cannot georeference: " + lastGdalError("GTiff"));

  GDALRasterBand* band = ds->GetRasterBand(1);
  constexpr int kStripRows = 256;  // one row of TIFF tiles: each strip completes its tiles
  const int n = options.cells;
  std::vector<float> strip(static_cast<std::size_t>(kStripRows) * static_cast<std::size_t>(n));
  std::vector<double> eastings(static_cast<std::size_t>(n));
  for (int c = 0; c < n; ++c) eastings[static_cast<std::size_t>(c)] = kOriginEastingM + (c + 0.5) * s;
  sum.minM = std::numeric_limits<double>::infinity();
  sum.maxM = -std::numeric_limits<double>::infinity();
  for (int row0 = 0; row0 < n; row0 += kStripRows) {
    const int rows = std::min(kStripRows, n - row0);
    for (int r = 0; r < rows; ++r) {
      const double northing = kOriginNorthingM - (row0 + r + 0.5) * s;  // cell centre
      float* out = strip.data() + static_cast<std::size_t>(r) * static_cast<std::size_t>(n);
      for (int c = 0; c < n; ++c) {
        const float h = static_cast<float>(terrainHeight(eastings[static_cast<std::size_t>(c)], northing));
        out[c] = h;
        sum.minM = std::min(sum.minM, static_cast<double>(h));
        sum.maxM = std::max(sum.maxM, static_cast<double>(h));
      }
    }
    if (band->RasterIO(GF_Write, 0, row0, n, rows, strip.data(), n, rows, GDT_Float32, 0, 0, nullptr) != CE_None)
      failAndRemove("cannot write rows " + std::to_string(row0) + "..: " + lastGdalError("GTiff write failed"));
    // Write the finished tiles now, so the block cache never holds more than one strip.
    if (band->FlushCache() != CE_None) failAndRemove("cannot write: " + lastGdalError("GTiff flush failed"));
  }
  CPLErrorReset();
  ds.reset();  // closing writes the directory
  if (CPLGetLastErrorType() == CE_Failure) {
    std::remove(temp.c_str());
    throw SynthError(file, "cannot finish: " + lastGdalError("GTiff close failed"));
  }
  std::error_code ec;
  std::filesystem::rename(temp, file, ec);
  if (ec) {
    std::remove(temp.c_str());
    throw SynthError(file, "cannot rename into place: " + ec.message());
  }
  return sum;
}

std::string osmXml(const RoadNetwork& net) {
  OGRSpatialReference utm, wgs;
  utm.importFromEPSG(kEpsg);
  wgs.importFromEPSG(4326);
  utm.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  wgs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);  // x = longitude, y = latitude
  std::unique_ptr<OGRCoordinateTransformation> ct(OGRCreateCoordinateTransformation(&utm, &wgs));
  if (!ct) throw std::runtime_error("cannot transform EPSG:32631 to EPSG:4326: " + lastGdalError("PROJ"));
  std::vector<double> lon(net.nodes.size()), lat(net.nodes.size());
  for (std::size_t i = 0; i < net.nodes.size(); ++i) {
    lon[i] = net.nodes[i].eastingM;
    lat[i] = net.nodes[i].northingM;
  }
  if (!ct->Transform(static_cast<int>(net.nodes.size()), lon.data(), lat.data()))
    throw std::runtime_error("cannot transform road nodes to WGS 84: " + lastGdalError("PROJ"));

  std::vector<const Tags*> tagsOf(net.nodes.size(), nullptr);
  for (const auto& [node, tags] : net.nodeTags) tagsOf[node] = &tags;

  std::string x = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<osm version=\"0.6\" generator=\"clearroute-synth\">\n";
  char buf[256];
  std::snprintf(buf, sizeof buf, "  <bounds minlat=\"%.7f\" minlon=\"%.7f\" maxlat=\"%.7f\" maxlon=\"%.7f\"/>\n",
                *std::min_element(lat.begin(), lat.end()), *std::min_element(lon.begin(), lon.end()),
                *std::max_element(lat.begin(), lat.end()), *std::max_element(lon.begin(), lon.end()));
  x += buf;
  auto writeTags = [&](const Tags& tags) {
    for (const auto& [k, v] : tags) x += "    <tag k=\"" + xmlEscape(k) + "\" v=\"" + xmlEscape(v) + "\"/>\n";
  };
  for (std::size_t i = 0; i < net.nodes.size(); ++i) {
    std::snprintf(buf, sizeof buf, "  <node id=\"%lld\" version=\"1\" lat=\"%.7f\" lon=\"%.7f\"",
                  static_cast<long long>(net.nodes[i].id), lat[i], lon[i]);
    x += buf;
    if (tagsOf[i] == nullptr) {
      x += "/>\n";
    } else {
      x += ">\n";
      writeTags(*tagsOf[i]);
      x += "  </node>\n";
    }
  }
  for (const RoadWay& w : net.ways) {
    x += "  <way id=\"" + std::to_string(w.id) + "\" version=\"1\">\n";
    for (std::size_t n : w.nodes) x += "    <nd ref=\"" + std::to_string(net.nodes[n].id) + "\"/>\n";
    writeTags(w.tags);
    x += "  </way>\n";
  }
  x += "</osm>\n";
  return x;
}

std::string routesJson(const RoadNetwork& net) {
  const Route& r = net.passRoute;
  const std::vector<std::array<double, 2>> p = routePoints(net, r);
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "{\"routes\":[{\"id\":%d,\"name\":\"%s\",\"start_node\":%lld,\"end_node\":%lld,\"length_m\":%.1f,"
                "\"hairpins\":%d}]}\n",
                r.id, jsonEscape(r.name).c_str(), static_cast<long long>(net.nodes[r.nodes.front()].id),
                static_cast<long long>(net.nodes[r.nodes.back()].id), polylineLengthM(p), countHairpins(p));
  return buf;
}

void writeTextFile(const std::filesystem::path& file, const std::string& text) {
  std::filesystem::path temp = file;
  temp += kTempSuffix;
  std::FILE* f = std::fopen(temp.c_str(), "wb");
  if (f == nullptr) throw SynthError(file, std::string("cannot create: ") + std::strerror(errno));
  const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const int writeErrno = errno;
  const bool closed = std::fclose(f) == 0;
  if (!written || !closed) {
    std::remove(temp.c_str());
    throw SynthError(file, std::string("cannot write: ") + std::strerror(written ? errno : writeErrno));
  }
  std::error_code ec;
  std::filesystem::rename(temp, file, ec);
  if (ec) {
    std::remove(temp.c_str());
    throw SynthError(file, "cannot rename into place: " + ec.message());
  }
}

void checkRoadsInsideDem(const SynthOptions& options, const std::filesystem::path& file) {
  validate(options, file);
  const double size = options.cells * options.spacingM;
  for (const RoadNode& n : roadNetwork().nodes) {
    const bool inside = n.eastingM > kOriginEastingM && n.eastingM < kOriginEastingM + size &&
                        n.northingM < kOriginNorthingM && n.northingM > kOriginNorthingM - size;
    if (!inside) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "the roads need a DEM covering %.0f km x %.0f km; --cells %d --spacing %g covers %.1f km "
                    "(use --no-roads, or more cells)",
                    kTileSizeM / 1000, kTileSizeM / 1000, options.cells, options.spacingM, size / 1000);
      throw SynthError(file, buf);
    }
  }
}

}  // namespace clearroute::synth
