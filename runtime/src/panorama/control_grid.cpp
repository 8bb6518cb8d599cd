// The separable control grid of the panorama solver (see control_grid.h and panorama.h).
#include "control_grid.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace clearroute::detail {
namespace {

/// Weights below this are dropped from the sparse rows (round-off of the elimination).
constexpr double kNegligibleWeight = 1e-14;
/// An end constraint eliminates its outermost node whose weight is at least this share of the
/// row's largest: B-spline nodes just past the end can have weights near 0, and dividing by them
/// would make the remaining parameterisation ill-conditioned.
constexpr double kEliminationShare = 0.1;

/// The raw basis: the dense (vertices x nodes) matrix and the node positions.
void rawBasis(PanoramaControlBasis basis, int n, int s, Eigen::MatrixXd& r, std::vector<double>& positions) {
  const int cells = (n - 1 + s - 1) / s;  // K: cells of the node lattice covering [0, n - 1]
  if (basis == PanoramaControlBasis::Bilinear) {
    // Nodes at min(k s, n - 1): the last cell may be shorter, so the ends are nodes.
    const int m = cells + 1;
    positions.resize(static_cast<std::size_t>(m));
    for (int k = 0; k < m; ++k) positions[static_cast<std::size_t>(k)] = std::min(k * s, n - 1);
    r = Eigen::MatrixXd::Zero(n, m);
    for (int i = 0; i < n; ++i) {
      const int c = std::min(i / s, cells - 1);
      const double p0 = positions[static_cast<std::size_t>(c)], p1 = positions[static_cast<std::size_t>(c + 1)];
      const double f = (i - p0) / (p1 - p0);
      r(i, c) = 1 - f;
      r(i, c + 1) = f;
    }
    return;
  }
  // Uniform cubic B-splines with knots every s vertices, node k at vertex (k - 1) s: one node
  // before the start and up to two past the end, so every vertex has its four nodes.
  const int m = cells + 3;
  positions.resize(static_cast<std::size_t>(m));
  for (int k = 0; k < m; ++k) positions[static_cast<std::size_t>(k)] = (k - 1) * s;
  r = Eigen::MatrixXd::Zero(n, m);
  for (int i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / s;
    const int c = std::min(static_cast<int>(std::floor(t)), cells - 1);
    const double f = t - c, f2 = f * f, f3 = f2 * f;
    r(i, c) = (1 - f) * (1 - f) * (1 - f) / 6;
    r(i, c + 1) = (3 * f3 - 6 * f2 + 4) / 6;
    r(i, c + 2) = (-3 * f3 + 3 * f2 + 3 * f + 1) / 6;
    r(i, c + 3) = f3 / 6;
  }
}

SparseRow sparse(const Eigen::RowVectorXd& dense, const std::vector<int>& freeIndex) {
  SparseRow row;
  for (Eigen::Index k = 0; k < dense.size(); ++k)
    if (std::abs(dense[k]) > kNegligibleWeight && freeIndex[static_cast<std::size_t>(k)] >= 0)
      row.emplace_back(freeIndex[static_cast<std::size_t>(k)], dense[k]);
  return row;
}

}  // namespace

AxisBasis makeAxisBasis(PanoramaControlBasis basis, int n, int s, bool fixEnds) {
  AxisBasis a;
  a.vertices = n;
  a.spacing = s;
  Eigen::MatrixXd r;
  rawBasis(basis, n, s, r, a.nodePosition);
  const Eigen::Index m = r.cols();
  // E maps parameters (the columns still free) to node values; eliminating node d replaces its
  // column by the combination the constraint dictates.
  Eigen::MatrixXd e = Eigen::MatrixXd::Identity(m, m);
  std::vector<bool> eliminated(static_cast<std::size_t>(m), false);
  if (fixEnds) {
    for (int end = 0; end < 2; ++end) {
      const Eigen::RowVectorXd c = r.row(end == 0 ? 0 : n - 1) * e;
      const double largest = c.cwiseAbs().maxCoeff();
      if (!(largest > 0)) continue;
      Eigen::Index d = -1;
      for (Eigen::Index k = 0; k < m; ++k) {
        const Eigen::Index kk = end == 0 ? k : m - 1 - k;  // outermost first
        if (!eliminated[static_cast<std::size_t>(kk)] && std::abs(c[kk]) >= kEliminationShare * largest) {
          d = kk;
          break;
        }
      }
      if (d < 0) continue;
      // c . q = 0  =>  q_d = -sum_{k != d} (c_k / c_d) q_k.
      const Eigen::VectorXd colD = e.col(d);
      for (Eigen::Index k = 0; k < m; ++k)
        if (k != d && !eliminated[static_cast<std::size_t>(k)]) e.col(k) -= colD * (c[k] / c[d]);
      e.col(d).setZero();
      eliminated[static_cast<std::size_t>(d)] = true;
    }
  }
  std::vector<int> freeIndex(static_cast<std::size_t>(m), -1);
  for (Eigen::Index k = 0; k < m; ++k)
    if (!eliminated[static_cast<std::size_t>(k)]) freeIndex[static_cast<std::size_t>(k)] = a.freeCount++;
  const Eigen::MatrixXd re = r * e;
  for (int i = 0; i < n; ++i) a.rows.push_back(sparse(re.row(i), freeIndex));
  for (Eigen::Index k = 0; k < m; ++k) a.extension.push_back(sparse(e.row(k), freeIndex));
  return a;
}

ControlGrid makeControlGrid(PanoramaControlBasis basis, int nx, int ny, int spacing, bool fixBoundary) {
  return {makeAxisBasis(basis, nx, spacing, fixBoundary), makeAxisBasis(basis, ny, spacing, fixBoundary)};
}

void evaluateGrid(const ControlGrid& g, std::span<const double> q, std::span<double> u) {
  const std::size_t fx = static_cast<std::size_t>(g.x.freeCount);
  const std::size_t nx = static_cast<std::size_t>(g.x.vertices), ny = static_cast<std::size_t>(g.y.vertices);
  // T[j][a] = sum_b wy(j, b) Q[b][a], then U[j][i] = sum_a wx(i, a) T[j][a].
  std::vector<double> t(ny * fx * 3, 0.0);
  for (std::size_t j = 0; j < ny; ++j)
    for (const auto& [b, wb] : g.y.rows[j])
      for (std::size_t a = 0; a < fx; ++a)
        for (std::size_t c = 0; c < 3; ++c)
          t[(j * fx + a) * 3 + c] += wb * q[(static_cast<std::size_t>(b) * fx + a) * 3 + c];
  std::fill(u.begin(), u.end(), 0.0);
  for (std::size_t j = 0; j < ny; ++j)
    for (std::size_t i = 0; i < nx; ++i)
      for (const auto& [a, wa] : g.x.rows[i])
        for (std::size_t c = 0; c < 3; ++c)
          u[(j * nx + i) * 3 + c] += wa * t[(j * fx + static_cast<std::size_t>(a)) * 3 + c];
}

void evaluateGridTranspose(const ControlGrid& g, std::span<const double> gu, std::span<double> gq) {
  const std::size_t fx = static_cast<std::size_t>(g.x.freeCount);
  const std::size_t nx = static_cast<std::size_t>(g.x.vertices), ny = static_cast<std::size_t>(g.y.vertices);
  std::vector<double> t(ny * fx * 3, 0.0);
  for (std::size_t j = 0; j < ny; ++j)
    for (std::size_t i = 0; i < nx; ++i)
      for (const auto& [a, wa] : g.x.rows[i])
        for (std::size_t c = 0; c < 3; ++c)
          t[(j * fx + static_cast<std::size_t>(a)) * 3 + c] += wa * gu[(j * nx + i) * 3 + c];
  std::fill(gq.begin(), gq.end(), 0.0);
  for (std::size_t j = 0; j < ny; ++j)
    for (const auto& [b, wb] : g.y.rows[j])
      for (std::size_t a = 0; a < fx; ++a)
        for (std::size_t c = 0; c < 3; ++c)
          gq[(static_cast<std::size_t>(b) * fx + a) * 3 + c] += wb * t[(j * fx + a) * 3 + c];
}

namespace {

Eigen::MatrixXd denseRows(const AxisBasis& a) {
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(a.vertices, a.freeCount);
  for (int i = 0; i < a.vertices; ++i)
    for (const auto& [k, w] : a.rows[static_cast<std::size_t>(i)]) m(i, k) = w;
  return m;
}

}  // namespace

std::vector<double> fitGrid(const ControlGrid& g, std::span<const double> u) {
  if (g.freeNodes() == 0) return {};
  const Eigen::MatrixXd px = denseRows(g.x).completeOrthogonalDecomposition().pseudoInverse();
  const Eigen::MatrixXd py = denseRows(g.y).completeOrthogonalDecomposition().pseudoInverse();
  const Eigen::Index nx = g.x.vertices, ny = g.y.vertices, fx = g.x.freeCount, fy = g.y.freeCount;
  std::vector<double> q(static_cast<std::size_t>(fx * fy) * 3, 0.0);
  for (std::size_t c = 0; c < 3; ++c) {
    Eigen::MatrixXd uc(nx, ny);  // (i, j)
    for (Eigen::Index j = 0; j < ny; ++j)
      for (Eigen::Index i = 0; i < nx; ++i) uc(i, j) = u[static_cast<std::size_t>(j * nx + i) * 3 + c];
    const Eigen::MatrixXd qc = px * uc * py.transpose();  // (a, b)
    for (Eigen::Index b = 0; b < fy; ++b)
      for (Eigen::Index a = 0; a < fx; ++a) q[static_cast<std::size_t>(b * fx + a) * 3 + c] = qc(a, b);
  }
  return q;
}

std::vector<double> allNodeValues(const ControlGrid& g, std::span<const double> q) {
  const std::size_t fx = static_cast<std::size_t>(g.x.freeCount);
  const std::size_t mx = g.x.extension.size(), my = g.y.extension.size();
  std::vector<double> p(mx * my * 3, 0.0);
  for (std::size_t b = 0; b < my; ++b)
    for (std::size_t a = 0; a < mx; ++a)
      for (const auto& [fb, wb] : g.y.extension[b])
        for (const auto& [fa, wa] : g.x.extension[a])
          for (std::size_t c = 0; c < 3; ++c)
            p[(b * mx + a) * 3 + c] +=
                wa * wb * q[(static_cast<std::size_t>(fb) * fx + static_cast<std::size_t>(fa)) * 3 + c];
  return p;
}

}  // namespace clearroute::detail
