// Private to the panorama solver: the separable control grid through which the solver moves the
// terrain (panorama.h, PanoramaControlBasis). Each axis has its own 1D basis (bilinear hats or
// uniform cubic B-splines every `spacing` vertices); the 2D displacement is their tensor product.
// Pinning the border (fixBoundary) is a linear constraint per axis end (the displacement at the
// end vertex is zero), solved by eliminating one node per end, so every remaining node is a free
// variable and the pinned space is exactly "all grid functions that vanish on the border".
#pragma once

#include <clearroute/panorama.h>

#include <span>
#include <utility>
#include <vector>

namespace clearroute::detail {

/// A sparse combination: (free node index, weight) pairs.
using SparseRow = std::vector<std::pair<int, double>>;

/// One axis of the control grid.
struct AxisBasis {
  int vertices = 0;                   ///< grid vertices along the axis
  int spacing = 1;                    ///< node spacing, vertices
  std::vector<double> nodePosition;   ///< vertex coordinate of every node (free or not)
  int freeCount = 0;                  ///< nodes that carry variables
  std::vector<SparseRow> rows;        ///< per vertex: its value from the free nodes
  std::vector<SparseRow> extension;   ///< per node (all): its value from the free nodes
};

AxisBasis makeAxisBasis(PanoramaControlBasis basis, int vertices, int spacing, bool fixEnds);

/// The tensor-product grid. Free values Q are stored row-major, free node (a, b) at b * x.freeCount
/// + a, xyz each; vertex values U row-major like the region, xyz each.
struct ControlGrid {
  AxisBasis x, y;
  [[nodiscard]] std::size_t freeNodes() const {
    return static_cast<std::size_t>(x.freeCount) * static_cast<std::size_t>(y.freeCount);
  }
};

ControlGrid makeControlGrid(PanoramaControlBasis basis, int nx, int ny, int spacing, bool fixBoundary);

/// U = the displacement at every vertex from the free node values Q.
void evaluateGrid(const ControlGrid& grid, std::span<const double> q, std::span<double> u);
/// The transpose: d E / d Q from d E / d U.
void evaluateGridTranspose(const ControlGrid& grid, std::span<const double> gu, std::span<double> gq);
/// The free node values whose displacement is closest to U in least squares (exact when U lies in
/// the grid's space, as a coarser level's displacement does for halved spacings).
std::vector<double> fitGrid(const ControlGrid& grid, std::span<const double> u);
/// Every node's value (the eliminated ones too), xyz per node, row-major over all nodes.
std::vector<double> allNodeValues(const ControlGrid& grid, std::span<const double> q);

}  // namespace clearroute::detail
