// Stage "sample_dem": heights of a window of grid vertices, bilinearly interpolated from the DEM
// posts around each vertex. A vertex with a void among its four posts is marked invalid; the
// fill_voids stage fills it. Every value is a pure function of the vertex and the DEM, never of
// the window, so the same vertex gets the same height in every tile that asks for it.
#pragma once

#include "open_dem.h"
#include "plan_grid.h"

#include <cstdint>
#include <memory>
#include <vector>

namespace clearroute::bake {

/// Heights and geodetic positions of a rectangle of grid vertices, row-major from the south-west
/// corner (index (j - range.j0) * range.width() + (i - range.i0)).
struct VertexWindow {
  VertexRange range;
  std::vector<double> heightM;   ///< metres, as in the source datum
  std::vector<std::uint8_t> state;  ///< kValidCell where heightM came from four valid posts, else kVoidCell (fill_voids.h)
  std::vector<double> latDeg, lonDeg;  ///< WGS84 position of each vertex
  [[nodiscard]] std::size_t index(int i, int j) const {
    return static_cast<std::size_t>(j - range.j0) * static_cast<std::size_t>(range.width()) +
           static_cast<std::size_t>(i - range.i0);
  }
};

/// Bilinear interpolation of a post grid at fractional post coordinates (fx, fy), where post
/// (c, r) is at (c, r). Returns false when any contributing post is a void or outside. Pure.
bool bilinear(const double* posts, int width, int height, double fx, double fy, const DemSource& dem,
              double& out);

/// Reads one worker's windows. Owns its own GDAL dataset and PROJ transformations, so each
/// thread needs its own DemSampler; an instance is not thread-safe.
class DemSampler {
 public:
  DemSampler(const DemSource& dem, const GridPlan& plan);
  ~DemSampler();
  DemSampler(const DemSampler&) = delete;
  DemSampler& operator=(const DemSampler&) = delete;

  /// Samples every vertex of `range`, with the WGS84 position of each. Throws BakeError on a
  /// read failure.
  VertexWindow sample(const VertexRange& range);

  /// The same heights into `out`, reusing its storage (a worker's workspace: no allocation once
  /// it has held a window this large), with latDeg/lonDeg only on the vertices of `geographic`
  /// (NaN elsewhere): the inverse projection is most of this stage's time, and a DEM in a
  /// projected CRS needs it only where positions are made (docs/design/bake-throughput.md).
  /// A vertex is invalid where its DEM position, or inside `geographic` its WGS84 position,
  /// cannot be computed. Heights and positions are those of sample(range), to the bit.
  void sample(const VertexRange& range, const VertexRange& geographic, VertexWindow& out);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace clearroute::bake
