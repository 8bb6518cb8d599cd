// clearroute deform: adaptive exact predicates (predicates.h), after Shewchuk 1997, "Adaptive
// Precision Floating-Point Arithmetic and Fast Robust Geometric Predicates".
//
// Expansions (Shewchuk Sec. 2): a number is held as a sum of doubles e[0] + ... + e[n-1], ordered
// by increasing magnitude, nonoverlapping, with no zero component (the empty expansion is 0). Its
// sign is the sign of its last (largest) component. The building blocks are exact:
//   Two-Sum and Two-Diff (Knuth; Sec. 2.4, Thm 7): x = fl(a + b) and the roundoff y, x + y = a + b;
//   Fast-Two-Sum (Dekker; Thm 6), the same when |a| >= |b|;
//   Split (Dekker; Thm 17) and Two-Product (Thm 18): x = fl(a * b), x + y = a * b;
//   sumExpansions (Sec. 2.5, the merge of Fast-Expansion-Sum, Thm 13, with Two-Sum throughout);
//   scaleExpansion (Scale-Expansion, Thm 19).
// The error-bound constants are the paper's (Sec. 4.3 for orient2d, Sec. 4.4 for incircle).
#include "deform/predicates.h"

#include <array>
#include <cstddef>
#include <utility>

namespace clearroute::detail {
namespace {

constexpr double kEpsilon = 0x1p-53;        // unit roundoff of double
constexpr double kSplitter = 0x1p27 + 1.0;  // 2^ceil(53 / 2) + 1
constexpr double kResultBound = (3.0 + 8.0 * kEpsilon) * kEpsilon;
constexpr double kOrientBoundB = (2.0 + 12.0 * kEpsilon) * kEpsilon;
constexpr double kOrientBoundC = (9.0 + 64.0 * kEpsilon) * kEpsilon * kEpsilon;
constexpr double kIncircleBoundA = (10.0 + 96.0 * kEpsilon) * kEpsilon;
constexpr double kIncircleBoundB = (4.0 + 48.0 * kEpsilon) * kEpsilon;

void twoSum(double a, double b, double& x, double& y) {
  x = a + b;
  const double bVirtual = x - a;
  const double aVirtual = x - bVirtual;
  y = (a - aVirtual) + (b - bVirtual);
}

void twoDiff(double a, double b, double& x, double& y) {
  x = a - b;
  const double bVirtual = a - x;
  const double aVirtual = x + bVirtual;
  y = (a - aVirtual) + (bVirtual - b);
}

// The roundoff of x = fl(a - b), given x.
double diffTail(double a, double b, double x) {
  const double bVirtual = a - x;
  const double aVirtual = x + bVirtual;
  return (a - aVirtual) + (bVirtual - b);
}

void fastTwoSum(double a, double b, double& x, double& y) {  // |a| >= |b|
  x = a + b;
  y = b - (x - a);
}

void split(double a, double& hi, double& lo) {
  const double c = kSplitter * a;
  hi = c - (c - a);
  lo = a - hi;
}

void twoProduct(double a, double b, double& x, double& y) {
  x = a * b;
  double aHi = 0, aLo = 0, bHi = 0, bLo = 0;
  split(a, aHi, aLo);
  split(b, bHi, bLo);
  const double err = ((x - aHi * bHi) - aLo * bHi) - aHi * bLo;
  y = aLo * bLo - err;
}

int signOf(double v) {
  return (v > 0) - (v < 0);
}

/// An expansion in a fixed buffer: components [0, size), increasing magnitude.
template <std::size_t N>
struct Expansion {
  std::array<double, N> c{};
  std::size_t size = 0;

  void push(double v) {
    if (v != 0) c[size++] = v;
  }
  [[nodiscard]] int sign() const { return size == 0 ? 0 : signOf(c[size - 1]); }
  [[nodiscard]] double estimate() const {
    double sum = 0;
    for (std::size_t i = 0; i < size; ++i) sum += c[i];
    return sum;
  }
};

/// The exact difference a - b as an expansion of at most two components.
Expansion<2> exactDiff(double a, double b) {
  double x = 0, y = 0;
  twoDiff(a, b, x, y);
  Expansion<2> e;
  e.push(y);
  e.push(x);
  return e;
}

/// h = e + f (h has room for ne + nf components). Merges the components by magnitude and
/// accumulates them with Two-Sum, keeping each nonzero roundoff.
std::size_t sumExpansions(const double* e, std::size_t ne, const double* f, std::size_t nf, double* h) {
  std::size_t i = 0, j = 0, out = 0;
  auto next = [&]() {
    if (j >= nf || (i < ne && std::fabs(e[i]) < std::fabs(f[j]))) return e[i++];
    return f[j++];
  };
  if (ne + nf == 0) return 0;
  double q = next();
  while (i < ne || j < nf) {
    double sum = 0, roundoff = 0;
    twoSum(q, next(), sum, roundoff);
    if (roundoff != 0) h[out++] = roundoff;
    q = sum;
  }
  if (q != 0) h[out++] = q;
  return out;
}

/// h = e * b (h has room for 2 ne components).
std::size_t scaleExpansion(const double* e, std::size_t ne, double b, double* h) {
  if (ne == 0 || b == 0) return 0;
  std::size_t out = 0;
  double q = 0, roundoff = 0;
  twoProduct(e[0], b, q, roundoff);
  if (roundoff != 0) h[out++] = roundoff;
  for (std::size_t i = 1; i < ne; ++i) {
    double productHi = 0, productLo = 0, sum = 0;
    twoProduct(e[i], b, productHi, productLo);
    twoSum(q, productLo, sum, roundoff);
    if (roundoff != 0) h[out++] = roundoff;
    fastTwoSum(productHi, sum, q, roundoff);
    if (roundoff != 0) h[out++] = roundoff;
  }
  if (q != 0) h[out++] = q;
  return out;
}

template <std::size_t N, std::size_t M>
Expansion<N + M> add(const Expansion<N>& e, const Expansion<M>& f) {
  Expansion<N + M> h;
  h.size = sumExpansions(e.c.data(), e.size, f.c.data(), f.size, h.c.data());
  return h;
}

template <std::size_t N>
Expansion<N> negate(Expansion<N> e) {
  for (std::size_t i = 0; i < e.size; ++i) e.c[i] = -e.c[i];
  return e;
}

template <std::size_t N>
Expansion<2 * N> scale(const Expansion<N>& e, double b) {
  Expansion<2 * N> h;
  h.size = scaleExpansion(e.c.data(), e.size, b, h.c.data());
  return h;
}

/// e * f, exactly: the sum over f's components of e scaled by each.
template <std::size_t N, std::size_t M>
Expansion<2 * N * M> multiply(const Expansion<N>& e, const Expansion<M>& f) {
  Expansion<2 * N * M> acc, next;
  for (std::size_t k = 0; k < f.size; ++k) {
    const Expansion<2 * N> term = scale(e, f.c[k]);
    next.size = sumExpansions(acc.c.data(), acc.size, term.c.data(), term.size, next.c.data());
    std::swap(acc, next);
  }
  return acc;
}

/// u * v - x * y, exactly (four components): the 2 x 2 determinant of doubles.
Expansion<4> exactCross(double u, double v, double x, double y) {
  double p = 0, pTail = 0, q = 0, qTail = 0;
  twoProduct(u, v, p, pTail);
  twoProduct(x, y, q, qTail);
  Expansion<2> first, minusSecond;
  first.push(pTail);
  first.push(p);
  minusSecond.push(-qTail);
  minusSecond.push(-q);
  return add(first, minusSecond);
}

/// (a.x - c.x)(b.y - c.y) - (a.y - c.y)(b.x - c.x), exactly (Shewchuk's stage D, from the exact
/// differences).
Expansion<16> orient2dExact(Point2 a, Point2 b, Point2 c) {
  const Expansion<8> left = multiply(exactDiff(a.x, c.x), exactDiff(b.y, c.y));
  const Expansion<8> right = multiply(exactDiff(a.y, c.y), exactDiff(b.x, c.x));
  return add(left, negate(right));
}

/// The incircle determinant, exactly: sum over the cyclic triples of lift(a - d) times the 2 x 2
/// determinant of (b - d, c - d), from the exact differences.
int incircleExact(Point2 a, Point2 b, Point2 c, Point2 d) {
  const Expansion<2> adx = exactDiff(a.x, d.x), ady = exactDiff(a.y, d.y);
  const Expansion<2> bdx = exactDiff(b.x, d.x), bdy = exactDiff(b.y, d.y);
  const Expansion<2> cdx = exactDiff(c.x, d.x), cdy = exactDiff(c.y, d.y);
  auto term = [](const Expansion<2>& x, const Expansion<2>& y, const Expansion<2>& ux, const Expansion<2>& uy,
                 const Expansion<2>& vx, const Expansion<2>& vy) {
    const Expansion<16> lift = add(multiply(x, x), multiply(y, y));
    const Expansion<16> cross = add(multiply(ux, vy), negate(multiply(vx, uy)));
    return multiply(lift, cross);  // up to 512 components
  };
  const Expansion<1024> ab = add(term(adx, ady, bdx, bdy, cdx, cdy), term(bdx, bdy, cdx, cdy, adx, ady));
  Expansion<1536> all;
  const Expansion<512> last = term(cdx, cdy, adx, ady, bdx, bdy);
  all.size = sumExpansions(ab.c.data(), ab.size, last.c.data(), last.size, all.c.data());
  return all.sign();
}

}  // namespace


int orient2dAdaptive(Point2 a, Point2 b, Point2 c, double detSum) {
  const double acx = a.x - c.x, bcx = b.x - c.x, acy = a.y - c.y, bcy = b.y - c.y;

  // Stage B: the determinant of the rounded differences, exactly (four components).
  const Expansion<4> stageB = exactCross(acx, bcy, acy, bcx);
  double det = stageB.estimate();
  double bound = kOrientBoundB * detSum;
  if (det > bound || -det > bound) return signOf(det);

  // The differences' own roundoff: when it is zero, stage B was exact.
  const double acxTail = diffTail(a.x, c.x, acx), bcxTail = diffTail(b.x, c.x, bcx);
  const double acyTail = diffTail(a.y, c.y, acy), bcyTail = diffTail(b.y, c.y, bcy);
  if (acxTail == 0 && acyTail == 0 && bcxTail == 0 && bcyTail == 0) return stageB.sign();

  // Stage C: first-order correction for the roundoff of the differences.
  bound = kOrientBoundC * detSum + kResultBound * std::fabs(det);
  det += (acx * bcyTail + bcy * acxTail) - (acy * bcxTail + bcx * acyTail);
  if (det > bound || -det > bound) return signOf(det);

  // Stage D: exact.
  return orient2dExact(a, b, c).sign();
}


int incircle(Point2 a, Point2 b, Point2 c, Point2 d) {
  const double adx = a.x - d.x, bdx = b.x - d.x, cdx = c.x - d.x;
  const double ady = a.y - d.y, bdy = b.y - d.y, cdy = c.y - d.y;

  // Stage A: floating point with the paper's forward error bound.
  const double bdxcdy = bdx * cdy, cdxbdy = cdx * bdy;
  const double cdxady = cdx * ady, adxcdy = adx * cdy;
  const double adxbdy = adx * bdy, bdxady = bdx * ady;
  const double aLift = adx * adx + ady * ady;
  const double bLift = bdx * bdx + bdy * bdy;
  const double cLift = cdx * cdx + cdy * cdy;
  const double det = aLift * (bdxcdy - cdxbdy) + bLift * (cdxady - adxcdy) + cLift * (adxbdy - bdxady);
  const double permanent = (std::fabs(bdxcdy) + std::fabs(cdxbdy)) * aLift +
                           (std::fabs(cdxady) + std::fabs(adxcdy)) * bLift +
                           (std::fabs(adxbdy) + std::fabs(bdxady)) * cLift;
  const double boundA = kIncircleBoundA * permanent;
  if (det > boundA || -det > boundA) return signOf(det);

  // Stage B: the determinant of the rounded differences, exactly.
  auto liftTimes = [](const Expansion<4>& cross, double x, double y) {  // (x^2 + y^2) cross, 32 components
    return add(scale(scale(cross, x), x), scale(scale(cross, y), y));
  };
  const Expansion<32> aTerm = liftTimes(exactCross(bdx, cdy, cdx, bdy), adx, ady);
  const Expansion<32> bTerm = liftTimes(exactCross(cdx, ady, adx, cdy), bdx, bdy);
  const Expansion<32> cTerm = liftTimes(exactCross(adx, bdy, bdx, ady), cdx, cdy);
  const Expansion<96> stageB = add(add(aTerm, bTerm), cTerm);
  const double estimate = stageB.estimate();
  const double boundB = kIncircleBoundB * permanent;
  if (estimate > boundB || -estimate > boundB) return signOf(estimate);

  // Exact differences: stage B was exact.
  if (diffTail(a.x, d.x, adx) == 0 && diffTail(b.x, d.x, bdx) == 0 && diffTail(c.x, d.x, cdx) == 0 &&
      diffTail(a.y, d.y, ady) == 0 && diffTail(b.y, d.y, bdy) == 0 && diffTail(c.y, d.y, cdy) == 0) {
    return stageB.sign();
  }
  // Stage D: exact from the exact differences.
  return incircleExact(a, b, c, d);
}

double orient2dValue(Point2 a, Point2 b, Point2 c) {
  return orient2dExact(a, b, c).estimate();
}

}  // namespace clearroute::detail
