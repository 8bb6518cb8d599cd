// Private to the panorama solver: the discretised energies of Degener & Klein 2009 (Sec. 3) on a
// regular grid, with analytic gradients. panorama.h documents the discretisation; this file only
// holds the precomputed rest-state model and the evaluation entry point.
#pragma once

#include <clearroute/projection.h>
#include <clearroute/panorama.h>

#include <array>
#include <span>
#include <vector>

namespace clearroute::detail {

/// A grid triangle: three vertex indices, counter-clockwise seen from above.
struct Triangle {
  std::array<int, 3> v{};
};

/// Rest-state data of one triangle: the Gram matrix of its edges (v1 - v0, v2 - v0) at rest,
/// g_A = [a11 a12; a12 a22], its determinant and the triangle's area (m^2).
struct RestTriangle {
  double a11 = 0, a12 = 0, a22 = 0, detA = 0, area = 0;
  double feature = 0;  ///< f_T: the mean feature value of the three vertices
};

/// World -> screen pixels and eye depth for one camera, with the Jacobians (projection.h's
/// conventions; perspective and orthographic alike).
struct Projector {
  Mat4 clipFromWorld{};  ///< projection * view
  Mat4 view{};
  double width = 0, height = 0;
};

/// One projected vertex: screen x, y (pixels, y down), eye depth (metres along -z) and their
/// derivatives w.r.t. the world position. valid is false behind the eye (clip w <= 0).
struct Projected {
  double x = 0, y = 0, depth = 0;
  std::array<double, 3> dx{}, dy{}, ddepth{};
  bool valid = false;
};

Projector makeProjector(const CameraView& camera);
Projected project(const Projector& projector, const double* world);

/// Everything about the rest state the energies need; built once per solve.
struct EnergyModel {
  int nx = 0, ny = 0;
  double spacing = 0;
  std::vector<double> rest;            ///< x_A, xyz per vertex
  std::vector<double> taper;           ///< tau per vertex, the border taper (panorama.h)
  std::vector<double> feature;         ///< f per vertex, times tau
  std::vector<Triangle> triangles;     ///< all grid triangles
  std::vector<RestTriangle> restTriangles;
  std::vector<int> featureTriangles;   ///< indices of triangles with f_T > 0
  std::vector<int> featureVertices;    ///< indices of vertices with f > 0
  std::vector<double> vertexArea;      ///< a_v, m^2 (a third of the adjacent triangles' areas)
  double totalArea = 0;                ///< A_tot
  double featureArea = 0;              ///< F = sum_T f_T A_T
  double featureVertexArea = 0;        ///< F_v = sum_p f_p a_p
  Projector projector;
  PanoramaOptions options;
  double occHalfWidthPx = 0;           ///< the occlusion column's half width hw, pixels (panorama.h)
};

EnergyModel buildModel(const PanoramaRegion& region, const CameraView& camera, const PanoramaOptions& options);

/// The border taper tau of vertex i on an axis of n vertices (panorama.h, "Border taper"): a C2
/// smootherstep of the distance to the nearer end, in units of `widthVertices` (> 0); 1 when the
/// width is 0. Pure.
double borderTaper(int i, int n, double widthVertices);

/// Per-term gradient weights: the gradient accumulated is sum_k weight_k * dE_k / dx_B. A term is
/// evaluated (value) when `evaluate` is set for it; its gradient only when its weight is non-zero
/// and a gradient span is given.
struct TermSelection {
  std::array<bool, kPanoramaTermCount> evaluate{true, true, true, true, true, true};  ///< in PanoramaTerm order
  std::array<double, kPanoramaTermCount> gradientWeight{};                           ///< in PanoramaTerm order
};

/// Evaluates the selected terms at x_B (`deformed`, xyz per vertex). `gradient` is either empty
/// or 3 * nx * ny long; it is overwritten with the weighted gradient. Returns the terms' values in
/// PanoramaTerm order (unselected terms are 0).
std::array<double, kPanoramaTermCount> evaluateTerms(const EnergyModel& model, std::span<const double> deformed,
                                                     const TermSelection& selection, std::span<double> gradient);

}  // namespace clearroute::detail
